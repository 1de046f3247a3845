"""How well a coupon calibration recovers the material, and whether it sees a wrong corner rule.

Run from the repository's root: ``python benchmarks/calibration.py [--cell MM] [--draws N]``.
Prints the default coupon print (two of each serpentine), each serpentine coupon's predicted
resistance against its field solve, then over N noise draws (3 % per reading, true ρ 10 %
above the profile's) how far the fitted ρ_xy and ρ_z land from the truth, and how often the
fit names a deposit-model term when the serpentines' predictions were written with the bends
saving 1× (a false alarm), 0.6×, 1.3× or 1.6× what they do.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from tpslice.calibration.fit import fit_measurements
from tpslice.calibration.measurements import read_measurements
from tpslice.calibration.simulate import serpentine_field_ohms, simulated_readings
from tpslice.gcode.reader import read_gcode
from tpslice.profiles import load_profile

SCALE, CONTACTS, NOISE = 1.1, (700.0, 300.0), 0.03


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cell", type=float, default=0.05, help="field grid pitch, mm")
    parser.add_argument("--draws", type=int, default=20, help="noise draws per case")
    args = parser.parse_args()
    printer, trace = load_profile("snapmaker-j1s", "printer"), load_profile("protopasta-cdp")
    with tempfile.TemporaryDirectory() as folder:
        gcode = Path(folder) / "coupons.gcode"
        began = time.perf_counter()
        summary = json.loads(subprocess.run(
            [sys.executable, "-m", "tpslice", "-q", "coupon", "-o", str(gcode), "--json"],
            check=True, capture_output=True, text=True).stdout)
        print(f"coupon print planned and written in {time.perf_counter() - began:.1f} s")
        template = gcode.with_suffix(".csv").read_text()
        parsed = read_gcode(gcode.read_text(), printer["extruder.filament_diameter_mm"])
        began = time.perf_counter()
        field = serpentine_field_ohms(parsed, summary, printer, trace, args.cell)
        print(f"serpentines field-solved at {args.cell:g} mm in "
              f"{time.perf_counter() - began:.1f} s")
        print(f"{'coupon':<7} {'chords mm':>9} {'levels':>6} {'predicted':>10} {'field':>10} "
              f"{'predicted/field':>15}")
        for c in summary["coupons"]:
            if c["kind"] == "serpentine":
                ratio = c["predicted_ohm"] / field[c["label"]] - 1
                print(f"{c['label']:<7} {c['chord_mm']:>9.1f} {c['levels']:>6} "
                      f"{c['predicted_ohm']:>10.0f} {field[c['label']]:>10.0f} {ratio:>+14.1%}")
        csv = Path(folder) / "measured.csv"
        for factor in (1.0, 0.6, 1.3, 1.6):
            misses, named = [], []
            for draw in range(args.draws):
                csv.write_text(simulated_readings(template, field, SCALE, CONTACTS, NOISE,
                                                  np.random.default_rng(draw), factor))
                fit = fit_measurements(read_measurements(csv).rows, str(csv), 1013.0)
                misses.append((fit.values["xy_ohm_per_mm"] / (256 * SCALE) - 1,
                               fit.values["z_ohm_per_mm"] / (1013 * SCALE) - 1))
                named.append(fit.finding.term if fit.finding else None)
            worst = np.abs(np.array(misses)).max(axis=0)
            typical = np.abs(np.array(misses)).mean(axis=0)
            corner = sum(n == "corner" for n in named)
            other = sum(n not in (None, "corner") for n in named)
            print(f"model's bends save {factor:g}× what they do: ρ_xy off {100 * typical[0]:.1f} % "
                  f"(worst {100 * worst[0]:.1f} %), ρ_z off {100 * typical[1]:.1f} % (worst "
                  f"{100 * worst[1]:.1f} %); corner term named in {corner}/{args.draws}, "
                  f"another term in {other}/{args.draws}")


if __name__ == "__main__":
    main()
