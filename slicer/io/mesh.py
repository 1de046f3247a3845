"""Load a user's model: read it, close it up, check it, and place it on the bed.

Takes a mesh file (STL binary or ASCII, OBJ, PLY, 3MF: what trimesh reads) and the printer
profile; returns the solid in printer coordinates with the transform from the file's
coordinates, plus the file's triangles in file order (selection files index them). Vertices
are merged; separate bodies (a plate with key bumps resting on it, a hollow part's inner
shell) are joined by `tpslice.io.bodies`, which refuses loose parts.
Refuses open, inconsistently wound or self-intersecting meshes (naming where the defect is),
models whose size suggests metres or inches (with the ``--scale`` that fixes them), and models
that do not fit the printer in any of the four 90° yaw turns. Self-intersection shows in the
voxel grid's winding numbers (see `tpslice.geometry.voxels`), which routing then reuses.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import networkx as nx
import numpy as np
import trimesh

from tpslice.errors import InputError
from tpslice.geometry.voxels import VoxelGrid, voxelize
from tpslice.io.bodies import join_bodies
from tpslice.profiles import Profile

SUPPORTED_SUFFIXES = (".stl", ".obj", ".ply", ".3mf", ".off", ".glb", ".gltf")
#: Largest coordinate a model may have, mm (beyond it the file is garbage, not a big model).
MAX_COORDINATE_MM = 1e9


@dataclass(frozen=True, eq=False)
class Model:
    """A checked, placed model.

    Attributes
    ----------
    mesh
        Closed, consistently wound solid in printer coordinates, mm.
    transform
        (4, 4) matrix taking the file's coordinates (after ``--scale``) to printer coordinates.
    file_triangles
        (F, 3, 3) the file's triangles in file order, file coordinates (after ``--scale``), mm.
    path
        Where it was read from.
    bodies
        How many separate bodies were unioned.
    grid
        The solid voxelised at the routing resolution (printer coordinates).
    """

    mesh: trimesh.Trimesh
    transform: np.ndarray
    file_triangles: np.ndarray
    path: Path
    bodies: int
    grid: VoxelGrid

    def to_printer(self, points_mm: np.ndarray) -> np.ndarray:
        """(n, 3) file coordinates → printer coordinates."""
        return trimesh.transform_points(np.asarray(points_mm, float).reshape(-1, 3),
                                        self.transform)

    def directions_to_printer(self, vectors: np.ndarray) -> np.ndarray:
        """(n, 3) directions (normals) in file coordinates → printer coordinates."""
        return np.asarray(vectors, float).reshape(-1, 3) @ self.transform[:3, :3].T


@dataclass(frozen=True)
class ModelOptions:
    """How to read a model (the slice command's model options).

    Attributes
    ----------
    scale
        Factor applied to the file's coordinates first (``--scale``).
    keep_position
        Keep the file's coordinates instead of centring the model on the bed.
    allow_loose
        Print parts that touch no other body where they are (``--allow-loose``).
    """

    scale: float = 1.0
    keep_position: bool = False
    allow_loose: bool = False


def load_model(path: Path, printer: Profile, scale: float = 1.0,
               keep_position: bool = False, allow_loose: bool = False) -> Model:
    """Read, check and place a model.

    Parameters
    ----------
    path
        Mesh file, mm.
    printer
        Printer profile (printable volume).
    scale
        Factor applied to the file's coordinates first (``--scale``).
    keep_position
        Keep the file's coordinates instead of putting the model on the bed, centred.
    allow_loose
        Print parts that touch no other body where they are (``--allow-loose``).

    Raises
    ------
    InputError
        Unreadable file, open or inconsistently wound mesh, a loose part or a body that cannot
        be joined (see `tpslice.io.bodies`), implausible size, does not fit.
    """
    path = Path(path)
    raw = _read(path)
    if scale != 1.0:
        with np.errstate(all="ignore"):  # an overflow is refused just below, in one line
            raw.apply_scale(scale)
    file_triangles = np.array(raw.triangles)
    _check_coordinates(path, file_triangles, scale)
    mesh = trimesh.Trimesh(raw.vertices, raw.faces, process=True, validate=True)
    mesh.merge_vertices()
    _check_closed(path, mesh)
    if not mesh.is_winding_consistent:
        raise InputError(f"{path}: the triangles' winding is inconsistent (some faces point "
                         "inwards); repair the mesh so that every normal points outwards")
    if mesh.volume < 0:
        mesh.invert()
    bodies = mesh.split(only_watertight=False)
    if len(bodies) > 1:
        mesh = join_bodies(path, list(bodies), allow_loose)
        _check_closed(path, mesh)
    _check_size(path, mesh, printer, scale)
    transform = _placement(path, mesh, printer, keep_position, scale)
    mesh.apply_transform(transform)
    grid = voxelize(mesh, printer["template.voxel_fraction"] * float(mesh.extents.max()))
    overlap = grid.self_overlap_mm()
    if overlap is not None:
        low, high = (model_point for model_point in trimesh.transform_points(
            np.array(overlap), np.linalg.inv(transform)))
        box = " × ".join(f"{min(a, b):.1f}…{max(a, b):.1f}" for a, b in zip(low, high,
                                                                            strict=True))
        raise InputError(f"{path}: the surface intersects itself: the region around x, y, z = "
                         f"{box} mm is enclosed twice (or inside out); repair the mesh into "
                         "one non-overlapping solid")
    return Model(mesh, transform, file_triangles, path, len(bodies), grid)


def _read(path: Path) -> trimesh.Trimesh:
    if not path.is_file():
        raise InputError(f"{path}: the model file does not exist; check the path")
    if path.suffix.lower() not in SUPPORTED_SUFFIXES:
        raise InputError(f"{path}: cannot read {path.suffix or 'files without an extension'}; "
                         f"use one of {', '.join(SUPPORTED_SUFFIXES)}")
    try:
        # NaN or huge coordinates warn in trimesh's arithmetic; they are refused in one line.
        with np.errstate(all="ignore"):
            loaded = trimesh.load(path, force="mesh", process=False)
    except Exception as err:  # trimesh raises many types for broken files
        raise InputError(f"{path}: is not a readable mesh ({type(err).__name__}: {err}); "
                         "export it again as STL") from None
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise InputError(f"{path}: holds no triangles; export the solid as a mesh (STL)")
    return loaded


def _check_coordinates(path: Path, triangles: np.ndarray, scale: float) -> None:
    """Refuse NaN, infinite or absurdly large coordinates (a broken export or a bad
    ``--scale``), naming the first triangle that has one."""
    with np.errstate(invalid="ignore", over="ignore"):
        bad = ~(np.abs(triangles) <= MAX_COORDINATE_MM).all(axis=(1, 2))
    if bad.any():
        first = int(np.argmax(bad))
        scaled = f" after --scale {scale:g}" if scale != 1.0 else ""
        raise InputError(f"{path}: {int(bad.sum())} triangle(s) have coordinates that are not "
                         f"numbers or beyond {MAX_COORDINATE_MM:g} mm{scaled}, the first is "
                         f"triangle {first} ({_fmt_triangle(triangles[first])}); export the "
                         "model again" + (" or check --scale" if scaled else ""))


def _fmt_triangle(triangle: np.ndarray) -> str:
    return "; ".join(" ".join(f"{v:g}" for v in corner) for corner in triangle)


def _check_closed(path: Path, mesh: trimesh.Trimesh) -> None:
    edges = mesh.edges_sorted
    once = trimesh.grouping.group_rows(edges, require_count=1)
    if len(once) == 0:
        if not mesh.is_watertight:
            raise InputError(f"{path}: some edges are shared by more than two triangles (the "
                             "mesh is not manifold); repair it into a single closed solid")
        return
    open_edges = edges[once]
    graph = nx.Graph()
    graph.add_edges_from(open_edges.tolist())
    holes = sorted(nx.connected_components(graph), key=len, reverse=True)
    worst = np.array(sorted(holes[0]))
    low, high = mesh.vertices[worst].min(axis=0), mesh.vertices[worst].max(axis=0)
    box = " × ".join(f"{a:.1f}…{b:.1f}" for a, b in zip(low, high, strict=True))
    raise InputError(f"{path}: the mesh is not closed: {len(open_edges)} open edges in "
                     f"{len(holes)} hole(s), the largest around x, y, z = {box} mm; close the "
                     "holes (e.g. with a mesh repair tool) and try again")


def _check_size(path: Path, mesh: trimesh.Trimesh, printer: Profile, scale: float) -> None:
    extents = mesh.extents
    if extents is None or len(mesh.faces) == 0 or not float(extents.max()) > 1e-6:
        # trimesh merges vertices closer than 1e-8: a model that small has nothing left.
        raise InputError(f"{path}: at --scale {scale:g} the model is under 0.000001 mm, "
                         "nothing to print; check the file's units and --scale")
    largest = float(extents.max())
    volume = _printable(printer)
    size = " × ".join(f"{e:.3g}" for e in extents)
    if largest < 1.0:
        if largest * 1000 < 15.0:
            raise InputError(f"{path}: the model is only {size} mm; give --scale to make it "
                             "printer millimetres (the model's own units times --scale)")
        raise InputError(f"{path}: the model is only {size} mm; it looks like it is in metres: "
                         f"add --scale {1000 * scale:g}")
    if largest < 15.0 and _fits(extents * 25.4, volume):
        raise InputError(f"{path}: the model is only {size} mm, too small for 12 mm "
                         f"touchpoints; if it is in inches add --scale {25.4 * scale:g}")


def _printable(printer: Profile) -> np.ndarray:
    for axis in ("x", "y"):
        low, high = printer[f"bed.min_{axis}_mm"], printer[f"bed.max_{axis}_mm"]
        if not low < high:
            raise InputError(f"printer profile {printer.name!r}: bed.min_{axis}_mm {low:g} is "
                             f"not below bed.max_{axis}_mm {high:g}; the bed has no width "
                             f"in {axis.upper()}: make the minimum the smaller")
    return np.array([printer["bed.max_x_mm"] - printer["bed.min_x_mm"],
                     printer["bed.max_y_mm"] - printer["bed.min_y_mm"], printer["bed.max_z_mm"]])


def _fits(extents: np.ndarray, volume: np.ndarray) -> bool:
    return bool(np.all(extents <= volume) or np.all(extents[[1, 0, 2]] <= volume))


def _placement(path: Path, mesh: trimesh.Trimesh, printer: Profile,
               keep_position: bool, scale: float = 1.0) -> np.ndarray:
    volume = _printable(printer)
    extents = mesh.extents
    size = " × ".join(f"{e:.1f}" for e in extents)
    limit = " × ".join(f"{v:g}" for v in volume)
    if keep_position:
        low, high = mesh.bounds
        inside = (low[0] >= printer["bed.min_x_mm"] - 1e-6 and low[1] >= printer["bed.min_y_mm"]
                  - 1e-6 and low[2] >= -1e-6 and high[0] <= printer["bed.max_x_mm"] + 1e-6
                  and high[1] <= printer["bed.max_y_mm"] + 1e-6
                  and high[2] <= printer["bed.max_z_mm"] + 1e-6)
        if not inside:
            raise InputError(f"{path}: with --keep-position the model spans "
                             f"{np.round(low, 1).tolist()} to {np.round(high, 1).tolist()} mm, "
                             "outside the printable volume; drop --keep-position")
        return np.eye(4)
    if np.all(extents <= volume):
        rotation = np.eye(4)
    elif np.all(extents[[1, 0, 2]] <= volume):
        rotation = trimesh.transformations.rotation_matrix(np.pi / 2, [0, 0, 1])
    else:
        # The largest factor that fits in one of the two turns, on top of --scale, rounded
        # down to two significant digits (so that it still fits).
        shrink = scale * max(float(np.min(volume / extents)),
                             float(np.min(volume[[1, 0, 2]] / extents)))
        digits = 10.0 ** (np.floor(np.log10(shrink)) - 1)
        raise InputError(f"{path}: the model is {size} mm and the printer takes {limit} mm in "
                         f"none of its four 90° turns; scale it down (--scale "
                         f"{np.floor(shrink / digits * (1 + 1e-12)) * digits:.2g} fits)")
    rotated = trimesh.transform_points(mesh.vertices, rotation)
    low, high = rotated.min(axis=0), rotated.max(axis=0)
    centre = np.array([(printer["bed.min_x_mm"] + printer["bed.max_x_mm"]) / 2,
                       (printer["bed.min_y_mm"] + printer["bed.max_y_mm"]) / 2])
    shift = np.array([centre[0] - (low[0] + high[0]) / 2, centre[1] - (low[1] + high[1]) / 2,
                      -low[2]])
    return trimesh.transformations.translation_matrix(shift) @ rotation
