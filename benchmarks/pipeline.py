"""Time the main job per stage on every example and reference model; peak memory per run.

Run from the repository's root: ``python benchmarks/pipeline.py [WORD…]`` (only the cases
whose label holds one of the WORDs, if any are given). Besides the examples and the reference
models it runs the generated inputs of `benchmarks/inputs.py` (the 16-key pad in single and
double wire, the organic figure). "routing" is the time spent building templates and how many
were built (routing again when serpentines fall short). Each model runs in its own
process, so the peak memory (ru_maxrss) is that run's; "worker" is the largest forked worker's
(`tpslice.parallel`; it counts the pages it shares with the main process, so main + worker
bounds the run's memory from above). When PrusaSlicer is installed
(``prusa-slicer`` on PATH), it slices the same body with the same layer height, walls and
infill, and the ratio of our time to its time is printed. Each row also gives the print
itself as the G-code's estimate says: hours, tool changes and the minutes spent waiting for
heat at the switches. ``--baseline REV`` runs every case a second time with the code of git
revision REV (checked out in a temporary worktree), printed below it, to show what a change
did to the print time.
"""

from __future__ import annotations

import contextlib
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
from inputs import TemplateTimer, generated_cases  # noqa: E402  (the folder is not a package)

SHARED = ROOT.parent / "shared" / "models"
CASES = [(f"example {name}", ROOT / "examples" / name / "model.stl",
          ROOT / "examples" / name / "points.json", None) for name in ("keypad-4", "pebble",
                                                                       "dome")]
CASES += [(f"{name} {wiring}", SHARED / f"{name}.stl", SHARED / f"selection_{name}.json", wiring)
          for name in ("keypad_4", "keypad_9") for wiring in ("single", "double")
          if (SHARED / f"{name}.stl").exists()]


def run_one(model: str, points: str, wiring: str | None, out: str) -> None:
    """Child process: run the pipeline, print stage times and peak memory as JSON."""
    from tpslice.files import write_files_atomically
    from tpslice.pipeline import run_print
    from tpslice.profiles import load_profile

    stages: dict[str, float] = {}

    @contextlib.contextmanager
    def step(name: str):
        start = time.perf_counter()
        yield
        stages[name] = stages.get(name, 0.0) + time.perf_counter() - start

    start = time.perf_counter()
    with TemplateTimer() as templates:
        result = run_print(Path(model), Path(points), load_profile("snapmaker-j1s", "printer"),
                           load_profile("pla", "material"),
                           load_profile("protopasta-cdp", "material"),
                           load_profile("arduino-uno-r4", "board"), wiring, step=step)
    write_files_atomically({Path(out): result.gcode.text})
    total = time.perf_counter() - start
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    # Forked workers share the parent's pages until they write them: their peak RSS counts
    # those shared pages too, so parent + largest worker bounds the whole from above.
    worker_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    printed = result.report["print"]
    print(json.dumps({"stages": stages, "total_s": total, "template_s": sum(templates.seconds),
                      "templates": len(templates.seconds), "peak_mb": peak_mb,
                      "worker_mb": worker_mb, "layers": printed["layers"],
                      "mb": len(result.gcode.text) / 1e6,
                      "print_h": printed["estimated_time_s"] / 3600,
                      "switches": printed["tool_changes"],
                      "wait_min": printed.get("heat_wait_s", float("nan")) / 60}))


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


@contextlib.contextmanager
def baseline_package(revision: str):
    """A folder to put first on PYTHONPATH so that ``import tpslice`` is ``revision``'s."""
    with tempfile.TemporaryDirectory() as tmp:
        tree = Path(tmp) / "tree"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "-q", "--detach", str(tree),
                        revision], check=True)
        try:
            shim = Path(tmp) / "shim"
            shim.mkdir()
            (shim / "tpslice").symlink_to(tree / "slicer")
            yield shim
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(tree)],
                           check=False)


def run_case(model: Path, points: Path, wiring: str | None, out: Path,
             path: Path | None = None) -> dict | str:
    """Figures of one run in a child process (with ``path`` first on PYTHONPATH), or the
    last line of its error."""
    args = [sys.executable, __file__, "--child", str(model), str(points), str(out)]
    env = dict(os.environ, PYTHONPATH=str(path)) if path else None
    done = subprocess.run(args + ([wiring] if wiring else []), capture_output=True, text=True,
                          check=False, env=env)
    if done.returncode != 0:
        return (done.stderr.strip().splitlines() or ["no output"])[-1]
    return json.loads(done.stdout.strip().splitlines()[-1])


def row(label: str, figures: dict | str, prusa: float | None) -> str:
    """One printed row."""
    if isinstance(figures, str):
        return f"{label:<22} failed: {figures}"
    ratio = f"{figures['total_s'] / prusa:6.1f}" if prusa else "     -"
    prusa_text = f"{prusa:8.1f}" if prusa else "       -"
    stages = ", ".join(f"{k} {v:.1f}" for k, v in figures["stages"].items())
    routed = f"{figures['template_s']:.1f}/{figures['templates']}"
    return (f"{label:<22} {figures['total_s']:8.1f} {routed:>8} {figures['peak_mb']:8.0f} "
            f"{figures['worker_mb']:7.0f} {figures['layers']:6d} {figures['mb']:6.1f} "
            f"{prusa_text} {ratio} {figures['print_h']:7.2f} {figures['switches']:5d} "
            f"{figures['wait_min']:6.1f}  {stages}")


def main() -> None:
    if len(sys.argv) in (5, 6) and sys.argv[1] == "--child":
        run_one(sys.argv[2], sys.argv[3], sys.argv[5] if len(sys.argv) == 6 else None,
                sys.argv[4])
        return
    baseline = sys.argv[sys.argv.index("--baseline") + 1] if "--baseline" in sys.argv else None
    print(f"{'model':<22} {'total s':>8} {'routing':>8} {'peak MB':>8} {'worker':>7} "
          f"{'layers':>6} {'MB':>6}"
          f" {'prusa s':>8} {'ratio':>6} {'print h':>7} {'tools':>5} {'wait m':>6}  stages (s)")
    with tempfile.TemporaryDirectory() as tmp, contextlib.ExitStack() as stack:
        folder = Path(tmp)
        old = stack.enter_context(baseline_package(baseline)) if baseline else None
        if shutil.which("prusa-slicer") is None:
            print("PrusaSlicer not found (no prusa-slicer on PATH): no ratios")
        cases = CASES + generated_cases(folder)
        wanted = [w for w in sys.argv[1:] if w != "--baseline" and w != baseline]
        for label, model, points, wiring in cases:
            if wanted and not any(w in label for w in wanted):
                continue
            figures = run_case(model, points, wiring, folder / "out.gcode")
            prusa = prusa_seconds(model, folder)
            print(row(label, figures, prusa), flush=True)
            if old is not None:
                before = run_case(model, points, wiring, folder / "old.gcode", old)
                print(row(f"  @{baseline}", before, prusa), flush=True)


if __name__ == "__main__":
    main()
