"""The built-in body against PrusaSlicer's: T0 retractions, travel and time estimate.

Run from the repository's root: ``python benchmarks/body.py [WORD…] [--keep DIR]`` (only the
examples whose name holds one of the WORDs, if any are given; ``--keep`` leaves the body STL,
our body-only G-code and PrusaSlicer's in DIR). For each example it slices the model
with this tree's shipped profiles and counts, in the whole file, the body tool's retractions (the
travel ones, not the switches') and travel; then it writes the body's paths alone (every
island path: walls, skins, infill; not the PLA around the traces, the towers or the
switches) as a file of their own and takes its estimate less the start's heat-up, its
retractions and travel. PrusaSlicer (``prusa-slicer`` on PATH) slices the body (the model less
the conduit tubes and conductive solids, as balls swept along their samples, made with
manifold3d) with the same layer height, walls, skins, infill, line width, speeds,
accelerations and corner velocity, its own retraction defaults, and no cooling slowdown;
its ``; estimated printing time`` is read back (with the Marlin 2 flavour, the only kind
whose estimate takes the machine limits). The two bodies' toolpaths differ (PrusaSlicer lays
about a third more: more solid infill, bridges, denser gyroid lines), so the last row times
PrusaSlicer's own moves with our motion model, against its estimate of them. The issue's
targets: retractions ≤ 2× PrusaSlicer's, travel ≤ 1.5×, estimate within 10 %.
"""

from __future__ import annotations

import itertools
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import manifold3d
import numpy as np
import trimesh

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ("keypad-4", "pebble", "dome")


def body_mesh(model: trimesh.Trimesh, solids: tuple) -> trimesh.Trimesh:
    """The model less every swept solid (balls along their samples), printer mm."""
    cut = []
    for solid in solids:
        samples = np.atleast_2d(solid.samples_mm)
        balls = [manifold3d.Manifold.sphere(solid.radius_mm, 24).translate(tuple(p))
                 for p in samples]
        pairs = [manifold3d.Manifold.batch_hull([a, b]) for a, b in itertools.pairwise(balls)]
        cut += pairs or balls
    mesh = manifold3d.Mesh(vert_properties=np.asarray(model.vertices, np.float32),
                           tri_verts=np.asarray(model.faces, np.uint32))
    body = manifold3d.Manifold(mesh) - manifold3d.Manifold.batch_boolean(
        cut, manifold3d.OpType.Add)
    out = body.to_mesh()
    return trimesh.Trimesh(out.vert_properties[:, :3], out.tri_verts, process=False)


def t0_figures(text: str, printer) -> tuple[int, float]:
    """Travel retractions (pure E moves of a retraction's length) and travel, m, of T0."""
    from tests.parse import parse_gcode
    parsed = parse_gcode(text)
    length = printer["retraction.length_mm"]
    retractions = sum(1 for e in parsed.events if e.code == "E" and e.tool == 0
                      and e.value is not None and abs(e.value + length) < 1e-6)
    travels = parsed.travels
    mine = (travels.tool == 0) & (travels.e_mm == 0)
    return retractions, float(travels.length_mm[mine].sum()) / 1000


