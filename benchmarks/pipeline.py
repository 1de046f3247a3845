"""Time the main job per stage on every example and reference model; peak memory per run.

Run from the repository's root: ``python benchmarks/pipeline.py``. Each model runs in its own
process, so the peak memory (ru_maxrss) is that run's; "worker" is the largest forked worker's
(`tpslice.parallel`; it counts the pages it shares with the main process, so main + worker
bounds the run's memory from above). When PrusaSlicer is installed
(``prusa-slicer`` on PATH), it slices the same body with the same layer height, walls and
infill, and the ratio of our time to its time is printed.
"""

from __future__ import annotations

import contextlib
import json
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "models"
CASES = [(f"example {name}", ROOT / "examples" / name / "model.stl",
          ROOT / "examples" / name / "points.json", None) for name in ("keypad-4", "pebble",
                                                                       "dome")]
CASES += [(f"{name} {wiring}", SHARED / f"{name}.stl", SHARED / f"selection_{name}.json", wiring)
          for name in ("keypad_4", "keypad_9") for wiring in ("single", "double")
          if (SHARED / f"{name}.stl").exists()]


def run_one(model: str, points: str, wiring: str | None, out: str) -> None:
    """Child process: run the pipeline, print stage times and peak memory as JSON."""
    from tpslice.io.atomic import write_files_atomically
    from tpslice.pipeline import run_print
    from tpslice.profiles import load_profile

    stages: dict[str, float] = {}

    @contextlib.contextmanager
    def step(name: str):
        start = time.perf_counter()
        yield
        stages[name] = stages.get(name, 0.0) + time.perf_counter() - start

    start = time.perf_counter()
    result = run_print(Path(model), Path(points), load_profile("snapmaker-j1s", "printer"),
                       load_profile("pla", "material"), load_profile("protopasta-cdp", "material"),
                       load_profile("arduino-uno-r4", "board"), wiring, step=step)
    write_files_atomically({Path(out): result.gcode.text})
    total = time.perf_counter() - start
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    # Forked workers share the parent's pages until they write them: their peak RSS counts
    # those shared pages too, so parent + largest worker bounds the whole from above.
    worker_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    print(json.dumps({"stages": stages, "total_s": total, "peak_mb": peak_mb,
                      "worker_mb": worker_mb,
                      "layers": result.report["print"]["layers"],
                      "mb": len(result.gcode.text) / 1e6}))


def prusa_seconds(model: Path, folder: Path) -> float | None:
    """PrusaSlicer's time for the body alone with our layer height, walls and infill."""
    exe = shutil.which("prusa-slicer")
    if exe is None:
        return None
    command = [exe, "--export-gcode", str(model), "--output", str(folder / "prusa.gcode"),
               "--layer-height", "0.24", "--first-layer-height", "0.24", "--perimeters", "2",
               "--top-solid-layers", "4", "--bottom-solid-layers", "4", "--fill-density", "20%",
               "--fill-pattern", "gyroid", "--center", "160,100"]
    start = time.perf_counter()
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    return time.perf_counter() - start if done.returncode == 0 else None


def main() -> None:
    if len(sys.argv) == 5 and sys.argv[1] == "--child":
        run_one(sys.argv[2], sys.argv[3], None, sys.argv[4])
        return
    if len(sys.argv) == 6 and sys.argv[1] == "--child":
        run_one(sys.argv[2], sys.argv[3], sys.argv[5], sys.argv[4])
        return
    print(f"{'model':<18} {'total s':>8} {'peak MB':>8} {'worker':>7} {'layers':>6} {'MB':>6}"
          f" {'prusa s':>8} {'ratio':>6}  stages (s)")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for label, model, points, wiring in CASES:
            args = [sys.executable, __file__, "--child", str(model), str(points),
                    str(folder / "out.gcode")] + ([wiring] if wiring else [])
            done = subprocess.run(args, capture_output=True, text=True, check=False)
            if done.returncode != 0:
                print(f"{label:<18} failed: {done.stderr.strip().splitlines()[-1]}")
                continue
            figures = json.loads(done.stdout.strip().splitlines()[-1])
            prusa = prusa_seconds(model, folder)
            ratio = f"{figures['total_s'] / prusa:6.1f}" if prusa else "     -"
            prusa_text = f"{prusa:8.1f}" if prusa else "       -"
            stages = ", ".join(f"{k} {v:.1f}" for k, v in figures["stages"].items())
            print(f"{label:<18} {figures['total_s']:8.1f} {figures['peak_mb']:8.0f} "
                  f"{figures['worker_mb']:7.0f} {figures['layers']:6d} {figures['mb']:6.1f} "
                  f"{prusa_text} {ratio}  {stages}")


if __name__ == "__main__":
    main()
