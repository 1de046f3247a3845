"""Read the points a user chose: ``points.json`` v1, or the paper's selection files.

Takes the file (and, for the checks against the surface, the loaded model); returns the wiring
mode, the wiring points and the touchpoints in series order, in the file's coordinates. Every
field is validated and every problem reported at once, each naming the point and the value.

``points.json`` v1::

    {"version": 1, "wiring": "single",
     "connections": [{"name": "wire", "position": [x, y, z], "normal": [nx, ny, nz]}],
     "touchpoints": [{"name": "tail", "position": [x, y, z], "radius_mm": 6}, …],
     "order": "given"}

A selection file is a JSON array of groups, each a list of ints ``3·f + c`` (triangle f of the
model file, corner c). Group 0 is the first wiring point, the last group the second wiring
point (double-wire), the rest touchpoints in order. A group's point is the centroid of its
triangles nearest the mean of their centroids; a wiring point's normal is the group's
area-weighted normal.
"""

from __future__ import annotations

import difflib
import json
import math
import re
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np
import trimesh

from tpslice.errors import InputError
from tpslice.files import read_json
from tpslice.io.mesh import Model
from tpslice.profiles import Profile

Wiring = Literal["single", "double"]
_NAME = re.compile(r"[^\W_][\w .\-]{0,39}")
_TOP_KEYS = ("version", "wiring", "connections", "touchpoints", "order")
_CONNECTION_KEYS = ("name", "position", "normal")
_TOUCHPOINT_KEYS = ("name", "position", "radius_mm")


@dataclass(frozen=True)
class Point:
    """A wiring point or touchpoint, in the model file's coordinates.

    Attributes
    ----------
    name
        Plain words (they appear in G-code comments).
    position_mm
        (3,) on or within the surface tolerance of the model's surface.
    normal
        (3,) unit outward normal, or None until filled from the surface.
    radius_mm
        Touchpoint sphere radius, or None for the profile's default.
    """

    name: str
    position_mm: tuple[float, float, float]
    normal: tuple[float, float, float] | None = None
    radius_mm: float | None = None


@dataclass(frozen=True)
class Points:
    """What the user chose.

    Attributes
    ----------
    wiring
        ``single`` (one wire) or ``double`` (two).
    connections
        One wiring point (single) or two (first, last).
    touchpoints
        In series order.
    order
        ``given`` (keep the order) or ``auto`` (routing may reorder).
    source
        The file they came from.
    notes
        Things worth telling the user (e.g. a selection group that was set aside).
    selection
        Whether they came from a selection file (touchpoint ``tpK`` is its group K).
    """

    wiring: Wiring
    connections: tuple[Point, ...]
    touchpoints: tuple[Point, ...]
    order: Literal["given", "auto"]
    source: Path
    notes: tuple[str, ...] = ()
    selection: bool = False


def read_points(path: Path, model: Model, printer: Profile,
                wiring: Wiring | None = None) -> Points:
    """Read a points file of either format and check it against the model.

    Parameters
    ----------
    path
        ``points.json`` v1 or a selection file.
    model
        The loaded model (selection files index its file triangles).
    printer
        Printer profile (template sizes and the surface tolerance).
    wiring
        ``--wiring`` from the command line: required to agree with a v1 file's ``wiring``;
        picks the mode of a selection file (default single).

    Raises
    ------
    InputError
        Every problem found, one per line.
    """
    path = Path(path)
    document = _load_json(path)
    if isinstance(document, list):
        points = _from_selection(path, document, model, wiring or "single", printer)
    else:
        points = _from_v1(path, document, wiring)
    return check_on_model(points, model, printer)


def points_from_document(document: Any, source: Path, wiring: Wiring | None = None) -> Points:
    """A ``points.json`` v1 document (already parsed) as points, checked field by field but not
    against a model.

    Raises
    ------
    InputError
        Every problem found, naming ``source``.
    """
    return _from_v1(Path(source), document, wiring)


