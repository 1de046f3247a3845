"""Stage 1 of the pipeline: the circuit template of a model and its points.

Takes the checked model, the points and the printer profile (template sizes), plus the length
each resistor conduit must reach; returns a `CircuitTemplate`: the touchpoint and wiring
solids and every conduit's centreline, in printer coordinates. It does not choose resistances
and writes no files.
"""

from __future__ import annotations

import contextlib
import functools
import weakref
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
import trimesh
from scipy.spatial import cKDTree
from shapely.geometry import Point as ShapelyPoint

from tpslice.errors import InputError
from tpslice.geometry.polyline import polyline_length
from tpslice.geometry.voxels import VoxelGrid
from tpslice.io.mesh import Model
from tpslice.io.points import Point, Points
from tpslice.profiles import Profile
from tpslice.routing.graph import RoutingGraph, build_graph
from tpslice.routing.route import Endpoint, RoutingError, route_chain

#: Routing lattice spacing, about this fraction of the conduit diameter: the lattice takes
#: every k-th voxel (the distance field keeps the voxels' full resolution).
_LATTICE_FRACTION = 0.25
#: On a routing lattice of more than `_COARSE_ABOVE` nodes, searches run first on a coarse
#: lattice about this fraction of the conduit diameter apart (a multiple of the routing
#: lattice's spacing), then on the routing lattice within a corridor around the coarse path;
#: smaller lattices are searched directly.
_COARSE_FRACTION = 0.5
_COARSE_ABOVE = 250_000
_AUTO_ORDER_TRIES = 6


@dataclass(frozen=True, eq=False)
class PointSolid:
    """A touchpoint or wiring point and its conductive solid.

    Attributes
    ----------
    name
        The point's name.
    kind
        ``touchpoint`` or ``wiring``.
    position_mm, normal
        (3,) on the surface, printer coordinates; outward unit normal.
    mesh
        Touchpoint: its sphere clipped to the model. Wiring: its cylinder (half outside).
    """

    name: str
    kind: str
    position_mm: np.ndarray
    normal: np.ndarray
    mesh: trimesh.Trimesh


@dataclass(frozen=True, eq=False)
class ConduitPath:
    """A routed conduit.

    Attributes
    ----------
    from_name, to_name
        The points it joins.
    kind
        ``conductor`` (from a wiring point) or ``resistor`` (between touchpoints).
    centreline_mm
        (n, 3) printer mm, about 1 mm between samples.
    """

    from_name: str
    to_name: str
    kind: str
    centreline_mm: np.ndarray

    @property
    def length_mm(self) -> float:
        """Centreline length, mm."""
        return polyline_length(self.centreline_mm)


@dataclass(frozen=True, eq=False)
class CircuitTemplate:
    """Everything later stages need to know about the object's circuit.

    Attributes
    ----------
    model
        The placed model (mesh in printer coordinates and the transform from the file).
    wiring
        ``single`` or ``double``.
    connections, touchpoints
        Point solids, touchpoints in series order.
    conduits
        Series order: conductor, resistors…, [conductor].
    conduit_diameter_mm
        Tube diameter.
    voxel_mm
        Routing voxel size.
    min_lengths_mm
        Per conduit, the length routing was asked to reach (0 for a conductor), mm.
    """

    model: Model
    wiring: str
    connections: tuple[PointSolid, ...]
    touchpoints: tuple[PointSolid, ...]
    conduits: tuple[ConduitPath, ...]
    conduit_diameter_mm: float
    voxel_mm: float
    min_lengths_mm: tuple[float, ...] = ()

    def conduit_mesh(self, index: int) -> trimesh.Trimesh:
        """The tube of conduit ``index`` (swept circle)."""
        return _tube(self.conduits[index].centreline_mm, self.conduit_diameter_mm / 2)


def series_order(points: Points) -> Points:
    """The touchpoints in the order to chain them: as given, or (``"order": "auto"``) nearest
    neighbour from the wiring point."""
    if points.order == "given":
        return points
    remaining = list(points.touchpoints)
    position = np.array(points.connections[0].position_mm)
    ordered = []
    while remaining:
        distances = [np.linalg.norm(np.array(p.position_mm) - position) for p in remaining]
        ordered.append(remaining.pop(int(np.argmin(distances))))
        position = np.array(ordered[-1].position_mm)
    return replace(points, touchpoints=tuple(ordered))