def ours(name: str, folder: Path) -> dict:
    """Our figures for one example, and the body mesh written for PrusaSlicer."""
    import tpslice.pipeline as pipeline
    from tpslice.gcode.writer import render_gcode
    from tpslice.model.toolpath import BODY_TOOL, CONDUCTIVE_TOOL, Layer, PrintPlan
    from tpslice.profiles.loader import load_profile_file

    # This tree's profiles, whatever an installed package or the user's folder holds.
    shipped = ROOT / "profiles"
    printer = load_profile_file(shipped / "printers" / "snapmaker-j1s.toml")
    body = load_profile_file(shipped / "materials" / "pla.toml")
    trace = load_profile_file(shipped / "materials" / "protopasta-cdp.toml")
    board = load_profile_file(shipped / "boards" / "arduino-uno-r4.toml")
    captured = {}
    plan_print = pipeline.plan_print

    def capture(slices, *args, **kwargs):
        captured["slices"] = slices
        captured["plan"] = plan_print(slices, *args, **kwargs)
        return captured["plan"]

    pipeline.plan_print = capture
    try:
        run = pipeline.run_print(ROOT / "examples" / name / "model.stl",
                                 ROOT / "examples" / name / "points.json", printer, body,
                                 trace, board)
    finally:
        pipeline.plan_print = plan_print
    retractions, travel = t0_figures(run.gcode.text, printer)
    plan = captured["plan"]
    layers = tuple(Layer(layer.index, layer.z_mm, layer.height_mm,
                         tuple(p for p in layer.toolpaths if p.island >= 0))
                   for layer in plan.layers)
    alone = render_gcode(PrintPlan(tuple(layer for layer in layers if layer.toolpaths), ()),
                         printer, {BODY_TOOL: body, CONDUCTIVE_TOOL: trace})
    (folder / f"{name}-body.gcode").write_text(alone.text)
    body_retractions, body_travel = t0_figures(alone.text, printer)
    solids = captured["slices"].solids
    mesh = body_mesh(run.design_run.model.mesh, (*solids.points, *solids.conduits))
    mesh.export(folder / f"{name}-body.stl")
    return {"retractions": retractions, "travel_m": travel,
            "body_retractions": body_retractions, "body_travel_m": body_travel,
            "body_estimate_s": alone.estimated_time_s - printer["estimate.heatup_s"],
            "printer": printer}


def prusa(stl: Path, printer, out: Path) -> dict | None:
    """PrusaSlicer's figures for the body STL with our settings, or None without it."""
    exe = shutil.which("prusa-slicer")
    if exe is None:
        return None
    p = printer
    settings = {
        "layer-height": p["layer.height_mm"], "first-layer-height": p["layer.height_mm"],
        "perimeters": p["body.wall_count"], "top-solid-layers": p["body.top_layers"],
        "bottom-solid-layers": p["body.bottom_layers"],
        "fill-density": f"{p['body.infill_percent']:g}%", "fill-pattern": "gyroid",
        "extrusion-width": 0.45, "perimeter-speed": p["speed.body_inner_wall_mm_s"],
        "small-perimeter-speed": p["speed.body_inner_wall_mm_s"],
        "external-perimeter-speed": p["speed.body_outer_wall_mm_s"],
        "infill-speed": p["speed.body_sparse_infill_mm_s"],
        "solid-infill-speed": p["speed.body_skin_mm_s"],
        "top-solid-infill-speed": p["speed.body_skin_mm_s"],
        "gap-fill-speed": p["speed.body_skin_mm_s"],
        "travel-speed": p["speed.body_travel_mm_s"],
        "first-layer-speed": p["speed.body_first_layer_mm_s"], "max-print-speed": 500,
        "machine-max-acceleration-extruding": p["motion.print_acceleration_mm_s2"],
        "machine-max-acceleration-travel": p["motion.travel_acceleration_mm_s2"],
        "machine-max-acceleration-retracting": p["motion.retract_acceleration_mm_s2"],
        "machine-max-acceleration-x": 20000, "machine-max-acceleration-y": 20000,
        "machine-max-feedrate-x": 500, "machine-max-feedrate-y": 500,
        "machine-max-jerk-x": p["motion.corner_velocity_mm_s"],
        "machine-max-jerk-y": p["motion.corner_velocity_mm_s"],
    }
    # Marlin 2: PrusaSlicer's estimate takes the machine limits only for a Marlin flavour.
    command = [exe, "--export-gcode", str(stl), "--output", str(out), "--no-cooling",
               "--gcode-flavor", "marlin2",
               *[word for key, value in settings.items() for word in (f"--{key}", str(value))]]
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        return None
    text = out.read_text()
    found = re.search(r"; estimated printing time \(normal mode\) = (.*)", text)
    seconds = sum(int(n) * {"d": 86400, "h": 3600, "m": 60, "s": 1}[unit]
                  for n, unit in re.findall(r"(\d+)([dhms])", found.group(1))) if found else 0
    retractions, travel, ours_s = absolute_e_figures(text, printer)
    return {"retractions": retractions, "travel_m": travel, "estimate_s": float(seconds),
            "our_model_s": ours_s}


