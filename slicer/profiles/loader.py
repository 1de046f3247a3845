"""Find, read, validate and resolve profiles.

A profile is resolved from layers, most general first: the schema's defaults, the profile it
``inherits`` (resolved the same way), its built-in file shipped with tpslice, and the user's
override file in the user's config directory. Every value remembers which layer it came from.
Validation collects every problem of a file before raising one `ProfileError`.
"""

from __future__ import annotations

import difflib
import os
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from types import MappingProxyType
from typing import Any

import platformdirs

from tpslice.errors import ProfileError
from tpslice.profiles.schema import KINDS, META_KEYS, SCHEMAS, ProfileKind

_FOLDERS: dict[ProfileKind, str] = {"printer": "printers", "material": "materials",
                                     "board": "boards"}
DEFAULT_SOURCE = "default"


@dataclass(frozen=True)
class Profile:
    """A resolved profile: a value for every schema key and where each came from.

    Attributes
    ----------
    name
        The profile's name (its file name without ``.toml``).
    kind
        ``printer``, ``material`` or ``board``.
    values
        Dotted key → value, for every key of the kind's schema.
    sources
        Dotted key → ``default``, or the path of the file that set it.
    """

    name: str
    kind: ProfileKind
    values: Mapping[str, Any]
    sources: Mapping[str, str]

    def __getitem__(self, key: str) -> Any:
        return self.values[key]


@dataclass(frozen=True)
class CatalogueEntry:
    """A profile that exists, built in and/or overridden by the user."""

    name: str
    kind: ProfileKind
    builtin_path: Path | None
    user_path: Path | None


def builtin_dir(kind: ProfileKind) -> Path:
    """Folder of the built-in profiles of a kind (the top-level ``profiles/``, shipped as
    ``tpslice.profiles.shipped``)."""
    return Path(str(resources.files("tpslice.profiles.shipped").joinpath(_FOLDERS[kind])))


def user_dir(kind: ProfileKind) -> Path:
    """Folder of the user's profiles of a kind.

    ``$TPSLICE_CONFIG_DIR`` replaces the platform's config directory (``$XDG_CONFIG_HOME``/
    ``~/.config/tpslice`` on Linux) when set.
    """
    root = os.environ.get("TPSLICE_CONFIG_DIR")
    base = Path(root) if root else platformdirs.user_config_path("tpslice")
    return base / "profiles" / _FOLDERS[kind]


def profile_catalogue() -> list[CatalogueEntry]:
    """Every profile name, built in or the user's, sorted by kind then name."""
    entries = []
    for kind in KINDS:
        builtin = {p.stem: p for p in builtin_dir(kind).glob("*.toml")}
        user = {p.stem: p for p in user_dir(kind).glob("*.toml")} if user_dir(kind).is_dir() \
            else {}
        for name in sorted(builtin.keys() | user.keys()):
            entries.append(CatalogueEntry(name, kind, builtin.get(name), user.get(name)))
    return entries


def find_entry(name: str, kind: ProfileKind | None = None) -> CatalogueEntry:
    """The catalogue entry called ``name`` (of ``kind`` when given).

    Raises
    ------
    ProfileError
        When there is none, with the nearest names.
    """
    catalogue = [e for e in profile_catalogue() if kind is None or e.kind == kind]
    for entry in catalogue:
        if entry.name == name:
            return entry
    what = f"{kind} profile" if kind else "profile"
    hint = did_you_mean(name, [e.name for e in catalogue])
    raise ProfileError(f"there is no {what} named {name!r}{hint}; "
                       "'tpslice profile list' shows them")


def load_profile(name: str, kind: ProfileKind | None = None) -> Profile:
    """Resolve a profile by name.

    Parameters
    ----------
    name
        Profile name, e.g. ``snapmaker-j1s`` or ``protopasta-cdp``.
    kind
        Restrict the search to one kind.

    Raises
    ------
    ProfileError
        Unknown name, broken files, unknown keys, wrong types, out-of-range values, or an
        ``inherits`` cycle; every problem of a file at once.
    """
    return _resolve(find_entry(name, kind), ())


def load_profile_file(path: Path) -> Profile:
    """Validate and resolve one profile file on its own (``tpslice profile validate``).

    Its kind comes from its ``kind`` key, else from its folder (``printers``/``materials``).
    """
    path = Path(path)
    document = _read_toml(path)
    kind = _kind_of(path, document)
    flat = _flatten_checked(path, document, kind)
    values, sources = _base_layers(path, kind, document.get("inherits"), ())
    _overlay(values, sources, flat, str(path))
    return Profile(path.stem, kind, MappingProxyType(values), MappingProxyType(sources))


def read_document(path: Path) -> dict[str, Any]:
    """Parse a profile file's TOML (for the store, which edits user files)."""
    return _read_toml(path)


