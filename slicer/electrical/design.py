"""What the electrical design (stage 2 of the pipeline) takes and returns.

The question (`CircuitRequest`: wiring, touchpoints in series order and each conduit's kind and
capacity), the board's design parameters (`DesignParams`), one set of resistances and how it
performs (`Candidate`) and the answer (`ElectricalDesign`). `tpslice.electrical.choose` makes
the design.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from tpslice.electrical.circuit import Constants, Wiring
from tpslice.electrical.search import SearchLimits
from tpslice.errors import InputError, TpsliceError
from tpslice.profiles import Profile

ConduitKind = Literal["conductor", "resistor"]


class DesignError(TpsliceError):
    """No resistances meet the design's constraints."""


@dataclass(frozen=True)
class ConduitRequest:
    """A conduit between two points, as routing found it.

    Attributes
    ----------
    from_name, to_name
        The points it joins (wiring point or touchpoint names).
    kind
        ``conductor`` (solid conductive, from a wiring point) or ``resistor`` (a serpentine).
    max_ohm
        Resistor: the most its serpentine can hold, Ω. Conductor: its own resistance, Ω.
    min_ohm
        Resistor: the least its serpentine can be cut to and still join its ends, Ω.
    """

    from_name: str
    to_name: str
    kind: ConduitKind
    max_ohm: float
    min_ohm: float = 0.0


@dataclass(frozen=True)
class CircuitRequest:
    """The circuit to design.

    Attributes
    ----------
    wiring
        ``single`` or ``double``.
    touchpoints
        Names in series order.
    conduits
        Single-wire: the conductor from the wiring point to touchpoint 1, then the N − 1
        resistors between consecutive touchpoints. Double-wire: the same, then the conductor
        from touchpoint N to the second wiring point.
    """

    wiring: Wiring
    touchpoints: tuple[str, ...]
    conduits: tuple[ConduitRequest, ...]

    def __post_init__(self) -> None:
        n = len(self.touchpoints)
        kinds = [c.kind for c in self.conduits]
        expected = ["conductor"] + ["resistor"] * (n - 1)
        if self.wiring == "double":
            expected.append("conductor")
        if n < 1 or kinds != expected:
            raise ValueError(f"{self.wiring}-wire with {n} touchpoints needs conduits "
                             f"{expected}, got {kinds}")

    @property
    def resistors(self) -> tuple[ConduitRequest, ...]:
        """The resistor conduits, in series order."""
        return tuple(c for c in self.conduits if c.kind == "resistor")

    @property
    def lead_ohm(self) -> float:
        """The first conductor's resistance."""
        return self.conduits[0].max_ohm

    @property
    def tail_ohm(self) -> float:
        """Double-wire: the last conductor's resistance (0 for single-wire)."""
        return self.conduits[-1].max_ohm if self.wiring == "double" else 0.0


@dataclass(frozen=True)
class DesignParams:
    """The sensing circuit and what the design must keep.

    Attributes
    ----------
    constants
        Supply, threshold, input resistance, finger capacitance.
    limits
        Minimum gap, v_p(0) limit, r_1 range and grid steps.
    clock_hz
        Microcontroller clock, for delays in cycles.
    """

    constants: Constants
    limits: SearchLimits
    clock_hz: float

    @classmethod
    def from_board(cls, board: Profile) -> DesignParams:
        """Read the parameters from a board profile.

        Raises
        ------
        InputError
            When its settings contradict each other (an empty r_1 range, a threshold the
            send pin never reaches).
        """
        check_board(board)
        constants = Constants(board["electrical.supply_v"], board["electrical.threshold_v"],
                              board["electrical.input_resistance_ohm"],
                              board["design.finger_capacitance_pf"] * 1e-12)
        limits = SearchLimits(board["design.min_gap_us"] * 1e-6,
                              board["design.safety_factor"] * board["electrical.threshold_v"],
                              board["design.r1_min_ohm"], board["design.r1_max_ohm"],
                              board["design.r1_step_ohm"], board["design.r_step_ohm"])
        return cls(constants, limits, board["timing.clock_hz"])


