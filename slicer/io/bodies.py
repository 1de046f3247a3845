"""Join a model's separate bodies into one solid, refusing loose parts and broken bodies.

A model file often holds several closed bodies: key bumps resting on a plate, a hollow part's
inner shell (wound inwards, a cavity), or a part that floats. Bodies that touch or overlap
(within `TOUCH_MM`) are unioned with manifold3d and cavities are cut out of the result. A part
that touches nothing cannot print where it is modelled, and a touchpoint on it could never be
wired: it is an error naming the part, its bounding box and its gap to the nearest other body,
unless the user allows loose parts.
"""

from __future__ import annotations

from pathlib import Path

import networkx as nx
import numpy as np
import trimesh

from tpslice.errors import InputError

#: Bodies closer than this count as touching: a printed layer (0.24 mm) fuses them.
TOUCH_MM = 0.05


def join_bodies(path: Path, bodies: list[trimesh.Trimesh], allow_loose: bool = False
                ) -> trimesh.Trimesh:
    """One solid from a model's closed, consistently wound bodies.

    Parameters
    ----------
    path
        The model file, for messages.
    bodies
        The file's connected components (file coordinates after ``--scale``, mm), each closed.
    allow_loose
        Keep parts that touch no other body (``--allow-loose``).

    Raises
    ------
    InputError
        A loose part (unless allowed), a body wound inside out that encloses nothing, or a
        boolean that fails; each names the body by its bounding box.
    """
    solids = [b for b in bodies if b.volume > 0]
    cavities = [b for b in bodies if b.volume <= 0]
    for cavity in cavities:
        if not any(_inside(cavity, solid) for solid in solids):
            raise InputError(f"{path}: the body at {_box(cavity)} mm is wound inside out (its "
                             "normals point inwards) but lies in no other body; flip its "
                             "normals")
    if not allow_loose:
        _refuse_loose(path, solids)
    try:
        joined = trimesh.boolean.union(solids, engine="manifold")
        for cavity in cavities:
            hole = cavity.copy()
            hole.invert()
            joined = trimesh.boolean.difference([joined, hole], engine="manifold")
    except (ValueError, RuntimeError) as err:
        raise InputError(f"{path}: its {len(bodies)} bodies cannot be joined into one solid "
                         f"({err}); repair the mesh into one closed solid") from None
    return joined


def _refuse_loose(path: Path, solids: list[trimesh.Trimesh]) -> None:
    graph = nx.Graph()
    graph.add_nodes_from(range(len(solids)))
    for i in range(len(solids)):
        for j in range(i + 1, len(solids)):
            if _gap_mm(solids[i], solids[j], TOUCH_MM) <= TOUCH_MM:
                graph.add_edge(i, j)
    parts = sorted(nx.connected_components(graph),
                   key=lambda part: -sum(solids[k].volume for k in part))
    if len(parts) == 1:
        return
    loose = sorted(parts[1], key=lambda k: -solids[k].volume)[0]
    others = [solids[k] for k in range(len(solids)) if k not in parts[1]]
    gap = min(_gap_mm(solids[loose], other, np.inf) for other in others)
    raise InputError(f"{path}: a part at {_box(solids[loose])} mm touches nothing: it is "
                     f"{gap:.2f} mm from the nearest other body ({len(parts) - 1} loose "
                     f"part{'s' if len(parts) > 2 else ''} in all); move it onto the model, "
                     "or add --allow-loose to print it where it is")


def _gap_mm(a: trimesh.Trimesh, b: trimesh.Trimesh, within_mm: float) -> float:
    """Least distance from either body's vertices to the other's surface (0 when they overlap).

    Only vertices within ``within_mm`` of the other's bounding box are measured; without any,
    the gap is the bounding boxes' (at least ``within_mm``).
    """
    box_gap = float(np.linalg.norm(np.maximum(0.0, np.maximum(a.bounds[0] - b.bounds[1],
                                                              b.bounds[0] - a.bounds[1]))))
    if box_gap > within_mm:
        return box_gap
    best = np.inf
    for points_of, surface in ((a, b), (b, a)):
        near = points_of.vertices[np.all((points_of.vertices >= surface.bounds[0] - within_mm)
                                         & (points_of.vertices <= surface.bounds[1] + within_mm),
                                         axis=1)]
        if len(near):
            inside = trimesh.proximity.signed_distance(surface, near)  # > 0 inside
            best = min(best, float(max(0.0, -inside.max())))
    return best if np.isfinite(best) else max(box_gap, within_mm)


def _inside(inner: trimesh.Trimesh, outer: trimesh.Trimesh) -> bool:
    return bool(np.all(outer.contains(inner.vertices[:16])))


def _box(mesh: trimesh.Trimesh) -> str:
    low, high = mesh.bounds
    return "x, y, z = " + " × ".join(f"{a:.1f}…{b:.1f}" for a, b in zip(low, high, strict=True))