def check_document(path: Path, document: dict[str, Any], kind: ProfileKind) -> None:
    """Validate a parsed profile document and its ``inherits``; raise on any problem."""
    _flatten_checked(path, document, kind)
    if document.get("inherits") is not None:
        _base_layers(path, kind, document.get("inherits"), (path.stem,))


def _resolve(entry: CatalogueEntry, chain: tuple[str, ...]) -> Profile:
    if entry.name in chain:
        cycle = " → ".join((*chain, entry.name))
        raise ProfileError(f"profile {entry.name!r} inherits itself ({cycle}); "
                           "remove one 'inherits' line")
    chain = (*chain, entry.name)
    files = [p for p in (entry.builtin_path, entry.user_path) if p is not None]
    documents = [(p, _read_toml(p)) for p in files]
    flats = [(p, _flatten_checked(p, d, entry.kind)) for p, d in documents]
    most_specific_path, most_specific = documents[-1]
    values, sources = _base_layers(most_specific_path, entry.kind,
                                   most_specific.get("inherits"), chain)
    for path, flat in flats:
        _overlay(values, sources, flat, str(path))
    return Profile(entry.name, entry.kind, MappingProxyType(values), MappingProxyType(sources))


def _base_layers(path: Path, kind: ProfileKind, inherits: Any,
                 chain: tuple[str, ...]) -> tuple[dict[str, Any], dict[str, str]]:
    if inherits is None:
        schema = SCHEMAS[kind]
        return ({k: key.default for k, key in schema.items()},
                dict.fromkeys(schema, DEFAULT_SOURCE))
    if not isinstance(inherits, str):
        raise ProfileError(f"{path}: inherits must be a profile name in quotes, not {inherits!r}")
    try:
        base = _resolve(find_entry(inherits, kind), chain)
    except ProfileError as err:
        raise ProfileError(*(f"{path}: inherits {inherits!r}: {p}" for p in err.problems)) \
            from None
    return dict(base.values), dict(base.sources)


def _overlay(values: dict[str, Any], sources: dict[str, str], flat: Mapping[str, Any],
             source: str) -> None:
    for key, value in flat.items():
        values[key] = float(value) if isinstance(values[key], float) else value
        sources[key] = source


def _read_toml(path: Path) -> dict[str, Any]:
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as err:
        raise ProfileError(f"{path}: cannot read the profile ({err.strerror})") from None
    except UnicodeDecodeError:
        raise ProfileError(f"{path}: is not UTF-8 text; save it as UTF-8 TOML") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ProfileError(f"{path}: broken TOML: {err}; fix the syntax there") from None
    except RecursionError:
        raise ProfileError(f"{path}: its arrays or tables nest too deeply to read; a profile "
                           "holds settings, not nested data") from None


def _kind_of(path: Path, document: dict[str, Any]) -> ProfileKind:
    kind = document.get("kind")
    if kind is None:
        for candidate, folder in _FOLDERS.items():
            if path.parent.name == folder:
                return candidate
        raise ProfileError(f"{path}: cannot tell whether this is a printer, material or board "
                           "profile; add kind = \"printer\", kind = \"material\" or "
                           "kind = \"board\"")
    if kind not in KINDS:
        raise ProfileError(f"{path}: kind {kind!r} is not 'printer', 'material' or 'board'")
    return kind


def _flatten_checked(path: Path, document: dict[str, Any], kind: ProfileKind) -> dict[str, Any]:
    schema = SCHEMAS[kind]
    problems: list[str] = []
    declared = document.get("kind")
    if declared is not None and declared != kind:
        problems.append(f"{path}: kind is {declared!r} but the profile is used as a {kind}; "
                        f"set kind = \"{kind}\"")
    flat: dict[str, Any] = {}
    for key, value in _flatten(document):
        if key in META_KEYS:
            continue
        spec = schema.get(key)
        if spec is None:
            problems.append(f"{path}: unknown key {key!r}"
                            f"{did_you_mean(key, list(schema))}")
            continue
        problems.extend(f"{path}: {key} {p}" for p in spec.problems(value))
        flat[key] = value
    if problems:
        raise ProfileError(*problems)
    return flat


def _flatten(table: Mapping[str, Any], prefix: str = "") -> list[tuple[str, Any]]:
    items: list[tuple[str, Any]] = []
    for name, value in table.items():
        dotted = f"{prefix}{name}"
        if isinstance(value, dict) and dotted not in META_KEYS:
            items.extend(_flatten(value, dotted + "."))
        else:
            items.append((dotted, value))
    return items


def did_you_mean(word: str, candidates: list[str]) -> str:
    close = difflib.get_close_matches(word, candidates, n=1, cutoff=0.5)
    if not close and "." in word:
        tail = word.rsplit(".", 1)[1]
        close = [c for c in candidates if c.rsplit(".", 1)[-1] == tail][:1]
    return f"; did you mean {close[0]!r}?" if close else ""