def load_points_v1(path: Path, wiring: Wiring | None = None) -> Points:
    """Read a ``points.json`` v1 file without checking it against a model."""
    return _from_v1(Path(path), _load_json(Path(path)), wiring)


def points_document(points: Points) -> dict[str, Any]:
    """The ``points.json`` v1 document of ``points``."""
    def entry(point: Point, kind: str) -> dict[str, Any]:
        item: dict[str, Any] = {"name": point.name,
                                "position": [round(float(v), 4) for v in point.position_mm]}
        if kind == "connections" and point.normal is not None:
            item["normal"] = [round(float(v), 6) for v in point.normal]
        if kind == "touchpoints" and point.radius_mm is not None:
            item["radius_mm"] = point.radius_mm
        return item

    return {"version": 1, "wiring": points.wiring,
            "connections": [entry(p, "connections") for p in points.connections],
            "touchpoints": [entry(p, "touchpoints") for p in points.touchpoints],
            "order": points.order}


def _load_json(path: Path) -> Any:
    return read_json(path, "the points file does not exist; check the path",
                     "save it as UTF-8 JSON with the syntax fixed there")


def _unknown(where: str, keys: Any, allowed: tuple[str, ...]) -> list[str]:
    problems = []
    for key in keys:
        if key not in allowed:
            close = difflib.get_close_matches(str(key), allowed, n=1, cutoff=0.5)
            hint = f"; did you mean {close[0]!r}?" if close else \
                f"; allowed: {', '.join(allowed)}"
            problems.append(f"{where}: unknown field {key!r}{hint}")
    return problems


