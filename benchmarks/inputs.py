"""Generated benchmark inputs: a 16-key pad and a large organic figure, written to a folder.

Both are built in code, deterministically (the same files on every run), so no large STL file
is kept in the repository:

- ``pad16``: a 167 × 166 × 37 mm block with 4 × 4 keys, each a 4 × 4 × 0.6 mm bump on the top
  on a 50 mm pitch; a touchpoint on every bump, chained row by row in a serpentine; the wire
  (single) or the two wires (double) on the front face;
- ``figure``: a smoothed figure standing on a plinth, a union of spheres and capsules (body,
  head, arms, legs), about 150 × 100 × 185 mm and ≥ 60 000 triangles; six touchpoints on
  its surface (head, chest, belly, both hands, back) and the wire on the plinth's side;
- ``remote``: a 50 × 140 × 18 mm slab with six round buttons in two columns, listed as a
  user reads them (top row first) and the wire on the bottom end: in that order the
  conduits do not fit (each lengthened conduit takes the room the next one needs), so the
  benchmarks let routing choose the order (``"order": "auto"``).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import trimesh

PAD_BLOCK_MM = (167.0, 166.0, 37.0)
PAD_KEY_MM = (4.0, 4.0, 0.6)
PAD_PITCH_MM = 50.0


def _union(meshes: list[trimesh.Trimesh]) -> trimesh.Trimesh:
    return trimesh.boolean.union(meshes, engine="manifold")


def _rounded(values: np.ndarray, digits: int = 3) -> list[float]:
    return [round(float(v), digits) for v in values]


def pad16(folder: Path) -> dict[str, tuple[Path, Path]]:
    """The 16-key pad's model and its points (single and double wire).

    Returns
    -------
    dict
        ``{"single": (model, points), "double": (model, points)}``, paths in ``folder``.
    """
    width, depth, height = PAD_BLOCK_MM
    block = trimesh.creation.box((width, depth, height))
    block.apply_translation([0, 0, height / 2])
    offsets = (np.arange(4) - 1.5) * PAD_PITCH_MM
    keys, touch = [], []
    for row, y in enumerate(offsets):
        # Serpentine: left to right on even rows, right to left on odd ones.
        for x in (offsets if row % 2 == 0 else offsets[::-1]):
            key = trimesh.creation.box(PAD_KEY_MM)
            key.apply_translation([x, y, height + PAD_KEY_MM[2] / 2])
            keys.append(key)
            touch.append({"name": f"tp{len(touch) + 1}",
                          "position": _rounded([x, y, height + PAD_KEY_MM[2]])})
    model = folder / "pad16.stl"
    _union([block, *keys]).export(model)
    front = {"normal": [0.0, -1.0, 0.0]}
    files = {}
    for wiring in ("single", "double"):
        wires = [{"name": "wire", "position": [0.0, -depth / 2, height / 2], **front}]
        if wiring == "double":
            wires = [{"name": "in", "position": [-20.0, -depth / 2, height / 2], **front},
                     {"name": "out", "position": [20.0, -depth / 2, height / 2], **front}]
        points = folder / f"pad16-{wiring}.json"
        points.write_text(json.dumps({"version": 1, "wiring": wiring, "connections": wires,
                                      "touchpoints": touch}, indent=1))
        files[wiring] = (model, points)
    return files


def _capsule(start: tuple[float, ...], end: tuple[float, ...], radius: float
             ) -> trimesh.Trimesh:
    a, b = np.array(start, float), np.array(end, float)
    axis = b - a
    capsule = trimesh.creation.capsule(height=float(np.linalg.norm(axis)), radius=radius,
                                       count=[32, 32])
    transform = trimesh.geometry.align_vectors([0, 0, 1], axis)
    transform[:3, 3] = (a + b) / 2
    capsule.apply_transform(transform)
    return capsule


def _figure_mesh() -> trimesh.Trimesh:
    body = trimesh.creation.icosphere(subdivisions=5, radius=1.0)
    body.apply_scale([34.0, 26.0, 48.0])
    body.apply_translation([0, 0, 95])
    head = trimesh.creation.icosphere(subdivisions=4, radius=25.0)
    head.apply_translation([0, 0, 160])
    parts = [body, head,
             _capsule((-26, 0, 118), (-62, 0, 78), 11.0),   # arms, hanging outwards
             _capsule((26, 0, 118), (62, 0, 78), 11.0),
             _capsule((-16, 0, 60), (-20, 0, 14), 14.0),    # legs onto the plinth
             _capsule((16, 0, 60), (20, 0, 14), 14.0),
             _capsule((0, 0, 130), (0, 0, 145), 13.0)]       # neck
    mesh = _union(parts).subdivide()
    trimesh.smoothing.filter_taubin(mesh, lamb=0.5, nu=-0.53, iterations=20)
    # The plinth joins after smoothing, so its side stays a cylinder for the wire.
    plinth = trimesh.creation.cylinder(radius=50.0, height=14.0, sections=128)
    plinth.apply_translation([0, 0, 7])
    return _union([mesh, plinth])


def _surface_point(mesh: trimesh.Trimesh, inside: tuple[float, ...],
                   direction: tuple[float, ...]) -> tuple[list[float], list[float]]:
    """Where a ray from an inside point leaves the surface, and the outward normal there."""
    start = np.array([inside], float)
    locations, _, faces = mesh.ray.intersects_location(start, np.array([direction], float))
    far = int(np.argmax(np.linalg.norm(locations - start, axis=1)))
    return _rounded(locations[far]), _rounded(mesh.face_normals[faces[far]], 4)


def figure(folder: Path) -> tuple[Path, Path]:
    """The organic figure's model and its points (single wire), paths in ``folder``."""
    mesh = _figure_mesh()
    model = folder / "figure.stl"
    mesh.export(model)
    rays = {"head": ((0, 0, 160), (0, -0.3, 1)), "chest": ((0, 0, 110), (0, -1, 0)),
            "belly": ((0, 0, 80), (0, -1, 0.1)), "back": ((0, 0, 100), (0, 1, 0)),
            "left hand": ((-62, 0, 78), (-1, 0, -1)), "right hand": ((62, 0, 78), (1, 0, -1))}
    touch = [{"name": name, "position": _surface_point(mesh, start, way)[0]}
             for name, (start, way) in rays.items()]
    position, normal = _surface_point(mesh, (0, 0, 7), (0, -1, 0))
    points = folder / "figure.json"
    points.write_text(json.dumps({"version": 1, "wiring": "single",
                                  "connections": [{"name": "wire", "position": position,
                                                   "normal": normal}],
                                  "touchpoints": touch}, indent=1))
    return model, points


