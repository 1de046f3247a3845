"""``tpslice verify``: what a G-code file will do electrically, and whether it is safe to print.

Takes the parsed file, the printer, conductive material and board profiles and, when there is
one, the design report; returns nets, the resistance of every conduit (or between every pair
of solid regions without a report), shorts, opens, the least gap between nets and between
conduits, the delay each touchpoint will give, the printing hazards of the moves
(`tpslice.verify.hazards`), and every problem in one sentence each.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import trimesh
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from tpslice.deposit.beads import (
    Contacts,
    Elements,
    elements_of,
    layer_groups,
    near_pairs,
    stacked,
    volume_resistivities,
)
from tpslice.deposit.contacts import contacts
from tpslice.deposit.network import nets, terminal_resistances
from tpslice.electrical.uncertainty import conduit_delays_us
from tpslice.errors import InputError
from tpslice.gcode.reader import ParsedGcode
from tpslice.model.toolpath import CONDUCTIVE_TOOL
from tpslice.profiles import Profile
from tpslice.verify.hazards import find_hazards, row_nets
from tpslice.verify.printer_checks import printer_problems
from tpslice.verify.terminals import Terminal, report_terminals, solid_terminals

#: Nets and conduits farther apart than this are not measured, mm.
GAP_SEARCH_MM = 1.0
#: An element belongs to a conduit when it lies within the tube and this much more, mm.
TUBE_SLACK_MM = 1.0


@dataclass
class Verification:
    """The result of `verify`; `to_dict` is the ``--json`` output."""

    nets: list[dict[str, Any]]
    resistances: list[dict[str, Any]]
    shorts: list[dict[str, Any]]
    opens: list[dict[str, Any]]
    min_net_gap_mm: float | None
    min_conduit_gap_mm: float | None
    touchpoints: list[dict[str, Any]]
    problems: list[str] = field(default_factory=list)
    hazards: dict[str, Any] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """No check failed."""
        return not self.problems

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {"nets": self.nets, "resistances": self.resistances, "shorts": self.shorts,
                "opens": self.opens, "min_net_gap_mm": self.min_net_gap_mm,
                "min_conduit_gap_mm": self.min_conduit_gap_mm,
                "touchpoints": self.touchpoints, "hazards": self.hazards,
                "problems": self.problems, "ok": self.ok}


def verify(parsed: ParsedGcode, printer: Profile, trace: Profile, board: Profile,
           report: dict[str, Any] | None = None, tolerance: float = 0.05,
           tool: int = CONDUCTIVE_TOOL, source: str = "G-code") -> Verification:
    """Check a parsed G-code file.

    Parameters
    ----------
    parsed
        The file read back (`tpslice.gcode.reader.read_gcode`).
    printer, trace, board
        Printer (area, template sizes), conductive material (resistivities, insulation gap)
        and board (electrical constants) profiles.
    report
        The design report written beside the G-code; without it, terminals are the solid
        regions of the deposit and nothing is compared with a design.
    tolerance
        Allowed relative difference of a resistor from its target.
    tool
        The conductive tool.
    source
        File name for messages.

    Raises
    ------
    InputError
        The file has no extrusions by ``tool``.
    """
    elements = elements_of(parsed.extrusions, tool)
    if len(elements) == 0:
        raise InputError(f"{source}: no extrusions by T{tool}, so there is nothing "
                         "conductive to check; give the conductive tool with --tool")
    xy_ohm_mm, z_ohm_mm = volume_resistivities(trace)
    touching = contacts(elements, xy_ohm_mm, z_ohm_mm)
    label = nets(len(elements), touching)
    if report is not None:
        terminals = report_terminals(report, elements, printer["template.touchpoint_diameter_mm"],
                                     printer["template.wiring_diameter_mm"],
                                     printer["template.wiring_length_mm"])
    else:
        terminals = solid_terminals(elements, touching)
    ohm = terminal_resistances(len(elements), touching, [t.elements for t in terminals])
    result = Verification(_nets(elements, label, terminals), [], [], [],
                          _min_gap(elements, label), None, [])
    gap_mm = trace["trace.insulation_gap_mm"]
    if result.min_net_gap_mm is not None and result.min_net_gap_mm < gap_mm - 1e-3:
        result.problems.append(f"two separate conductors come {result.min_net_gap_mm:.2f} mm "
                               f"close, less than the {gap_mm:g} mm insulation gap")
    if report is None:
        result.resistances = _pairs(terminals, label, ohm)
    else:
        _against_report(result, report, elements, touching, terminals, ohm, printer, trace,
                        board, tolerance)
    result.problems += printer_problems(parsed, printer)
    hazards = find_hazards(parsed, printer, trace, tool,
                           row_nets(len(parsed.extrusions), elements, label))
    result.hazards = hazards.to_dict()
    result.problems += hazards.problems
    return result


def _nets(elements: Elements, label: np.ndarray, terminals: list[Terminal]
          ) -> list[dict[str, Any]]:
    length = elements.length_mm
    first = {}
    for index, net in enumerate(label):
        first.setdefault(int(net), index)
    order = sorted(first, key=first.get)
    number = {net: i + 1 for i, net in enumerate(order)}
    held: dict[int, list[str]] = {net: [] for net in order}
    for terminal in terminals:
        if len(terminal.elements):
            held[int(np.bincount(label[terminal.elements]).argmax())].append(terminal.name)
    totals = np.bincount(label, weights=length)
    return [{"id": number[net], "terminals": held[net],
             "length_mm": round(float(totals[net]), 1)} for net in order]


def _pairs(terminals: list[Terminal], label: np.ndarray, ohm: np.ndarray
           ) -> list[dict[str, Any]]:
    found = []
    for i, a in enumerate(terminals):
        for j in range(i + 1, len(terminals)):
            if np.isfinite(ohm[i, j]):
                found.append({"from": a.name, "to": terminals[j].name,
                              "ohm": round(float(ohm[i, j]), 1), "target_ohm": None})
    return found


def _against_report(result: Verification, report: dict[str, Any], elements: Elements,
                    touching: Contacts, terminals: list[Terminal], ohm: np.ndarray,
                    printer: Profile, trace: Profile, board: Profile, tolerance: float) -> None:
    index = {t.name: i for i, t in enumerate(terminals)}
    contact = trace["calibration.xy_contact_ohm"]
    measured: list[float] = []
    for terminal in terminals:
        if len(terminal.elements) == 0:
            result.opens.append({"from": terminal.name, "to": None})
            result.problems.append(f"{terminal.kind} {terminal.name!r}: nothing conductive is "
                                   f"printed within {terminal.radius_mm:g} mm of it")
    for conduit in report["conduits"]:
        a, b = index[conduit["from"]], index[conduit["to"]]
        value = float(ohm[a, b]) + (contact if conduit["kind"] == "resistor" else 0.0)
        measured.append(value)
        entry = {"from": conduit["from"], "to": conduit["to"], "kind": conduit["kind"],
                 "ohm": round(value, 1) if math.isfinite(value) else None,
                 "target_ohm": conduit["target_ohm"], "planned_ohm": conduit.get("planned_ohm")}
        result.resistances.append(entry)
        name = f"{conduit['kind']} {conduit['from']} → {conduit['to']}"
        if not math.isfinite(value):
            result.opens.append({"from": conduit["from"], "to": conduit["to"]})
            result.problems.append(f"{name} is open: no conductor joins its ends")
        elif conduit["kind"] == "resistor":
            off = value / conduit["target_ohm"] - 1
            if abs(off) > tolerance:
                result.problems.append(
                    f"{name} is {value / 1e3:.1f} kΩ, {off:+.0%} from the designed "
                    f"{conduit['target_ohm'] / 1e3:.1f} kΩ (allowed ±{tolerance:.0%})")
    owner = _owners(elements, report, printer)
    _shorts(result, report, elements, touching, terminals, owner)
    result.min_conduit_gap_mm = _min_conduit_gap(elements, terminals, owner)
    gap_mm = trace["trace.insulation_gap_mm"]
    closest = result.min_conduit_gap_mm
    if closest is not None and closest < gap_mm - 1e-3:
        near = (f"come {closest:.2f} mm close" if closest > 0 else
                f"touch (their beads overlap by {-closest:.2f} mm)")
        result.problems.append(f"conductors of two conduits {near}, less than the "
                               f"{gap_mm:g} mm insulation gap")
    result.touchpoints = _delays(report, measured, board)


def _owners(elements: Elements, report: dict[str, Any], printer: Profile) -> np.ndarray:
    """(k,) index of the conduit whose tube holds each element, −1 for none."""
    samples, owner = [], []
    for index, conduit in enumerate(report["conduits"]):
        line = np.asarray(conduit["centreline_mm"], float)
        dense = trimesh.path.traversal.resample_path(line, step=0.5) if len(line) > 1 else line
        samples.append(dense)
        owner += [index] * len(dense)
    distance, nearest = cKDTree(np.vstack(samples)).query(elements.centre_mm)
    reach = printer["template.conduit_diameter_mm"] / 2 + TUBE_SLACK_MM
    return np.where(distance <= reach, np.asarray(owner)[nearest], -1)


def _shorts(result: Verification, report: dict[str, Any], elements: Elements,
            touching: Contacts, terminals: list[Terminal], owner: np.ndarray) -> None:
    """Without its terminals, the deposit must fall apart into one piece per conduit, each
    touching only that conduit's two ends."""
    conduits = report["conduits"]
    in_terminal = np.full(len(elements), -1)
    for index, terminal in enumerate(terminals):
        free = terminal.elements[in_terminal[terminal.elements] < 0]
        in_terminal[free] = index
    a, b = touching.a, touching.b
    inner = (in_terminal[a] < 0) & (in_terminal[b] < 0)
    graph = coo_matrix((np.ones(int(inner.sum())), (a[inner], b[inner])),
                       shape=(len(elements), len(elements)))
    piece = connected_components(graph, directed=False)[1]
    boundary = (in_terminal[a] < 0) != (in_terminal[b] < 0)
    free_end = np.where(in_terminal[a[boundary]] < 0, a[boundary], b[boundary])
    term_end = np.where(in_terminal[a[boundary]] < 0, in_terminal[b[boundary]],
                        in_terminal[a[boundary]])
    # Two terminals that touch directly, with no conductor conduit of the design between them.
    joined = {frozenset((c["from"], c["to"])) for c in conduits if c["kind"] == "conductor"}
    direct = (in_terminal[a] >= 0) & (in_terminal[b] >= 0) & (in_terminal[a] != in_terminal[b])
    for pair in sorted({tuple(sorted((int(x), int(y))))
                        for x, y in zip(in_terminal[a[direct]], in_terminal[b[direct]],
                                        strict=True)}):
        names = [terminals[pair[0]].name, terminals[pair[1]].name]
        if frozenset(names) in joined:
            continue
        k = np.flatnonzero(direct & (np.minimum(in_terminal[a], in_terminal[b]) == pair[0])
                           & (np.maximum(in_terminal[a], in_terminal[b]) == pair[1]))[0]
        point = [round(float(v), 2) for v in elements.centre_mm[a[k]]]
        result.shorts.append({"between": names, "at_mm": point})
        result.problems.append(f"short: {names[0]} and {names[1]} touch near "
                               f"({point[0]:g}, {point[1]:g}, {point[2]:g}) mm")
    reaches: dict[int, set[int]] = {}
    for p, t in zip(piece[free_end], term_end, strict=True):
        reaches.setdefault(int(p), set()).add(int(t))
    free = np.flatnonzero(in_terminal < 0)
    order = np.argsort(piece[free], kind="stable")
    bounds = np.flatnonzero(np.diff(piece[free][order])) + 1
    for members in np.split(free[order], bounds):
        if len(members) == 0:
            continue
        owners = sorted({int(o) for o in owner[members] if o >= 0})
        ends = reaches.get(int(piece[members[0]]), set())
        names = sorted(terminals[t].name for t in ends)
        if len(owners) >= 2:
            at = _where_owners_meet(elements, members, owner, owners)
            between = [f"{conduits[o]['from']} → {conduits[o]['to']}" for o in owners]
        elif len(owners) == 1:
            mine = {conduits[owners[0]]["from"], conduits[owners[0]]["to"]}
            if set(names) <= mine:
                continue
            between = [f"{conduits[owners[0]]['from']} → {conduits[owners[0]]['to']}",
                       *sorted(set(names) - mine)]
            at = elements.centre_mm[members].mean(axis=0)
        elif len(names) >= 2:
            between = names
            at = elements.centre_mm[members].mean(axis=0)
        else:
            continue
        point = [round(float(v), 2) for v in at]
        result.shorts.append({"between": between, "at_mm": point})
        result.problems.append(f"short: {' and '.join(between)} touch near "
                               f"({point[0]:g}, {point[1]:g}, {point[2]:g}) mm")