def absolute_e_figures(text: str, printer) -> tuple[int, float, float]:
    """Retractions (E going back without XY), travel (m) and the time our motion model
    (`tpslice.gcode.timing`) gives its moves (s) of a one-tool G-code file."""
    from tpslice.gcode.timing import move_time_s, paths_time_s

    corner = printer["motion.corner_velocity_mm_s"]
    e, x, y, z, relative, retractions, travel = 0.0, None, None, 0.0, False, 0, 0.0
    feed, seconds, run, runs = 0.0, 0.0, [], []

    def close_run() -> None:
        if len(run) > 1:
            runs.append((np.array(run), feed))
        run.clear()

    for line in text.splitlines():
        words = line.split(";", 1)[0].split()
        if not words:
            continue
        if words[0] in ("M82", "M83"):
            relative = words[0] == "M83"
        elif words[0] == "G92":
            e = next((float(w[1:]) for w in words[1:] if w[0] == "E"), e)
        elif words[0] in ("G0", "G1"):
            values = {w[0]: float(w[1:]) for w in words[1:] if w[0] in "XYZEF"}
            if values.get("F", feed * 60) / 60 != feed:
                close_run()
                feed = values.get("F", feed * 60) / 60
            pushed = 0.0
            if "E" in values:
                pushed = values["E"] if relative else values["E"] - e
                e = e + pushed if relative else values["E"]
            moved = x is not None and ("X" in values or "Y" in values)
            step = float(np.hypot(values.get("X", x) - x, values.get("Y", y) - y)) if moved else 0
            if moved and pushed > 1e-9:
                run.extend([] if run else [(x, y)])
                run.append((values.get("X", x), values.get("Y", y)))
            else:
                close_run()
                if moved:
                    travel += step
                    seconds += move_time_s(step, feed, printer[
                        "motion.travel_acceleration_mm_s2"], corner)
                elif pushed:
                    retractions += pushed < -1e-9
                    seconds += move_time_s(abs(pushed), feed, printer[
                        "motion.retract_acceleration_mm_s2"], corner)
                if "Z" in values:
                    seconds += abs(values["Z"] - z) / feed
            x, y, z = values.get("X", x), values.get("Y", y), values.get("Z", z)
    close_run()
    seconds += float(paths_time_s([r for r, _ in runs], [f for _, f in runs],
                                  printer["motion.print_acceleration_mm_s2"], corner).sum())
    return retractions, travel / 1000, seconds


def main(words: list[str]) -> None:
    sys.path.insert(0, str(ROOT))
    keep = None
    if "--keep" in words:
        at = words.index("--keep")
        keep, words = Path(words[at + 1]), words[:at] + words[at + 2:]
    print(f"{'example':10} {'':22} {'all T0':>8} {'body':>8} {'Prusa':>8} {'all/P':>6} "
          f"{'body/P':>6}")
    with tempfile.TemporaryDirectory() as tmp:
        folder = keep or Path(tmp)
        for name in EXAMPLES:
            if words and not any(w in name for w in words):
                continue
            mine = ours(name, folder)
            theirs = prusa(folder / f"{name}-body.stl", mine["printer"],
                           folder / f"{name}-prusa.gcode") or {}
            hours = {k: v / 3600 for k, v in theirs.items() if k.endswith("_s")}
            rows = (("retractions", mine["retractions"], mine["body_retractions"],
                     theirs.get("retractions")),
                    ("travel m", mine["travel_m"], mine["body_travel_m"], theirs.get("travel_m")),
                    ("estimate h", None, mine["body_estimate_s"] / 3600, hours.get("estimate_s")),
                    ("our model on Prusa's h", None, hours.get("our_model_s"),
                     hours.get("estimate_s")))
            for label, whole, alone, other in rows:
                cells = [_cell(whole), _cell(alone), _cell(other),
                         _ratio(whole, other), _ratio(alone, other)]
                print(f"{name:10} {label:22} {' '.join(cells)}", flush=True)
        if shutil.which("prusa-slicer") is None:
            print("PrusaSlicer not found (no prusa-slicer on PATH): no comparison")


def _cell(value: float | None) -> str:
    if value is None:
        return f"{'-':>8}"
    return f"{value:8d}" if isinstance(value, int) else f"{value:8.2f}"


def _ratio(value: float | None, other: float | None) -> str:
    return f"{value / other:6.2f}" if value is not None and other else f"{'-':>6}"


if __name__ == "__main__":
    main(sys.argv[1:])