def build_template(model: Model, points: Points, printer: Profile,
                   resistor_min_length_mm: float | Sequence[float] = 0.0,
                   insulation_gap_mm: float = 0.4,
                   seed: int = 0, earlier: CircuitTemplate | None = None
                   ) -> CircuitTemplate:
    """Place the point solids and route the conduits.

    Parameters
    ----------
    model
        Checked, placed model.
    points
        Checked points (file coordinates).
    printer
        Printer profile (the ``template.*`` sizes).
    resistor_min_length_mm
        Length every resistor conduit must reach (from the electrical design), mm; or one
        length per resistor conduit in series order.
    insulation_gap_mm
        PLA between conductors; conduits keep diameter + 2 gaps centre to centre.
    seed
        With ``"order": "auto"``, seeds the other orders tried when the nearest-neighbour
        chain cannot be routed.
    earlier
        A template of the same model and points routed with other lengths: where its
        touchpoint order is tried again, the conduits before the first whose length changed
        are taken from it.

    Raises
    ------
    InputError
        When a conduit cannot be routed, naming the points.
    """
    points = series_order(points)
    keep_out = printer["template.keep_out_mm"]
    diameter = printer["template.conduit_diameter_mm"]
    radius_tp = printer["template.touchpoint_diameter_mm"] / 2
    grid = model.grid
    pitch = grid.pitch_mm
    graph = _routing_graph(grid, keep_out, diameter)
    if len(graph.positions_mm) == 0:
        raise InputError(f"{model.path}: no part of the model is {keep_out:g} mm inside its "
                         "surface, so no conduit fits; use a thicker model")
    connections, endpoints_wire = _wiring_solids(model, points, printer, insulation_gap_mm)
    touchpoints, endpoints_tp = _touchpoint_solids(model, points, printer, insulation_gap_mm,
                                                   earlier)
    spacing = diameter + 2 * insulation_gap_mm
    orders = _orders_to_try(points, len(touchpoints), seed)
    failures: list[str] = []
    for order in orders:
        chain = [endpoints_wire[0], *(endpoints_tp[i] for i in order), *endpoints_wire[1:]]
        kinds, minimum = _kinds_and_minima(points.wiring, len(order) - 1,
                                           resistor_min_length_mm)
        names = tuple(touchpoints[i].name for i in order)
        reuse = None
        if earlier is not None and tuple(t.name for t in earlier.touchpoints) == names:
            reuse = (list(earlier.min_lengths_mm), [c.centreline_mm for c in earlier.conduits])
        try:
            conduits = _route_and_check(graph, grid, chain, kinds, minimum, spacing, keep_out,
                                        reuse, points.wiring == "single", radius_tp)
        except RoutingError as failure:
            failures.append(str(failure))
            continue
        return CircuitTemplate(model, points.wiring, tuple(connections),
                               tuple(touchpoints[i] for i in order), conduits, diameter, pitch,
                               tuple(minimum))
    tried = f" (tried {len(orders)} touchpoint orders)" if len(orders) > 1 else ""
    raise InputError(f"{points.source}: {failures[0]}{tried}")


def order_that_routes(model: Model, points: Points, printer: Profile,
                      resistor_min_lengths_mm: Sequence[float], insulation_gap_mm: float = 0.4,
                      seed: int = 0) -> tuple[str, ...] | None:
    """The series order ``"order": "auto"`` routes the points in, for points whose own order
    does not route.

    Parameters
    ----------
    model, points, printer, insulation_gap_mm, seed
        As for `build_template`.
    resistor_min_lengths_mm
        The lengths every resistor conduit is asked to reach, mm, tried in turn (as the
        pipeline does: the length it aims for, then the least it accepts).

    Returns
    -------
    tuple of str or None
        The touchpoints' names in the order of the first length that routes; None when none
        does in any order tried.
    """
    for length in resistor_min_lengths_mm:
        try:
            template = build_template(model, replace(points, order="auto"), printer, length,
                                      insulation_gap_mm, seed)
        except InputError:
            continue
        return tuple(t.name for t in template.touchpoints)
    return None


