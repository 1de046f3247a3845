"""Printing hazards read from the moves alone: what the heads will drag, drip or leave open.

Takes the parsed G-code, the printer and conductive material profiles and each extrusion's
conductive net; returns, per hazard kind, the lines where it happens, the body cover of the
narrow gaps between conductive beads, and one problem sentence per kind found. The J1S facts
behind them (DESIGN.md §8): ``T<n>`` only swaps the active head, and the ``M2000`` after it
drives the idle head straight along X to its home at the current Y and Z, while the new head
comes from its own home X; conductive ooze shorts traces, so the conductive tool must be
retracted and lifted on every travel.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import shapely

from tpslice.deposit.beads import Elements, elements_of, segment_distance_mm, volume_resistivities
from tpslice.deposit.contacts import contacts
from tpslice.deposit.network import nets
from tpslice.gcode.reader import Extrusions, ParsedGcode, Switch
from tpslice.model.toolpath import CONDUCTIVE_TOOL
from tpslice.profiles import Profile
from tpslice.verify.gap_coverage import GapFill, gap_fill, part_rows, rows_by_layer
from tpslice.verify.printer_checks import first_lines

#: Hazard kinds counted, in report order.
KINDS = ("parking_sweeps", "unretracted_t1_travels", "t1_travels_over_other_nets",
         "isolated_via_dots", "t1_before_t0_layers")
#: Radius of a nozzle's tip: it touches a bead whose edge comes this close to its axis, mm.
NOZZLE_TIP_RADIUS_MM = 0.5
#: XY moves shorter than this are not travels, mm.
MIN_TRAVEL_MM = 0.01
#: A tool is retracted once it has pulled back this share of the retraction length.
RETRACTED_SHARE = 0.5
#: Conductive runs shorter than this between retractions are dots that do not bond, mm.
MIN_VIA_MM = 1.0
#: Least share of the narrow gaps between conductive beads the body must fill.
MIN_GAP_FILL = 0.95
#: Heights compared within this, mm.
Z_SLACK_MM = 1e-3
#: Lines listed per kind in the JSON output.
LISTED_LINES = 20


@dataclass(frozen=True)
class Hazards:
    """The hazards of a file.

    Attributes
    ----------
    lines
        Kind (one of `KINDS`) → (n,) sorted line numbers where it happens.
    gap_fill
        Body cover of the narrow gaps between conductive beads.
    problems
        One sentence per kind found (and for too little gap cover).
    """

    lines: dict[str, np.ndarray]
    gap_fill: GapFill
    problems: list[str] = field(default_factory=list)

    @property
    def counts(self) -> dict[str, int]:
        """Kind → how many times it happens."""
        return {kind: len(self.lines[kind]) for kind in KINDS}

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form: counts, gap cover, and the first `LISTED_LINES` lines per kind."""
        gap = self.gap_fill
        return {**self.counts, "gap_fill_coverage": round(gap.coverage, 4),
                "gap_fill_probe_area_mm2": round(gap.probe_area_mm2, 3),
                "gap_fill_worst_layer": gap.worst_layer,
                "gap_fill_worst_coverage": (None if gap.worst_coverage is None
                                            else round(gap.worst_coverage, 4)),
                "lines": {kind: [int(n) for n in self.lines[kind][:LISTED_LINES]]
                          for kind in KINDS}}


def row_nets(count: int, elements: Elements, label: np.ndarray) -> np.ndarray:
    """(count,) net label of each extrusion row, −1 for rows with no element (other tools).

    Parameters
    ----------
    count
        Extrusion rows in the file.
    elements
        The conductive tool's elements (`tpslice.deposit.beads.elements_of`).
    label
        (k,) net of each element (`tpslice.deposit.network.nets`).
    """
    net = np.full(count, -1)
    net[elements.move] = label
    return net


