"""How far the planner's resistance is from physics: each resistor's field solve, per conduit.

Run from the repository's root: ``python benchmarks/field.py [FILE.gcode …]``. Without files it
slices the examples and, when ``../shared/models`` is there, the two reference keypads in both
wirings (several minutes), then field-solves every resistor of each file (its report beside
it). Prints per conduit the target, the planner's network value, verify's network value read
from the moves, the field solve, the planner's error against the field, and the solve time.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "models"


def cases() -> list[tuple[str, Path, Path, str | None]]:
    """(name, model, points, wiring) of every example (in the wiring its points file names)
    and reference model present."""
    found: list[tuple[str, Path, Path, str | None]] = [
        (name, ROOT / "examples" / name / "model.stl", ROOT / "examples" / name / "points.json",
         None) for name in ("keypad-4", "pebble", "dome")]
    if SHARED.exists():
        found += [(f"{name}-{wiring}", SHARED / f"{name}.stl",
                   SHARED / f"selection_{name}.json", wiring)
                  for name in ("keypad_4", "keypad_9") for wiring in ("single", "double")]
    return found


def slice_cases(folder: Path) -> list[Path]:
    """G-code (with its report) of each case, made with the installed tpslice."""
    made = []
    for name, model, points, wiring in cases():
        out = folder / f"{name}.gcode"
        wiring_option = ["--wiring", wiring] if wiring else []
        subprocess.run([sys.executable, "-m", "tpslice", str(model), str(points), "-o",
                        str(out), *wiring_option, "-q"], check=True, stdout=subprocess.DEVNULL)
        made.append(out)
    return made


def compare(path: Path) -> list[dict]:
    """One row per resistor of the file: planned, verified and field-solved ohms."""
    from tpslice.gcode.reader import read_gcode
    from tpslice.profiles import load_profile
    from tpslice.verify.check import verify
    from tpslice.verify.field_check import field_resistances

    printer = load_profile("snapmaker-j1s", "printer")
    trace = load_profile("protopasta-cdp", "material")
    board = load_profile("arduino-uno-r4", "board")
    report = json.loads(path.with_suffix(".json").read_text())
    parsed = read_gcode(path.read_text(), printer["extruder.filament_diameter_mm"])
    checked = {(r["from"], r["to"]): r["ohm"]
               for r in verify(parsed, printer, trace, board, report).resistances}
    planned = {(c["from"], c["to"]): c for c in report["conduits"]}
    rows = []
    for field in field_resistances(parsed, report, printer, trace):
        conduit = planned[field.from_name, field.to_name]
        rows.append({"conduit": f"{field.from_name} → {field.to_name}",
                     "target": conduit["target_ohm"], "planned": conduit["planned_ohm"],
                     "verified": checked.get((field.from_name, field.to_name)),
                     "field": field.ohm, "cells": field.cells, "seconds": field.seconds})
    return rows


def main() -> None:
    with tempfile.TemporaryDirectory() as folder:
        files = [Path(a) for a in sys.argv[1:]] or slice_cases(Path(folder))
        print(f"{'file':<22} {'conduit':<30} {'target kΩ':>9} {'planned':>8} {'verified':>8} "
              f"{'field':>8} {'planned/field':>13} {'cells':>8} {'s':>5}")
        worst = 0.0
        for path in files:
            began = time.perf_counter()
            for row in compare(path):
                error = row["planned"] / row["field"] - 1
                worst = max(worst, abs(error))
                verified = f"{row['verified'] / 1e3:8.1f}" if row["verified"] else "    open"
                print(f"{path.stem:<22} {row['conduit']:<30} {row['target'] / 1e3:9.1f} "
                      f"{row['planned'] / 1e3:8.1f} {verified} {row['field'] / 1e3:8.1f} "
                      f"{100 * error:+12.1f}% {row['cells']:8d} {row['seconds']:5.1f}")
            print(f"{path.stem:<22} (whole file {time.perf_counter() - began:.0f} s)")
        print(f"largest planner error against the field solve: {100 * worst:.1f} % "
              "(target ±2 %)")


if __name__ == "__main__":
    main()