def order_advice(points: Points, order: tuple[str, ...]) -> str:
    """How to give ``points`` the touchpoint ``order`` (`order_that_routes`), in the terms of
    their file: names and ``"order"`` for a points file, group numbers for a selection."""
    file = points.source.name
    if points.selection:
        # A selection's touchpoint tpK is its group K (group 0 is the wiring point).
        groups = ", ".join(name.removeprefix("tp") for name in order)
        return (f"with the touchpoint groups in the order {groups} they do route: put the "
                f"groups of {file} in that order")
    return (f"in the order {', '.join(order)} they do route: list the touchpoints of {file} "
            "in that order, or set \"order\": \"auto\" in it")


#: Routing graphs by voxel grid, kept while the grid lives (routing again reuses them).
_GRAPHS: weakref.WeakKeyDictionary[VoxelGrid, dict[tuple[float, float], RoutingGraph]] = \
    weakref.WeakKeyDictionary()


def _routing_graph(grid: VoxelGrid, keep_out_mm: float, diameter_mm: float) -> RoutingGraph:
    """The routing graph of a grid for this keep-out and conduit diameter, with its coarse
    lattice; built once per grid."""
    graphs = _GRAPHS.setdefault(grid, {})
    key = (keep_out_mm, diameter_mm)
    if key not in graphs:
        stride = max(1, round(_LATTICE_FRACTION * diameter_mm / grid.pitch_mm))
        coarse = max(1, round(_COARSE_FRACTION * diameter_mm / (stride * grid.pitch_mm)))
        graphs[key] = build_graph(grid, keep_out_mm, stride, coarse, _COARSE_ABOVE)
    return graphs[key]


def _route_and_check(graph: RoutingGraph, grid: VoxelGrid, chain: list[Endpoint],
                     kinds: list[str], minimum: list[float], spacing_mm: float,
                     keep_out_mm: float, reuse: tuple[list[float], list[np.ndarray]] | None,
                     single_wire: bool, shared_radius_mm: float) -> tuple[ConduitPath, ...]:
    """The conduits of one touchpoint order, spaced apart. With ``reuse`` (an earlier
    routing's lengths and centrelines), first only the conduits whose length changed are
    routed again, clear of the others; where that fails, every conduit from the first of
    them on.

    Raises
    ------
    RoutingError
    """
    targets = {e.name: np.array(e.target_mm) for e in chain}

    def routed(keep_others: bool) -> tuple[ConduitPath, ...]:
        lines = route_chain(graph, grid, chain, minimum, spacing_mm, keep_out_mm, reuse,
                            single_wire, keep_others)
        conduits = tuple(ConduitPath(a.name, b.name, kind, line) for a, b, kind, line
                         in zip(chain, chain[1:], kinds, lines, strict=False))
        _check_spacing(conduits, targets, spacing_mm, shared_radius_mm, single_wire)
        return conduits

    if reuse is not None:
        with contextlib.suppress(RoutingError):
            return routed(keep_others=True)
    return routed(keep_others=False)


def _in_printer(model: Model, point: Point) -> tuple[np.ndarray, np.ndarray]:
    """A point's position and outward unit normal in printer coordinates."""
    position = model.to_printer(np.array([point.position_mm]))[0]
    normal = model.directions_to_printer(np.array([point.normal]))[0]
    return position, normal / np.linalg.norm(normal)


def _wiring_solids(model: Model, points: Points, printer: Profile, insulation_gap_mm: float
                   ) -> tuple[list[PointSolid], list[Endpoint]]:
    """Each wiring point's cylinder and the routing endpoint at its inner end."""
    diameter = printer["template.conduit_diameter_mm"]
    wire_r = printer["template.wiring_diameter_mm"] / 2
    wire_len = printer["template.wiring_length_mm"]
    connections, endpoints_wire = [], []
    for wire in points.connections:
        position, normal = _in_printer(model, wire)
        connections.append(PointSolid(wire.name, "wiring", position, normal,
                                      _cylinder(position, normal, wire_r, wire_len)))
        inner = position - normal * wire_len / 2
        # The conductor starts within three quarters of its radius of the cylinder's inner
        # end, so its tube overlaps the cylinder.
        endpoints_wire.append(Endpoint(wire.name, tuple(inner), 0.75 * diameter / 2,
                                       wire_r + diameter / 2 + insulation_gap_mm))
    return connections, endpoints_wire


