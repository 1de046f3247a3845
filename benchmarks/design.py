"""Benchmark of the circuit template (run: python benchmarks/design.py [WORD…]).

For each reference model (single and double wire), each example, a generated 250 000-triangle
torus and the generated inputs of `benchmarks/inputs.py` (the 16-key pad in single and double
wire, the organic figure), in a fresh process each: the time to read the model and points, to
build the template (graph and routing; "routing" is the pipeline's whole routing stage, which
also finds the resistance the conduits need, "cpu" its CPU time in this process: what the
stage costs however busy the machine is), and to design the resistances, with the process's
peak memory; only the cases whose label contains one of the WORDs, if any are given. Targets on
the dev machine (2 cores): keypad_4 template ≤ 3 s, keypad_9 ≤ 6 s, the 250 000-triangle model
≤ 15 s, peak memory ≤ 2 GB; routing ≤ 10 s and peak memory ≤ 1.5 GB on every example and
generated input.
"""

from __future__ import annotations

import json
import multiprocessing
import resource
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
from inputs import TemplateTimer, generated_cases  # noqa: E402  (the folder is not a package)

SHARED = ROOT.parent / "shared" / "models"


def _torus(folder: Path) -> tuple[Path, Path]:
    """A 250 000-triangle torus with six touchpoints on top and a wire on its outer side."""
    import numpy as np
    import trimesh

    mesh = trimesh.creation.torus(major_radius=60, minor_radius=22, major_sections=500,
                                  minor_sections=250)
    model = folder / "torus.stl"
    mesh.export(model)
    touch = []
    for k in range(6):
        angle = 2 * np.pi * k / 6 + 0.3
        touch.append({"name": f"t{k + 1}",
                      "position": [60 * np.cos(angle), 60 * np.sin(angle), 22.0]})
    points = folder / "torus.json"
    points.write_text(json.dumps({"version": 1, "wiring": "double",
                                  "connections": [{"name": "in", "position": [82.0, 0.0, 0.0]},
                                                  {"name": "out", "position": [-82.0, 0.0, 0.0]}],
                                  "touchpoints": touch}))
    return model, points


def _measure(args: tuple[str, str, str | None], queue: multiprocessing.Queue) -> None:
    try:
        queue.put(_run(*args))
    except Exception as err:  # report, do not hang the parent
        queue.put(err)


def _run(model_path: str, points_path: str, wiring: str | None) -> tuple:
    from tpslice.io.mesh import load_model
    from tpslice.io.points import read_points
    from tpslice.pipeline import run_design
    from tpslice.profiles import load_profile

    printer, trace = load_profile("snapmaker-j1s"), load_profile("protopasta-cdp")
    board = load_profile("arduino-uno-r4")
    times: dict[str, float] = {}
    started = time.perf_counter()
    model = load_model(Path(model_path), printer)
    points = read_points(Path(points_path), model, printer, wiring)  # type: ignore[arg-type]
    times["read"] = time.perf_counter() - started

    def step(name: str):
        import contextlib

        @contextlib.contextmanager
        def timed():
            begun, cpu = time.perf_counter(), time.process_time()
            yield
            times[name] = times.get(name, 0.0) + time.perf_counter() - begun
            times[f"{name} cpu"] = times.get(f"{name} cpu", 0.0) + time.process_time() - cpu

        return timed()

    started = time.perf_counter()
    with TemplateTimer() as templates:
        run = run_design(Path(model_path), Path(points_path), printer, trace, board,
                         wiring, step=step)  # type: ignore[arg-type]
    times["total"] = time.perf_counter() - started
    times["template"] = sum(templates.seconds)
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return (len(model.mesh.faces), len(points.touchpoints), times, peak_mb,
            run.design.external_resistor_ohm)


def main() -> None:
    cases: list[tuple[str, Path, Path, str | None]] = []
    if SHARED.is_dir():
        for name in ("keypad_4", "keypad_9"):
            for wiring in ("single", "double"):
                cases.append((f"{name} {wiring}", SHARED / f"{name}.stl",
                              SHARED / f"selection_{name}.json", wiring))
    for example in ("keypad-4", "pebble", "dome"):
        folder = ROOT / "examples" / example
        cases.append((example, folder / "model.stl", folder / "points.json", None))
    scratch = Path(tempfile.mkdtemp())
    model, points = _torus(scratch)
    cases.append(("torus 250k", model, points, None))
    cases += generated_cases(scratch)
    wanted = sys.argv[1:]  # words a label must contain one of; none: every case
    cases = [case for case in cases if not wanted or any(w in case[0] for w in wanted)]
    context = multiprocessing.get_context("spawn")
    print(f"{'model':<16} {'triangles':>9} {'points':>6} {'read':>6} {'template':>8} "
          f"{'routing':>8} {'cpu':>6} "
          f"{'capacity':>8} {'design':>7} {'total':>6} {'peak MB':>8}")
    for label, model_path, points_path, wiring in cases:
        queue = context.Queue()
        process = context.Process(target=_measure,
                                  args=((str(model_path), str(points_path), wiring), queue))
        process.start()
        result = queue.get()
        process.join()
        if isinstance(result, Exception):
            print(f"{label:<16} failed: {str(result).splitlines()[0]}")
            continue
        faces, n, times, peak, _ = result
        print(f"{label:<16} {faces:>9} {n:>6} {times['read']:>6.2f} {times['template']:>8.2f} "
              f"{times.get('routing the conduits', 0):>8.2f} "
              f"{times.get('routing the conduits cpu', 0):>6.2f} "
              f"{times.get('rating conduit capacity', 0):>8.2f} "
              f"{times.get('designing the resistances', 0):>7.2f} {times['total']:>6.2f} "
              f"{peak:>8.0f}")


if __name__ == "__main__":
    main()