def _where_owners_meet(elements: Elements, members: np.ndarray, owner: np.ndarray,
                       owners: list[int]) -> np.ndarray:
    """A point between the first two conduits' elements of one piece."""
    first = members[owner[members] == owners[0]]
    second = members[owner[members] == owners[1]]
    distance, nearest = cKDTree(elements.centre_mm[second]).query(elements.centre_mm[first])
    k = int(np.argmin(distance))
    return (elements.centre_mm[first[k]] + elements.centre_mm[second[nearest[k]]]) / 2


def _min_gap(elements: Elements, label: np.ndarray) -> float | None:
    """Least edge-to-edge distance between elements of different labels on one layer or
    adjacent layers (only pairs within `GAP_SEARCH_MM`; elements with a negative label are
    left out), mm."""
    keep = label >= 0
    best = math.inf
    groups = [g[keep[g]] for g in layer_groups(elements)]
    for rank, members in enumerate(groups):
        partners = [members]
        upper = groups[rank + 1] if rank + 1 < len(groups) else members[:0]
        if stacked(elements, rank, upper):
            partners.append(upper)
        for other in partners:
            # Only pairs of different labels count: each label's elements against the
            # others' (on one layer, against the higher labels only, so no pair twice).
            for value in np.unique(label[members]):
                mine = members[label[members] == value]
                theirs = other[label[other] > value] if other is members \
                    else other[label[other] != value]
                gap = near_pairs(elements, mine, theirs, GAP_SEARCH_MM)[2]
                if len(gap):
                    best = min(best, float(gap.min()))
    return round(best, 3) if math.isfinite(best) else None


def _min_conduit_gap(elements: Elements, terminals: list[Terminal], owner: np.ndarray
                     ) -> float | None:
    """Least gap between elements of two different conduits, outside the terminals."""
    label = owner.copy()
    for terminal in terminals:
        label[terminal.elements] = -1
    return _min_gap(elements, label)


def _delays(report: dict[str, Any], measured: list[float], board: Profile
            ) -> list[dict[str, Any]]:
    """Delay each touchpoint gives with the measured conduits and the report's resistor."""
    kinds = [c["kind"] for c in report["conduits"]]
    used = [report["external_resistor_ohm"], measured[0],
            *(m for m, k in zip(measured, kinds, strict=True) if k == "resistor"),
            measured[-1] if report["wiring"] == "double" else 0.0]
    if not all(math.isfinite(v) for v in used):
        delays = np.full(len(report["touchpoints"]), np.nan)
    else:
        delays = conduit_delays_us(report, measured, board)
    return [{"name": t["name"], "delay_us": round(float(d), 3) if np.isfinite(d) else None,
             "designed_delay_us": t.get("predicted_delay_us")}
            for t, d in zip(report["touchpoints"], delays, strict=True)]