def find_hazards(parsed: ParsedGcode, printer: Profile, trace: Profile,
                 tool: int = CONDUCTIVE_TOOL,
                 net_of_row: np.ndarray | None = None) -> Hazards:
    """Every hazard of a parsed file.

    Parameters
    ----------
    parsed
        The file read back (`tpslice.gcode.reader.read_gcode`).
    printer
        Printer profile: toolchange lift and home X of each head, retraction length and the
        conductive tool's travel lift.
    trace
        Conductive material profile: the insulation gap (closing radius of the gap probe).
    tool
        The conductive tool.
    net_of_row
        (n,) conductive net of each extrusion row (`row_nets`); built from the deposit when
        not given.
    """
    if net_of_row is None:
        elements = elements_of(parsed.extrusions, tool)
        touching = contacts(elements, *volume_resistivities(trace))
        net_of_row = row_nets(len(parsed.extrusions), elements, nets(len(elements), touching))
    sweeps, causes = parking_sweeps(parsed, printer)
    lines = {"parking_sweeps": sweeps,
             "unretracted_t1_travels": unretracted_travels(parsed, printer, tool),
             "t1_travels_over_other_nets": travels_over_other_nets(parsed, printer, tool,
                                                                   net_of_row),
             "isolated_via_dots": isolated_dots(parsed, tool),
             "t1_before_t0_layers": conductive_first_layers(parsed.extrusions, tool)}
    cover = gap_fill(parsed.extrusions, tool, trace["trace.insulation_gap_mm"])
    return Hazards(lines, cover, _problems(lines, causes, cover, printer, tool))


def _problems(lines: dict[str, np.ndarray], causes: dict[str, int], cover: GapFill,
              printer: Profile, tool: int) -> list[str]:
    lift = printer["toolchange.lift_mm"]
    retract = RETRACTED_SHARE * printer["retraction.length_mm"]
    hop = printer["retraction.conductive_z_hop_mm"]
    how = ", ".join(f"{n} {cause}" for cause, n in causes.items() if n)
    problems = [
        *first_lines(lines["parking_sweeps"],
                     "the tool switches at {lines} would drag a nozzle over beads of their "
                     f"layer or switch less than {lift:g} mm above it ({how}; the idle head "
                     "parks straight along X at the current Y and Z); retract, lift and move "
                     "beside the prime tower, clear of the layer, before each 'T'"),
        *first_lines(lines["unretracted_t1_travels"],
                     f"T{tool} travels at {{lines}} without having retracted at least "
                     f"{retract:g} mm since it last extruded (conductive ooze shorts traces); "
                     "retract before every conductive travel"),
        *first_lines(lines["t1_travels_over_other_nets"],
                     f"T{tool} travels at {{lines}} pass less than {hop:g} mm above the layer "
                     "within a nozzle's reach of a bead of another net (they smear conductor "
                     f"across the gap); lift by {hop:g} mm or travel around it"),
        *first_lines(lines["isolated_via_dots"],
                     f"T{tool} prints conductive dots shorter than {MIN_VIA_MM:g} mm between "
                     "retractions at {lines} (too little to bond to the layer below); print "
                     f"vias at least {MIN_VIA_MM:g} mm long"),
        *first_lines(lines["t1_before_t0_layers"],
                     f"on the layers whose first T{tool} part extrusion is at {{lines}}, T{tool} "
                     "prints before the body has finished the layer; print the body first, "
                     "so it leaves the channels the conductor fills"),
    ]
    if cover.coverage < MIN_GAP_FILL:
        problems.append(f"body beads fill only {cover.coverage:.0%} of the narrow gaps between "
                        f"conductive beads (layer {cover.worst_layer}: "
                        f"{cover.worst_coverage:.0%}; at least {MIN_GAP_FILL:.0%} needed), so "
                        "the next conductive layer can sag across them; print body lines in "
                        "the gaps")
    return problems


def _reach(extrusions: Extrusions, rows: np.ndarray) -> np.ndarray:
    """(k,) how close a nozzle's axis may come to each bead's centreline, mm."""
    width = extrusions.width_mm[rows]
    return np.where(np.isfinite(width), width, 0.0) / 2 + NOZZLE_TIP_RADIUS_MM


