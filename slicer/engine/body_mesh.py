"""The body the engine slices: the model minus the circuit's solids, as one closed mesh.

Takes the model's mesh and the `CircuitSolids` (printer mm); returns a watertight trimesh at
the printer position: the model less every touchpoint ball, wiring stub and conduit tube
(conductor and resistor), each built from the same swept balls whose per-layer sections the
built-in planner subtracts from the body (`tpslice.planning.conductive.SweptSolid`).
"""

from __future__ import annotations

import functools
import itertools

import manifold3d
import numpy as np
import trimesh

from tpslice.planning.conductive import CircuitSolids, SweptSolid

#: Segments round a ball's equator. The planner's section discs are 24-gons
#: (`tpslice.planning.slicing._unit_circle`) at any height; a 24-segment ball's coarse
#: latitudes cut up to 6 % less near its poles, a 32-segment one 2.5 % at most (48: 1 %, at
#: twice the time).
BALL_SEGMENTS = 32


@functools.lru_cache(maxsize=4)
def _unit_ball(segments: int = BALL_SEGMENTS) -> np.ndarray:
    """(k, 3) vertices of a unit ball's mesh."""
    ball = manifold3d.Manifold.sphere(1.0, segments).to_mesh()
    return np.asarray(ball.vert_properties, float)[:, :3]


def swept_manifold(solid: SweptSolid) -> manifold3d.Manifold:
    """The solid as a manifold: the union of the hulls of consecutive balls along it (one
    ball for a single sample)."""
    ball = _unit_ball() * solid.radius_mm
    samples = np.asarray(solid.samples_mm, float)
    if len(samples) == 1:
        return manifold3d.Manifold.hull_points(ball + samples[0])
    pieces = [manifold3d.Manifold.hull_points(np.vstack([ball + a, ball + b]))
              for a, b in itertools.pairwise(samples)]
    return manifold3d.Manifold.batch_boolean(pieces, manifold3d.OpType.Add)


def body_mesh(model_mesh: trimesh.Trimesh, solids: CircuitSolids) -> trimesh.Trimesh:
    """The model less every circuit solid (points and conduits), watertight.

    Parameters
    ----------
    model_mesh
        The closed model, printer mm.
    solids
        The circuit's solids (`tpslice.planning.conductive.circuit_solids`).

    Returns
    -------
    trimesh.Trimesh
        Closed, printer mm; empty (no faces) when nothing of the body is left.
    """
    cut = [swept_manifold(s) for s in (*solids.points, *solids.conduits)]
    model = manifold3d.Manifold(manifold3d.Mesh(
        np.asarray(model_mesh.vertices, np.float32), np.asarray(model_mesh.faces, np.uint32)))
    if cut:
        model = model - manifold3d.Manifold.batch_boolean(cut, manifold3d.OpType.Add)
    mesh = model.to_mesh()
    return trimesh.Trimesh(np.asarray(mesh.vert_properties, float)[:, :3],
                           np.asarray(mesh.tri_verts, np.int64), process=False)
