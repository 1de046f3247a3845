"""The resistance of a planned serpentine as the resistor network its beads make.

The formula ρ_xy·L + ρ_z·H counts a bead's centreline; printed beads also conduct where a
short-chord stretch of the serpentine folds back within a bead width (current takes the short
way across), and a via joins its two levels through one more layer interface than its height
counts. The planner therefore measures each planned conductor with the same deposit model that
``tpslice verify`` applies to the G-code (`tpslice.deposit.beads` and `.contacts`), between
the touchpoint solids at its ends, and cuts the serpentine until that network hits the target.
"""

from __future__ import annotations

import numpy as np

from tpslice.deposit.beads import bead_elements
from tpslice.deposit.contacts import contacts
from tpslice.deposit.network import terminal_resistances
from tpslice.planning.conductive import SweptSolid
from tpslice.planning.resistor.conductor import TraceError
from tpslice.planning.resistor.trace import ResistorTrace

#: Cuts tried to bring the network onto the target.
CUT_ROUNDS = 12
#: Secant steps taking the last of it off the conductor's end.
END_ROUNDS = 5
#: The network is on target within this fraction.
ON_TARGET = 0.003


def trace_beads(trace: ResistorTrace) -> tuple[np.ndarray, ...]:
    """Every bead of a planned conductor: (m, 2) starts and ends, (m,) z of each layer."""
    h = trace.layer_height_mm
    starts, ends, z = [], [], []
    for level in trace.levels:
        points = level.points_mm
        for layer in range(level.bottom_layer, level.bottom_layer + trace.trace_layers):
            starts.append(points[:-1])
            ends.append(points[1:])
            z.append(np.full(len(points) - 1, (layer + 1) * h))
    for via in trace.vias:
        for layer in via.layers:
            starts.append(via.points_mm[:1])
            ends.append(via.points_mm[1:])
            z.append(np.array([(layer + 1) * h]))
    return np.vstack(starts), np.vstack(ends), np.concatenate(z)


def network_ohm(trace: ResistorTrace, ends: tuple[SweptSolid, SweptSolid], xy_ohm_mm: float,
                z_ohm_mm: float, contact_ohm: float = 0.0, corner_scale: float = 1.0) -> float:
    """Resistance of the conductor between the solids at its two ends, Ω.

    Parameters
    ----------
    trace
        The planned conductor.
    ends
        The touchpoint solids it joins (their balls are the terminals, as in verify).
    xy_ohm_mm, z_ohm_mm
        Volume resistivities (`tpslice.deposit.beads.volume_resistivities`), Ω·mm.
    contact_ohm
        Added as the formula adds it.
    corner_scale
        Factor on the corner rule (`tpslice.deposit.beads.bead_elements`).
    """
    start, end, z = trace_beads(trace)
    width = np.full(len(z), trace.width_mm)
    elements = bead_elements(start, end, z, width, np.full(len(z), trace.layer_height_mm),
                             corner_scale=corner_scale)
    touching = contacts(elements, xy_ohm_mm, z_ohm_mm)
    centre = elements.centre_mm
    # A bead whose outline reaches into the ball touches the printed solid there.
    reach = trace.width_mm / 2 + 0.05
    terminals = [np.flatnonzero(np.linalg.norm(centre - solid.samples_mm[0], axis=1)
                                <= solid.radius_mm + reach) for solid in ends]
    return float(terminal_resistances(len(elements), touching, terminals)[0, 1]) + contact_ohm


def cut_to_network(full: ResistorTrace, target_ohm: float, ends: tuple[SweptSolid, SweptSolid],
                   rho_xy: float, rho_z: float, contact_ohm: float, xy_ohm_mm: float,
                   z_ohm_mm: float, full_ohm: float | None = None
                   ) -> tuple[ResistorTrace, float]:
    """The conductor cut so that its network resistance is ``target_ohm``.

    The cut is set by the formula's target (`ResistorTrace.cut_to`); the network result is not
    a smooth function of it (shortening every chord changes where the serpentine folds), so the
    formula's target is searched: scaled by target / result until the target is bracketed,
    then by false position alternating with bisection. Never beyond what the full conductor
    holds or below its shortest cut. ``full_ohm``, the full conductor's network resistance
    when known, sets the first guess. Returns the closest cut found and its network
    resistance.
    """
    held = full.resistance_ohm(rho_xy, rho_z, contact_ohm)
    least = 1.001 * full.shortest.resistance_ohm(rho_xy, rho_z, contact_ohm)
    below: tuple[float, float] | None = None   # (formula aim, network) under the target
    above: tuple[float, float] | None = None
    best: tuple[float, ResistorTrace, float] | None = None
    aim = target_ohm * held / full_ohm if full_ohm else target_ohm
    for round_ in range(CUT_ROUNDS):
        aim = min(max(aim, least), held)
        cut = full.cut_to(aim, rho_xy, rho_z, contact_ohm) if aim < held else full
        ohm = network_ohm(cut, ends, xy_ohm_mm, z_ohm_mm, contact_ohm)
        miss = abs(ohm / target_ohm - 1)
        if best is None or miss < best[0]:
            best = (miss, cut, ohm)
        if miss <= ON_TARGET:
            break
        if ohm < target_ohm:
            below = (aim, ohm)
        else:
            above = (aim, ohm)
        if below and above:
            if above[0] - below[0] < 1.0:
                break
            if round_ % 2:
                aim = (below[0] + above[0]) / 2
            else:
                aim = below[0] + (target_ohm - below[1]) * (above[0] - below[0]) / (
                    above[1] - below[1])
        else:
            if (aim >= held and ohm < target_ohm) or (aim <= least and ohm > target_ohm):
                break
            aim *= target_ohm / ohm
    if best[0] > ON_TARGET and above is not None:
        best = _refine_at_the_end(full, above[0], target_ohm, ends, rho_xy, rho_z,
                                  contact_ohm, xy_ohm_mm, z_ohm_mm, best)
    return best[1], best[2]


def _refine_at_the_end(full: ResistorTrace, aim: float, target_ohm: float,
                       ends: tuple[SweptSolid, SweptSolid], rho_xy: float, rho_z: float,
                       contact_ohm: float, xy_ohm_mm: float, z_ohm_mm: float,
                       best: tuple[float, ResistorTrace, float]
                       ) -> tuple[float, ResistorTrace, float]:
    """Where the uniform cut jumps past the target, take the rest off the last chords of the
    cut just above it (a change the network follows smoothly), by the secant method."""
    held = full.resistance_ohm(rho_xy, rho_z, contact_ohm)
    start = full.cut_to(aim, rho_xy, rho_z, contact_ohm) if aim < held else full
    first = network_ohm(start, ends, xy_ohm_mm, z_ohm_mm, contact_ohm)
    points = [(0.0, first)]
    excess = (first - target_ohm) / rho_xy
    for _ in range(END_ROUNDS):
        try:
            cut = start.shorten_end(excess)
        except TraceError:
            break
        ohm = network_ohm(cut, ends, xy_ohm_mm, z_ohm_mm, contact_ohm)
        miss = abs(ohm / target_ohm - 1)
        if miss < best[0]:
            best = (miss, cut, ohm)
        if miss <= ON_TARGET:
            break
        (x0, y0), (x1, y1) = points[-1], (excess, ohm)
        points.append((x1, y1))
        if abs(y1 - y0) < 1e-9:
            break
        excess = x1 + (target_ohm - y1) * (x1 - x0) / (y1 - y0)
        if excess <= 0:
            break
    return best