def _segment_meets(start: np.ndarray, end: np.ndarray, extrusions: Extrusions,
                   rows: np.ndarray) -> bool:
    """Whether a nozzle moving from (2,) ``start`` to ``end`` touches a bead of ``rows``."""
    if len(rows) == 0:
        return False
    reach = _reach(extrusions, rows)
    a, b = extrusions.start_mm[rows], extrusions.end_mm[rows]
    low = np.minimum(start, end) - reach[:, None]
    high = np.maximum(start, end) + reach[:, None]
    near = np.all((np.maximum(a, b) >= low) & (np.minimum(a, b) <= high), axis=1)
    if not near.any():
        return False
    count = int(near.sum())
    gap = segment_distance_mm(np.broadcast_to(start, (count, 2)),
                              np.broadcast_to(end, (count, 2)), a[near], b[near])
    return bool(np.any(gap < reach[near]))


def parking_sweeps(parsed: ParsedGcode, printer: Profile) -> tuple[np.ndarray, dict[str, int]]:
    """Tool switches that drag a head over the layer or happen too low.

    At a switch (a ``T`` that changes the tool, after the file's first extrusion, on a layer)
    the old head sweeps from where it is along X to its home X; the new head arrives from its
    home X at the same Y to the target of the next XY move. A switch is a hazard if either path
    comes within half a bead width plus `NOZZLE_TIP_RADIUS_MM` of a bead printed on its layer
    before it, or if the nozzle is lower than the layer's ``;Z:`` plus ``toolchange.lift_mm``.

    Returns
    -------
    lines, causes
        (n,) lines of the hazardous switches; how many swept, arrived over or were too low.
    """
    e = parsed.extrusions
    home = homes(printer)
    lift = printer["toolchange.lift_mm"]
    layers = rows_by_layer(np.arange(len(e)), e.layer)
    causes = {"sweep over beads": 0, "arrive over beads": 0, "too low": 0}
    found = []
    for switch in parsed.switches:
        if not _is_switch(switch, home):
            continue
        rows = layers.get(switch.layer, np.zeros(0, int))
        rows = rows[e.line_no[rows] < switch.line_no]
        x, y, z = switch.position_mm
        hits = {"sweep over beads": _segment_meets(np.array([x, y]),
                                                   np.array([home[switch.old_tool], y]), e,
                                                   rows),
                "arrive over beads": (switch.arrival_mm is not None and _segment_meets(
                    np.array([home[switch.new_tool], y]), np.asarray(switch.arrival_mm), e,
                    rows)),
                "too low": (switch.layer in parsed.layer_tops_mm and
                            z < parsed.layer_tops_mm[switch.layer] + lift - Z_SLACK_MM)}
        for cause, hit in hits.items():
            causes[cause] += int(hit)
        if any(hits.values()):
            found.append(switch.line_no)
    return np.asarray(found, int), causes


def homes(printer: Profile) -> dict[int, float]:
    """Tool → the X its head parks at, mm."""
    return {0: printer["toolchange.t0_home_x_mm"], 1: printer["toolchange.t1_home_x_mm"]}


def travel_starts(parsed: ParsedGcode, printer: Profile) -> np.ndarray:
    """(k, 2) where each travel's nozzle starts, mm: the commanded start, except for the first
    XY move after a switch, which the new head makes from its home X at the current Y."""
    t, e = parsed.travels, parsed.extrusions
    start = t.start_mm.copy()
    home = homes(printer)
    for switch in parsed.switches:
        if (switch.old_tool == switch.new_tool or switch.new_tool not in home
                or switch.arrival_mm is None):
            continue
        k = int(np.searchsorted(t.line_no, switch.line_no))
        extruded = (k < len(t) and np.searchsorted(e.line_no, t.line_no[k])
                    > np.searchsorted(e.line_no, switch.line_no))
        if k < len(t) and not extruded and np.allclose(t.end_mm[k], switch.arrival_mm):
            start[k] = (home[switch.new_tool], switch.position_mm[1])
    return start


def _is_switch(switch: Switch, home: dict[int, float]) -> bool:
    """A real switch between two parked heads, after the start code, on a layer."""
    return (switch.after_extrusion and switch.layer >= 0 and switch.old_tool != switch.new_tool
            and switch.old_tool in home and switch.new_tool in home)