def _touchpoint_solids(model: Model, points: Points, printer: Profile,
                       insulation_gap_mm: float, earlier: CircuitTemplate | None = None
                       ) -> tuple[list[PointSolid], list[Endpoint]]:
    """Each touchpoint's sphere clipped to the model and its routing endpoint; the solids of
    an ``earlier`` template of the same model and points are reused."""
    known = {t.name: t for t in earlier.touchpoints} if earlier is not None else {}
    diameter = printer["template.conduit_diameter_mm"]
    radius_tp = printer["template.touchpoint_diameter_mm"] / 2
    touchpoints, endpoints_tp = [], []
    for tp in points.touchpoints:
        position, normal = _in_printer(model, tp)
        r = tp.radius_mm or radius_tp
        if tp.name in known and np.array_equal(known[tp.name].position_mm, position):
            touchpoints.append(known[tp.name])
        else:
            sphere = trimesh.creation.icosphere(subdivisions=3, radius=r)
            sphere.apply_translation(position)
            solid = trimesh.boolean.intersection([sphere, model.mesh], engine="manifold")
            touchpoints.append(PointSolid(tp.name, "touchpoint", position, normal, solid))
        # A conduit may end up to a quarter diameter outside the sphere: its tube still
        # overlaps the touchpoint solid by a quarter diameter.
        endpoints_tp.append(Endpoint(tp.name, tuple(position), r + diameter / 4,
                                     r + diameter / 2 + insulation_gap_mm))
    return touchpoints, endpoints_tp


def _orders_to_try(points: Points, count: int, seed: int) -> list[list[int]]:
    """Touchpoint orders to route, first the series order."""
    orders = [list(range(count))]
    if points.order == "auto":
        # Nearest-neighbour first; if it cannot be routed, a few seeded shuffles.
        rng = np.random.default_rng(seed)
        orders += [[int(i) for i in rng.permutation(count)]
                   for _ in range(_AUTO_ORDER_TRIES)]
    return orders


def _kinds_and_minima(wiring: str, resistors: int,
                      resistor_min_length_mm: float | Sequence[float]
                      ) -> tuple[list[str], list[float]]:
    """Each conduit's kind in series order and the length it must reach (0 for a conductor),
    mm."""
    kinds = ["conductor"] + ["resistor"] * resistors
    if wiring == "double":
        kinds.append("conductor")
    lengths = iter(np.broadcast_to(np.asarray(resistor_min_length_mm, float),
                                   (resistors,)).tolist())
    return kinds, [next(lengths) if k == "resistor" else 0.0 for k in kinds]


def _check_spacing(conduits: tuple[ConduitPath, ...], targets: dict[str, np.ndarray],
                   spacing_mm: float, shared_radius_mm: float,
                   double_wire_helps: bool = True) -> None:
    """Every two conduits stay ``spacing_mm`` apart, centre to centre, except within
    ``shared_radius_mm`` of a point they share."""
    for i, first in enumerate(conduits):
        for second in conduits[i + 1:]:
            a, b = first.centreline_mm, second.centreline_mm
            shared = {first.from_name, first.to_name} & {second.from_name, second.to_name}
            for name in shared:
                a = a[np.linalg.norm(a - targets[name], axis=1) > shared_radius_mm]
                b = b[np.linalg.norm(b - targets[name], axis=1) > shared_radius_mm]
            if len(a) == 0 or len(b) == 0:
                continue
            distance = cKDTree(b).query(a)[0]
            worst = int(np.argmin(distance))
            if distance[worst] < spacing_mm - 1e-6:
                where = np.round(a[worst], 1).tolist()
                double = "double-wire (shorter resistors), " if double_wire_helps else ""
                raise RoutingError(
                    f"conduits {first.from_name} → {first.to_name} and "
                    f"{second.from_name} → {second.to_name} come {distance[worst]:.1f} mm "
                    f"close near {where} (printer mm; {spacing_mm:g} mm needed): the model "
                    f"has no room to keep them apart; use {double}fewer touchpoints, or move "
                    "the touchpoints apart")


def _cylinder(position: np.ndarray, normal: np.ndarray, radius: float,
              length: float) -> trimesh.Trimesh:
    transform = trimesh.geometry.align_vectors([0, 0, 1], normal)
    transform[:3, 3] = position
    return trimesh.creation.cylinder(radius=radius, height=length, sections=32,
                                     transform=transform)


@functools.lru_cache(maxsize=8)
def _circle(radius: float) -> ShapelyPoint:
    return ShapelyPoint(0, 0).buffer(radius, quad_segs=8)


def _tube(centreline: np.ndarray, radius: float) -> trimesh.Trimesh:
    return trimesh.creation.sweep_polygon(_circle(radius), centreline)
