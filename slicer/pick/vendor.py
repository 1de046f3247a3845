"""Where the page's three.js comes from: a local npm installation, else the public CDN.

The repository holds no copy of three.js. ``/vendor/three.module.js`` and
``/vendor/addons/…`` are served from ``node_modules/three`` when one is found (the
repository's own after ``npm ci``, the working directory's, or ``$TPSLICE_THREE_DIR``), and
otherwise redirected to jsDelivr at the same pinned version.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

#: The version the page is written for (package.json pins the same).
THREE_VERSION = "0.170.0"
CDN = f"https://cdn.jsdelivr.net/npm/three@{THREE_VERSION}"
_ROOT = Path(__file__).resolve().parents[2]


def local_three() -> Path | None:
    """The ``three`` package folder of a local npm installation, or None."""
    candidates = [os.environ.get("TPSLICE_THREE_DIR"), _ROOT / "node_modules" / "three",
                  Path.cwd() / "node_modules" / "three"]
    for candidate in filter(None, candidates):
        folder = Path(candidate)
        if (folder / "build" / "three.module.js").is_file():
            return folder
    return None


def vendor_file(request_path: str) -> tuple[Path | None, str]:
    """For ``/vendor/…``: the local file to serve (or None), and the CDN URL to redirect to.

    ``three.module.js`` and other build files come from ``build/``; ``addons/…`` from
    ``examples/jsm/…``. Paths that leave the package are refused (None, "").
    """
    relative = request_path.removeprefix("/vendor/")
    if relative.startswith("addons/"):
        inside = "examples/jsm/" + relative.removeprefix("addons/")
    else:
        inside = "build/" + relative
    if ".." in Path(inside).parts or not inside.endswith(".js"):
        return None, ""
    folder = local_three()
    local = folder / inside if folder else None
    return (local if local and local.is_file() else None), f"{CDN}/{inside}"


def installed_version() -> str | None:
    """Version of the local installation, if any."""
    folder = local_three()
    if folder is None:
        return None
    try:
        return json.loads((folder / "package.json").read_text())["version"]
    except (OSError, ValueError, KeyError):
        return None