def unretracted_travels(parsed: ParsedGcode, printer: Profile, tool: int) -> np.ndarray:
    """(n,) lines of ``tool``'s XY travels of at least `MIN_TRAVEL_MM` made while it has not
    retracted `RETRACTED_SHARE` of ``retraction.length_mm`` since it last extruded (a wipe
    counts with the retraction it makes)."""
    t = parsed.travels
    limit = -RETRACTED_SHARE * printer["retraction.length_mm"]
    bad = (t.tool == tool) & (t.length_mm >= MIN_TRAVEL_MM) & (t.e_since_mm > limit)
    return t.line_no[bad]


def travels_over_other_nets(parsed: ParsedGcode, printer: Profile, tool: int,
                            net_of_row: np.ndarray) -> np.ndarray:
    """(n,) lines of ``tool``'s low travels that pass over a bead of another net.

    A travel (or wipe) is low when its nozzle is less than ``retraction.conductive_z_hop_mm``
    above its layer's ``;Z:``. It is a hazard if it comes within half a bead width plus
    `NOZZLE_TIP_RADIUS_MM` of a bead of ``tool`` printed before it on its layer whose net is
    neither that of the tool's extrusion before the travel nor that of the one after it. The
    first move after a switch starts at the new head's home X (`travel_starts`).
    """
    t, e = parsed.travels, parsed.extrusions
    hop = printer["retraction.conductive_z_hop_mm"]
    low = np.flatnonzero((t.tool == tool)
                         & (t.z_mm < layer_tops(parsed, t.layer) + hop - Z_SLACK_MM))
    beads = np.flatnonzero((e.tool == tool) & (net_of_row >= 0))
    if len(low) == 0 or len(beads) == 0:
        return np.zeros(0, int)
    mine = np.flatnonzero(e.tool == tool)
    k = np.searchsorted(e.line_no[mine], t.line_no[low])
    before = np.where(k > 0, net_of_row[mine[np.maximum(k - 1, 0)]], -2)
    after = np.where(k < len(mine), net_of_row[mine[np.minimum(k, len(mine) - 1)]], -2)
    travel, bead = _near_earlier(travel_starts(parsed, printer)[low], t.end_mm[low], t.layer[low],
                                 t.line_no[low], e, beads)
    other = (net_of_row[bead] != before[travel]) & (net_of_row[bead] != after[travel])
    return np.unique(t.line_no[low][travel[other]])


def layer_tops(parsed: ParsedGcode, layer: np.ndarray) -> np.ndarray:
    """(k,) ``;Z:`` of each of (k,) ``layer`` indices, mm; NaN where the layer has none."""
    keys, inverse = np.unique(layer, return_inverse=True)
    tops = np.array([parsed.layer_tops_mm.get(int(k), np.nan) for k in keys], float)
    return tops[inverse].reshape(np.shape(layer))