def _finite(value: Any) -> bool:
    """Whether a JSON value is a finite number (not a bool, not an int beyond a float's
    range)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


#: Farthest a point's coordinate may be from the origin, mm (the model is checked after).
_FARTHEST_MM = 1e6


def _vector(where: str, field: str, value: Any, problems: list[str],
            unit: bool = False) -> tuple[float, float, float] | None:
    if isinstance(value, list) and len(value) == 3 and all(_finite(v) for v in value):
        vector = tuple(float(v) for v in value)
        if unit:
            # hypot scales as it goes: neither 1e200 nor 1e-200 loses its direction to
            # overflow or underflow, as squaring them would.
            length = math.hypot(*vector)
            if length == 0:
                problems.append(f"{where}.{field}: {value} has no direction; give a non-zero "
                                "[nx, ny, nz] or leave it out")
                return None
            vector = tuple(v / length for v in vector)
        elif max(abs(v) for v in vector) > _FARTHEST_MM:
            shown = ", ".join(f"{v:g}" for v in vector)
            problems.append(f"{where}.{field}: [{shown}] is past any printer (more than "
                            f"{_FARTHEST_MM:g} mm out); give the point in the model's units")
            return None
        return vector  # type: ignore[return-value]
    what = "[nx, ny, nz]" if unit else "[x, y, z] in mm"
    problems.append(f"{where}.{field}: {json.dumps(value)} must be 3 finite numbers {what}")
    return None


def _point(path: Path, kind: str, index: int, item: Any, allowed: tuple[str, ...],
           problems: list[str]) -> Point | None:
    where = f"{path}: {kind}[{index}]"
    if not isinstance(item, dict):
        problems.append(f"{where}: must be an object with name and position")
        return None
    name = item.get("name")
    if isinstance(name, str):
        where = f"{path}: {kind}[{index}] ({name!r})"
    found = len(problems)
    problems.extend(_unknown(where, item.keys(), allowed))
    for key in ("name", "position"):
        if key not in item:
            problems.append(f"{where}: missing {key!r}")
    if "name" in item and (not isinstance(name, str) or not _NAME.fullmatch(name)):
        problems.append(f"{where}: name {json.dumps(name)} must be 1 to 40 letters, digits, "
                        "spaces, '_', '-' or '.', starting with a letter or digit")
    position = _vector(where, "position", item["position"], problems) \
        if "position" in item else None
    normal = _vector(where, "normal", item["normal"], problems, unit=True) \
        if "normal" in item else None
    radius = item.get("radius_mm")
    if "radius_mm" in item and not (_finite(radius) and 2 <= radius <= 30):
        problems.append(f"{where}: radius_mm {json.dumps(radius)} must be a number from 2 to 30")
    if len(problems) > found or position is None:
        return None
    return Point(name, position, normal, float(radius) if radius is not None else None)


def _from_v1(path: Path, document: Any, wiring: Wiring | None) -> Points:
    if not isinstance(document, dict):
        raise InputError(f"{path}: must be a points.json object (with version, wiring, "
                         "connections, touchpoints) or a selection array")
    problems = _unknown(str(path), document.keys(), _TOP_KEYS)
    for key in ("version", "connections", "touchpoints"):
        if key not in document:
            problems.append(f"{path}: missing {key!r}")
    version = document.get("version", 1)
    if "version" in document and (version != 1 or isinstance(version, bool)):
        problems.append(f"{path}: version {json.dumps(document['version'])} is not supported; "
                        "this tpslice reads version 1")
    mode = document.get("wiring", wiring or "single")
    if mode not in ("single", "double"):
        problems.append(f"{path}: wiring {json.dumps(mode)} must be \"single\" or \"double\"")
    elif wiring is not None and "wiring" in document and mode != wiring:
        problems.append(f"{path}: wiring is {mode!r} but --wiring {wiring} was given; change "
                        "one of them")
    order = document.get("order", "given")
    if order not in ("given", "auto"):
        problems.append(f"{path}: order {json.dumps(order)} must be \"given\" or \"auto\"")
    points: dict[str, list[Point]] = {"connections": [], "touchpoints": []}
    for kind, allowed in (("connections", _CONNECTION_KEYS), ("touchpoints", _TOUCHPOINT_KEYS)):
        items = document.get(kind, [])
        if not isinstance(items, list):
            problems.append(f"{path}: {kind} must be a list")
            continue
        for index, item in enumerate(items):
            point = _point(path, kind, index, item, allowed, problems)
            if point is not None:
                points[kind].append(point)
    if isinstance(document.get("touchpoints"), list) and not document["touchpoints"]:
        problems.append(f"{path}: touchpoints is empty; give at least one touchpoint")
    expected = 1 if mode == "single" else 2
    given = document.get("connections")
    if isinstance(given, list) and len(given) != expected and mode in ("single", "double"):
        problems.append(f"{path}: {mode}-wire needs {expected} connection(s), the file has "
                        f"{len(given)}")
    names = [p.name for p in points["connections"] + points["touchpoints"]]
    for name in sorted({n for n in names if names.count(n) > 1}):
        problems.append(f"{path}: the name {name!r} is used {names.count(name)} times; "
                        "give every point its own name")
    if problems:
        raise InputError(*problems)
    return Points(mode, tuple(points["connections"]), tuple(points["touchpoints"]), order, path)


def _from_selection(path: Path, groups: list, model: Model, wiring: Wiring,
                    printer: Profile) -> Points:
    triangles = model.file_triangles
    problems = []
    for index, group in enumerate(groups):
        if not (isinstance(group, list) and group and all(
                isinstance(v, int) and not isinstance(v, bool) for v in group)):
            problems.append(f"{path}: group {index} must be a non-empty list of integers "
                            "3·triangle + corner")
        elif max(group) >= 3 * len(triangles) or min(group) < 0:
            problems.append(f"{path}: group {index} names triangle {max(group) // 3}, but "
                            f"{model.path} has {len(triangles)} triangles; use the selection "
                            "made for this model")
    minimum = 3 if wiring == "double" else 2
    if not problems and len(groups) < minimum:
        problems.append(f"{path}: {wiring}-wire needs at least {minimum} groups (wiring "
                        f"point{'s' if wiring == 'double' else ''} and a touchpoint), the file "
                        f"has {len(groups)}")
    if problems:
        raise InputError(*problems)
    centroids = triangles.mean(axis=1)
    areas_normals = np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0])

    def group_point(index: int, name: str) -> Point:
        faces = np.unique(np.asarray(groups[index]) // 3)
        mean = centroids[faces].mean(axis=0)
        nearest = faces[np.argmin(np.linalg.norm(centroids[faces] - mean, axis=1))]
        normal = areas_normals[faces].sum(axis=0)
        normal = normal / np.linalg.norm(normal) if np.linalg.norm(normal) > 0 else None
        return Point(name, tuple(map(float, centroids[nearest])),
                     None if normal is None else tuple(map(float, normal)))

    notes: list[str] = []
    touch_groups = list(range(1, len(groups) - (1 if wiring == "double" else 0)))
    connections = [group_point(0, "wire")]
    if wiring == "double":
        connections.append(group_point(len(groups) - 1, "wire2"))
    else:
        last = group_point(len(groups) - 1, "tp")
        radius = printer["template.touchpoint_diameter_mm"] / 2
        clearance = radius + printer["template.wiring_diameter_mm"] / 2
        distance = float(np.linalg.norm(np.subtract(last.position_mm,
                                                    connections[0].position_mm)))
        if len(groups) > 2 and distance < clearance:
            # A double-wire selection read as single-wire: its last group is the second wiring
            # point, where no touchpoint can sit.
            touch_groups.pop()
            notes.append(f"{path}: the last group lies {distance:.1f} mm from the wiring point, "
                         "too close for a touchpoint; it is read as the second wiring point "
                         "of a double-wire selection and not used with --wiring single")
    touchpoints = [replace(group_point(g, f"tp{k}"), normal=None)
                   for k, g in enumerate(touch_groups, 1)]
    return Points(wiring, tuple(connections), tuple(touchpoints), "given", path, tuple(notes),
                  selection=True)


def check_on_model(points: Points, model: Model, printer: Profile) -> Points:
    """Check the points against the model's surface; fill in missing normals.

    Each point must lie within the surface tolerance; touchpoint spheres must not overlap one
    another or a wiring cylinder; a touchpoint must sit where the model is thick enough for a
    conduit to reach it (twice the keep-out).
    """
    # The checks run on the closed, unioned solid (in printer coordinates), whose surface is
    # what the user touches; results are reported in the file's coordinates.
    mesh = model.mesh
    everything = (*points.connections, *points.touchpoints)
    positions = model.to_printer(np.array([p.position_mm for p in everything]))
    on_surface, distance, faces = trimesh.proximity.closest_point(mesh, positions)
    tolerance = printer["template.surface_tolerance_mm"]
    problems = []
    for point, gap in zip(everything, distance, strict=True):
        if gap > tolerance:
            problems.append(f"{points.source}: point {point.name!r} at "
                            f"{_fmt(point.position_mm)} is {gap:.2f} mm from the model's "
                            f"surface (at most {tolerance:g} mm); move it onto the surface")
    if problems:
        raise InputError(*problems)
    # Normals go back to file coordinates (the placement is a rotation and a shift).
    normals = mesh.face_normals[faces] @ model.transform[:3, :3]
    for point, surface in zip(everything, normals, strict=True):
        if point.normal is not None and float(np.dot(point.normal, surface)) < _LEAST_COS:
            angle = math.degrees(math.acos(float(np.clip(np.dot(point.normal, surface), -1, 1))))
            problems.append(f"{points.source}: point {point.name!r} has normal "
                            f"{_fmt(point.normal)}, {angle:.0f}° from the surface's outward "
                            f"normal {_fmt(tuple(surface))} there; give one pointing out of "
                            "the model or leave it out")
    if problems:
        raise InputError(*problems)
    filled = [replace(p, normal=p.normal or tuple(map(float, n)))
              for p, n in zip(everything, normals, strict=True)]
    connections = tuple(filled[:len(points.connections)])
    touchpoints = tuple(filled[len(points.connections):])
    problems += _overlaps(points.source, connections, touchpoints, printer)
    problems += _thin_spots(points.source, model, touchpoints,
                            on_surface[len(connections):], printer)
    if problems:
        raise InputError(*problems)
    return replace(points, connections=connections, touchpoints=touchpoints)


#: A given normal further than 80° from the surface's points along or into it.
_LEAST_COS = math.cos(math.radians(80.0))


def _radius(point: Point, printer: Profile) -> float:
    return point.radius_mm or printer["template.touchpoint_diameter_mm"] / 2


def _overlaps(source: Path, connections: tuple[Point, ...], touchpoints: tuple[Point, ...],
              printer: Profile) -> list[str]:
    problems = []
    for i, a in enumerate(touchpoints):
        for b in touchpoints[i + 1:]:
            distance = float(np.linalg.norm(np.subtract(a.position_mm, b.position_mm)))
            needed = _radius(a, printer) + _radius(b, printer)
            if distance < needed:
                problems.append(f"{source}: touchpoints {a.name!r} and {b.name!r} are "
                                f"{distance:.1f} mm apart; their spheres need {needed:g} mm "
                                "(move them apart or give them a smaller radius_mm)")
    half_length = printer["template.wiring_length_mm"] / 2
    wire_radius = printer["template.wiring_diameter_mm"] / 2
    for wire in connections:
        axis = np.array(wire.normal)
        centre = np.array(wire.position_mm)
        for tp in touchpoints:
            offset = np.array(tp.position_mm) - centre
            along = float(np.clip(offset @ axis, -half_length, half_length))
            radial = float(np.linalg.norm(offset - (offset @ axis) * axis))
            gap = math.hypot(max(radial - wire_radius, 0.0), abs(offset @ axis) - abs(along))
            if gap < _radius(tp, printer):
                problems.append(f"{source}: touchpoint {tp.name!r} is {gap:.1f} mm from the "
                                f"wiring point {wire.name!r}'s cylinder; its sphere needs "
                                f"{_radius(tp, printer):g} mm: move it away")
    return problems


def _thin_spots(source: Path, model: Model, touchpoints: tuple[Point, ...],
                on_surface_mm: np.ndarray, printer: Profile) -> list[str]:
    """Touchpoints where the solid is too thin for a conduit centreline to stay the keep-out
    inside both faces, measured from the surface point nearest each ((k, 3) printer mm: a
    point given a little off the surface is measured from the surface)."""
    needed = 2 * printer["template.keep_out_mm"]
    mesh = model.mesh
    origins = np.asarray(on_surface_mm, float)
    inward = -model.directions_to_printer(np.array([p.normal for p in touchpoints]))
    # Start a little inside, past the facets that meet at the point on a curved surface.
    starts = origins + inward * 0.05
    locations, rays, _ = mesh.ray.intersects_location(starts, inward, multiple_hits=True)
    depth = np.full(len(touchpoints), np.inf)
    for location, ray in zip(locations, rays, strict=True):
        distance = float(np.linalg.norm(location - starts[ray]))
        if distance > 0.05:
            depth[ray] = min(depth[ray], distance + 0.05)
    problems = []
    for point, thickness in zip(touchpoints, depth, strict=True):
        if thickness < needed:
            problems.append(f"{source}: touchpoint {point.name!r} sits where the model is only "
                            f"{thickness:.1f} mm thick; a conduit needs {needed:g} mm there "
                            "(move it to a thicker part)")
    return problems


def _fmt(vector: tuple[float, ...]) -> str:
    return "[" + ", ".join(f"{v:.2f}" for v in vector) + "]"