REMOTE_SLAB_MM = (50.0, 140.0, 18.0)
REMOTE_BUTTONS_MM = ((-12.0, 40.0), (12.0, 40.0), (-12.0, 10.0), (12.0, 10.0), (-12.0, -20.0),
                     (12.0, -20.0))


def remote(folder: Path, order: str = "given") -> tuple[Path, Path]:
    """The remote's model and its points (single wire, buttons in reading order unless
    ``order`` is ``"auto"``), paths in ``folder``."""
    _, length, height = REMOTE_SLAB_MM
    slab = trimesh.creation.box(REMOTE_SLAB_MM)
    slab.apply_translation([0, 0, height / 2])
    buttons = []
    for x, y in REMOTE_BUTTONS_MM:
        button = trimesh.creation.cylinder(radius=5.0, height=1.0, sections=48)
        button.apply_translation([x, y, height + 0.5])
        buttons.append(button)
    model = folder / "remote.stl"
    _union([slab, *buttons]).export(model)
    touch = [{"name": f"b{k}", "position": [x, y, height + 1.0]}
             for k, (x, y) in enumerate(REMOTE_BUTTONS_MM, start=1)]
    points = folder / f"remote-{order}.json"
    points.write_text(json.dumps({"version": 1, "wiring": "single", "order": order,
                                  "connections": [{"name": "wire",
                                                   "position": [0.0, -length / 2, height / 2],
                                                   "normal": [0.0, -1.0, 0.0]}],
                                  "touchpoints": touch}, indent=1))
    return model, points


def generated_cases(folder: Path) -> list[tuple[str, Path, Path, str | None]]:
    """(label, model, points, wiring) of every generated input, written to ``folder``."""
    pad = pad16(folder)
    model, points = figure(folder)
    return [("pad16 single", *pad["single"], "single"),
            ("pad16 double", *pad["double"], "double"),
            ("figure", model, points, None),
            ("remote auto", *remote(folder, "auto"), None)]


class TemplateTimer:
    """Wall time of every `build_template` call of the pipeline, in seconds, while in use
    (`tpslice.pipeline` routes through its own name for it, which this replaces).

    Attributes
    ----------
    seconds
        One entry per call.
    """

    def __init__(self) -> None:
        self.seconds: list[float] = []

    def __enter__(self) -> TemplateTimer:
        import time

        from tpslice import pipeline

        self._original = original = pipeline.build_template

        def timed(*args, **kwargs):
            started = time.perf_counter()
            try:
                return original(*args, **kwargs)
            finally:
                self.seconds.append(time.perf_counter() - started)

        pipeline.build_template = timed
        return self

    def __exit__(self, *exc: object) -> None:
        from tpslice import pipeline

        pipeline.build_template = self._original