def _near_earlier(start: np.ndarray, end: np.ndarray, layer: np.ndarray, line_no: np.ndarray,
                  extrusions: Extrusions, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pairs of a nozzle path (of (m, 2) ``start`` → ``end``) and an extrusion of ``rows``
    printed before it on its layer, within its reach (`_reach`).

    Returns
    -------
    path, row
        (p,) index into the paths and extrusion row of each pair.
    """
    e = extrusions
    paths = rows_by_layer(np.arange(len(layer)), layer)
    beads = rows_by_layer(rows, e.layer)
    found_path, found_row = [], []
    for number, mine in paths.items():
        theirs = beads.get(number)
        if theirs is None:
            continue
        reach = _reach(e, theirs)
        tree = shapely.STRtree(shapely.linestrings(np.stack([e.start_mm[theirs],
                                                             e.end_mm[theirs]], axis=1)))
        lines = shapely.linestrings(np.stack([start[mine], end[mine]], axis=1))
        a, b = tree.query(lines, predicate="dwithin", distance=float(reach.max()))
        a, b = mine[a], theirs[b]
        gap = segment_distance_mm(start[a], end[a], e.start_mm[b], e.end_mm[b])
        keep = (gap < _reach(e, b)) & (e.line_no[b] < line_no[a])
        found_path.append(a[keep])
        found_row.append(b[keep])
    if not found_path:
        return np.zeros(0, int), np.zeros(0, int)
    return np.concatenate(found_path), np.concatenate(found_row)


def describe(hazards: dict[str, Any], tool: int = CONDUCTIVE_TOOL) -> list[str]:
    """Text lines of `Hazards.to_dict` output for ``tpslice verify``: a count per kind, then
    the gap cover."""
    names = {"parking_sweeps": "tool switches dragging a head or too low",
             "unretracted_t1_travels": f"T{tool} travels not retracted",
             "t1_travels_over_other_nets": f"low T{tool} travels over other nets",
             "isolated_via_dots": f"T{tool} dots shorter than {MIN_VIA_MM:g} mm",
             "t1_before_t0_layers": f"layers where T{tool} prints before the body"}
    found = [f"  {names[kind]:<44} {hazards[kind]:>6}" for kind in KINDS]
    gap = (f"  body fills {hazards['gap_fill_coverage']:.1%} of the narrow gaps between "
           "conductive beads")
    if hazards["gap_fill_worst_coverage"] is not None and hazards["gap_fill_worst_coverage"] < 1:
        gap += (f" (layer {hazards['gap_fill_worst_layer']} leaves the most open: "
                f"{hazards['gap_fill_worst_coverage']:.1%} filled)")
    return [*found, gap]


def _any_between(marks: np.ndarray, after: np.ndarray, before: np.ndarray) -> np.ndarray:
    """(k,) whether sorted ``marks`` holds a value strictly between each pair of bounds."""
    return np.searchsorted(marks, before, "left") > np.searchsorted(marks, after, "right")


def isolated_dots(parsed: ParsedGcode, tool: int) -> np.ndarray:
    """(n,) first lines of ``tool``'s extrusion runs shorter than `MIN_VIA_MM` with a
    retraction both since the extrusion before and until the one after.

    A run is extrusions that follow each other with no travel, wipe, pure E move or tool select
    between them.
    """
    e = parsed.extrusions
    if len(e) == 0:
        return np.zeros(0, int)
    stops = np.sort(np.concatenate([
        parsed.travels.line_no,
        np.array([ev.line_no for ev in parsed.events if ev.code in ("E", "T")], int)]))
    retractions = np.array([ev.line_no for ev in parsed.events
                            if ev.code == "E" and ev.value is not None and ev.value < 0], int)
    previous = np.concatenate([[0], e.line_no[:-1]])
    starts = np.concatenate([[True], (_any_between(stops, previous[1:], e.line_no[1:])
                                      | (e.tool[1:] != e.tool[:-1]))])
    first = np.flatnonzero(starts)
    last = np.concatenate([first[1:] - 1, [len(e) - 1]])
    length = np.add.reduceat(e.length_mm, first)
    following = np.concatenate([e.line_no[last[:-1] + 1], [parsed.line_count + 1]])
    dot = ((e.tool[first] == tool) & (length < MIN_VIA_MM)
           & _any_between(retractions, previous[first], e.line_no[first])
           & _any_between(retractions, e.line_no[last], following))
    return e.line_no[first[dot]]


def conductive_first_layers(extrusions: Extrusions, tool: int) -> np.ndarray:
    """(n,) per layer where some part extrusion of ``tool`` comes before a part extrusion of
    another tool, the line of the layer's first part extrusion by ``tool`` (sorted)."""
    e = extrusions
    part = part_rows(e)
    mine = rows_by_layer(np.flatnonzero(part & (e.tool == tool)), e.layer)
    body = rows_by_layer(np.flatnonzero(part & (e.tool != tool)), e.layer)
    found = [int(e.line_no[rows].min()) for layer, rows in mine.items()
             if layer in body and e.line_no[rows].min() < e.line_no[body[layer]].max()]
    return np.sort(np.asarray(found, int))