def check_board(board: Profile) -> None:
    """Refuse a board profile whose settings each pass their own range but not together.

    Raises
    ------
    InputError
        One line per contradiction (an empty r_1 range, a threshold not below the supply),
        naming both settings and where each was set.
    """
    problems = []

    def setting(key: str) -> str:
        return f"{key} {board[key]:g} ({board.sources.get(key, 'default')})"

    if board["design.r1_min_ohm"] > board["design.r1_max_ohm"]:
        problems.append(f"board profile {board.name!r}: {setting('design.r1_min_ohm')} is "
                        f"above {setting('design.r1_max_ohm')}: no external resistor is "
                        "between them; make the minimum the smaller")
    if board["electrical.threshold_v"] >= board["electrical.supply_v"]:
        problems.append(f"board profile {board.name!r}: {setting('electrical.threshold_v')} "
                        f"is not below {setting('electrical.supply_v')}: the pin never "
                        "reads high; set the threshold below the supply")
    if problems:
        raise InputError(*problems)


@dataclass(frozen=True)
class Candidate:
    """One complete set of resistances and how it performs.

    Attributes
    ----------
    method
        ``paper`` or ``per-conduit``.
    external_ohm
        r_1 (E24), Ω.
    resistor_ohm
        Target of each resistor conduit in series order, Ω.
    delays_s, initial_v
        Per touchpoint (series order).
    min_gap_s
        Smallest gap between touchpoint delays (double-wire: also t_1 from "no touch").
    worst_shift_f
        Largest capacitance shift every touchpoint tolerates, F.
    """

    method: str
    external_ohm: float
    resistor_ohm: tuple[float, ...]
    delays_s: tuple[float, ...]
    initial_v: tuple[float, ...]
    min_gap_s: float
    worst_shift_f: float


@dataclass(frozen=True)
class ConduitDesign:
    """A conduit's design: ``target_ohm`` is what the planner must print."""

    from_name: str
    to_name: str
    kind: ConduitKind
    target_ohm: float
    min_ohm: float
    max_ohm: float


@dataclass(frozen=True)
class TouchpointDesign:
    """Predicted behaviour of one touchpoint.

    Attributes
    ----------
    delay_us, delay_cycles
        Threshold-crossing delay when touched, µs and microcontroller clock cycles.
    initial_v
        v_p(0⁺), V.
    eps_low_pf, eps_high_pf
        Tolerated capacitance shift (ε range), pF; ``eps_high_pf`` is inf for the largest
        delay.
    """

    name: str
    delay_us: float
    delay_cycles: float
    initial_v: float
    eps_low_pf: float
    eps_high_pf: float


@dataclass(frozen=True)
class ElectricalDesign:
    """The chosen design and the alternatives considered.

    Attributes
    ----------
    wiring
        ``single`` or ``double``.
    external_resistor_ohm
        The resistor to buy (E24), Ω.
    conduits
        Every conduit in series order, with its target resistance.
    touchpoints
        Every touchpoint in series order.
    min_gap_us, min_gap_cycles
        Smallest delay gap of the chosen design.
    tolerated_shift_pf
        Worst-case tolerated capacitance shift, pF.
    method
        Which candidate was chosen.
    candidates
        Both designs.
    """

    wiring: Wiring
    external_resistor_ohm: float
    conduits: tuple[ConduitDesign, ...]
    touchpoints: tuple[TouchpointDesign, ...]
    min_gap_us: float
    min_gap_cycles: float
    tolerated_shift_pf: float
    method: str
    candidates: tuple[Candidate, ...]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (infinite shifts become None)."""
        def finite(x: float) -> float | None:
            return float(x) if np.isfinite(x) else None

        return {
            "wiring": self.wiring, "external_resistor_ohm": self.external_resistor_ohm,
            "method": self.method, "min_gap_us": self.min_gap_us,
            "min_gap_cycles": self.min_gap_cycles, "tolerated_shift_pf": self.tolerated_shift_pf,
            "conduits": [{"from": c.from_name, "to": c.to_name, "kind": c.kind,
                          "target_ohm": c.target_ohm, "min_ohm": c.min_ohm,
                          "max_ohm": c.max_ohm} for c in self.conduits],
            "touchpoints": [{"name": t.name, "predicted_delay_us": t.delay_us,
                             "delay_cycles": t.delay_cycles, "initial_v": t.initial_v,
                             "tolerated_shift_pf": [finite(t.eps_low_pf),
                                                    finite(t.eps_high_pf)]}
                            for t in self.touchpoints],
            "candidates": [{"method": c.method, "external_resistor_ohm": c.external_ohm,
                            "resistor_ohm": list(c.resistor_ohm),
                            "min_gap_us": c.min_gap_s * 1e6,
                            "tolerated_shift_pf": c.worst_shift_f * 1e12}
                           for c in self.candidates],
        }
