"""Build the example models and their points.json (run: python examples/make_examples.py).

Every example is made here with trimesh, deterministically, so the files in the example folders
can be regenerated and checked:

- ``keypad-4``: a 80 × 80 × 16 mm plate with four 12 mm key bumps, single wire on its front;
- ``pebble``: a smooth freeform pebble (a superellipsoid, 150 × 100 × 36 mm) with 6
  touchpoints around its top, double wire on its flat underside;
- ``dome``: a 160 × 160 × 60 mm dome with 12 touchpoints in two rings, double wire on its rim.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import trimesh

HERE = Path(__file__).resolve().parent


def _on_surface(mesh: trimesh.Trimesh, xy: tuple[float, float]) -> list[float]:
    """The highest surface point above (x, y)."""
    origin = np.array([[xy[0], xy[1], mesh.bounds[1, 2] + 10]])
    locations, _, _ = mesh.ray.intersects_location(origin, np.array([[0, 0, -1.0]]))
    top = locations[np.argmax(locations[:, 2])]
    return [round(float(v), 3) for v in top]


def _side_point(mesh: trimesh.Trimesh, start: tuple[float, float, float],
                direction: tuple[float, float, float]) -> tuple[list[float], list[float]]:
    """Where a ray from inside leaves the surface, and the outward normal there."""
    locations, _, faces = mesh.ray.intersects_location(np.array([start]), np.array([direction]))
    far = int(np.argmax(np.linalg.norm(locations - start, axis=1)))
    normal = mesh.face_normals[faces[far]]
    return ([round(float(v), 3) for v in locations[far]],
            [round(float(v), 4) for v in normal])


def keypad() -> tuple[trimesh.Trimesh, dict]:
    plate = trimesh.creation.box((80, 80, 16))
    plate.apply_translation([0, 0, 8])
    keys = []
    for x in (-20, 20):
        for y in (-20, 20):
            key = trimesh.creation.cylinder(radius=6, height=2, sections=48)
            key.apply_translation([x, y, 17])
            keys.append(key)
    mesh = trimesh.boolean.union([plate, *keys], engine="manifold")
    names = ["one", "two", "three", "four"]
    centres = [(-20, -20), (-20, 20), (20, 20), (20, -20)]
    points = {"version": 1, "wiring": "single",
              "connections": [{"name": "wire", "position": [0.0, -40.0, 8.0],
                               "normal": [0.0, -1.0, 0.0]}],
              "touchpoints": [{"name": n, "position": [float(x), float(y), 18.0]}
                              for n, (x, y) in zip(names, centres, strict=True)]}
    return mesh, points


def pebble() -> tuple[trimesh.Trimesh, dict]:
    sphere = trimesh.creation.icosphere(subdivisions=4)
    v = sphere.vertices
    # A superellipsoid: flatter than an ellipsoid, so it stands and holds conduits well.
    exponent = 0.6
    shaped = np.sign(v) * np.abs(v) ** exponent
    shaped *= np.array([75.0, 50.0, 18.0])
    mesh = trimesh.Trimesh(shaped, sphere.faces, process=True)
    mesh.apply_translation([0, 0, -mesh.bounds[0, 2]])
    ring = [(-50, 0), (-25, 29), (25, 29), (50, 0), (25, -29), (-25, -29)]
    names = ["west", "north-west", "north-east", "east", "south-east", "south-west"]
    centre = mesh.bounds.mean(axis=0)
    wire1 = _side_point(mesh, (-6, 0, centre[2]), (0, 0, -1))
    wire2 = _side_point(mesh, (6, 0, centre[2]), (0, 0, -1))
    points = {"version": 1, "wiring": "double",
              "connections": [{"name": "wire-in", "position": wire1[0], "normal": wire1[1]},
                              {"name": "wire-out", "position": wire2[0], "normal": wire2[1]}],
              "touchpoints": [{"name": n, "position": _on_surface(mesh, xy)}
                              for n, xy in zip(names, ring, strict=True)]}
    return mesh, points


def dome() -> tuple[trimesh.Trimesh, dict]:
    sphere = trimesh.creation.icosphere(subdivisions=4)
    v = sphere.vertices.copy()
    v[:, 2] = np.maximum(v[:, 2], 0.0)  # the lower half flattened into a base
    mesh = trimesh.Trimesh(v * np.array([80.0, 80.0, 60.0]), sphere.faces, process=True)
    mesh.merge_vertices()
    mesh.update_faces(mesh.nondegenerate_faces())
    mesh.remove_unreferenced_vertices()
    trimesh.repair.fix_normals(mesh)
    touch = []
    for k in range(8):
        angle = 2 * np.pi * k / 8
        touch.append((55 * np.cos(angle), 55 * np.sin(angle)))
    for k in range(4):
        angle = 2 * np.pi * k / 4 + np.pi / 4
        touch.append((22 * np.cos(angle), 22 * np.sin(angle)))
    wire_in = _side_point(mesh, (0, -5, 6), (-1, 0, 0))
    wire_out = _side_point(mesh, (0, 5, 6), (-1, 0, 0))
    points = {"version": 1, "wiring": "double", "order": "given",
              "connections": [{"name": "wire-in", "position": wire_in[0], "normal": wire_in[1]},
                              {"name": "wire-out", "position": wire_out[0],
                               "normal": wire_out[1]}],
              "touchpoints": [{"name": f"pad-{k + 1}", "position": _on_surface(mesh, xy)}
                              for k, xy in enumerate(touch)]}
    return mesh, points


EXAMPLES = {"keypad-4": keypad, "pebble": pebble, "dome": dome}


def build(folder: Path, name: str) -> None:
    """Write ``model.stl`` and ``points.json`` of one example into ``folder``."""
    mesh, points = EXAMPLES[name]()
    folder.mkdir(parents=True, exist_ok=True)
    mesh.export(folder / "model.stl")
    (folder / "points.json").write_text(json.dumps(points, indent=2) + "\n")


def main() -> None:
    names = sys.argv[1:] or list(EXAMPLES)
    for name in names:
        build(HERE / name, name)
        print(f"wrote {HERE / name}/model.stl and points.json")


if __name__ == "__main__":
    main()
