"""Time ``tpslice verify`` on real G-code: reading, the network, and the whole check per MB.

Run from the repository's root: ``python benchmarks/verify.py [FILE.gcode …]``. Without files
it slices the keypad-4 and pebble examples first (about a minute) and checks those, each with
the report written beside it. Prints size, time to read, time to build and solve the network,
the total, and the total scaled to a 10 MB file (the target is 20 s).
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ("keypad-4", "pebble")


def slice_examples(folder: Path) -> list[Path]:
    """G-code (with its report) of each example, made with the installed tpslice."""
    made = []
    for name in EXAMPLES:
        out = folder / f"{name}.gcode"
        subprocess.run([sys.executable, "-m", "tpslice", str(ROOT / "examples" / name /
                                                             "model.stl"),
                        str(ROOT / "examples" / name / "points.json"), "-o", str(out), "-q"],
                       check=True, stdout=subprocess.DEVNULL)
        made.append(out)
    return made


def measure(path: Path) -> dict[str, float]:
    """Seconds to read and to check one file."""
    from tpslice.gcode.reader import read_gcode
    from tpslice.profiles import load_profile
    from tpslice.verify.check import verify

    printer = load_profile("snapmaker-j1s", "printer")
    trace = load_profile("protopasta-cdp", "material")
    board = load_profile("arduino-uno-r4", "board")
    report_path = path.with_suffix(".json")
    report = json.loads(report_path.read_text()) if report_path.exists() else None
    start = time.perf_counter()
    parsed = read_gcode(path.read_text(), printer["extruder.filament_diameter_mm"])
    read_s = time.perf_counter() - start
    result = verify(parsed, printer, trace, board, report)
    total_s = time.perf_counter() - start
    return {"mb": path.stat().st_size / 1e6, "read_s": read_s, "network_s": total_s - read_s,
            "total_s": total_s, "ok": result.ok}


def main() -> None:
    with tempfile.TemporaryDirectory() as folder:
        files = [Path(a) for a in sys.argv[1:]] or slice_examples(Path(folder))
        print(f"{'file':<28} {'MB':>6} {'read s':>7} {'network s':>10} {'total s':>8} "
              f"{'s / 10 MB':>10}  ok")
        for path in files:
            m = measure(path)
            print(f"{path.name:<28} {m['mb']:6.1f} {m['read_s']:7.2f} {m['network_s']:10.2f} "
                  f"{m['total_s']:8.2f} {10 * m['total_s'] / m['mb']:10.2f}  {m['ok']}")


if __name__ == "__main__":
    main()
