"""The paper's user study, simulated as the world is: recognition accuracy against the spread
of finger capacitance between people.

Run from the repository's root: ``python benchmarks/sensing.py [--participants N]``.

Two genuinely different 16-touchpoint double-wire circuits: ``uniform`` (every conduit holds
120 kΩ: the paper's equal resistors), and ``mixed`` (conduits that hold 75–200 kΩ, as a
compact object’s do: the per-conduit design, with unequal resistors). Each participant's
finger is c = 100 + ε pF, ε ~ N(0, σ), for their whole session. A calibration is made once
per participant at the nominal finger (100 pF) as ``tpslice sense calibrate`` makes one by
default: 1.5 s of no touch, then three touches of each point, 1.5 s kept of each. Then the
participant touches every point 3 times, in random order or from the top of the ladder down
(0.8 s per touch, 0.4 s between, 50 readings per second). A touch counts as recognised when
the recogniser's state over the second half of it is that touchpoint.

What the world adds (`World`, every effect on by default; ``--kind`` turns them all off):

- the no-touch delay comes from the pin and the wire (``pin_pf``) charging through the whole
  chain and does not follow the finger; a touch adds its rise above it (Elmore: the two
  delays add), and a rise is proportional to the finger's capacitance;
- a touch's capacitance ramps up (and on release down) over ``ramp_s``;
- each touch presses a little differently (``jitter_pf``), and the finger's capacitance walks
  during the session (``walk_pf``, per √s);
- a reading's noise grows with its delay (``noise_us`` + ``noise_share`` × delay);
- the firmware rounds every edge to a tick (62.5 ns: the worst case, all edges of a reading
  rounded alike) and has a tick of latency the host may misjudge by one tick.

The sizes of these effects are estimates, not measurements (no recording of a printed object
has been made yet): replace `World`'s defaults with measured ones when there are some. The
per-touch jitter and the walk set a ceiling (about 99 % at σ = 0 on ``uniform``, 97–98 % on
``mixed``, whose top points are closer) that no correction of a person's shift can pass.

Figures (``--participants 30``; correction on / off / on and anchored, %):

=====================  ==================  ==================  ==================
design, order          σ = 0               σ = 2 pF            σ = 5 pF
=====================  ==================  ==================  ==================
uniform, random        98.8 / 98.4 / 98.5  98.3 / 91.6 / 98.8  98.5 / 72.9 / 98.8
uniform, top-down      99.4 / 99.4 / 98.8  96.8 / 93.0 / 98.5  95.0 / 75.4 / 97.8
mixed, random          97.3 / 96.5 / 96.9  96.2 / 88.8 / 96.7  97.2 / 69.2 / 97.4
mixed, top-down        98.1 / 98.3 / 96.9  96.0 / 89.6 / 97.2  93.5 / 71.1 / 96.4
=====================  ==================  ==================  ==================

From the top down, the first pass through the close top points cannot tell a finger a few
percent lighter from one a few percent heavier touching the next point down (a shift by one
point explains the run as well): most of what is lost from the top down is lost there, and
an anchor (``sense run --anchor``) is the cure.

Prints, per design and touch order, the accuracy for σ = 0 … 5 pF with the drift correction
on and off, and on with an anchor (the participant touches the top point first, ``sense run
--anchor``; that touch is not counted), and at the σ at which the uncorrected accuracy is the
paper's 89.49 %.
"""

from __future__ import annotations

import argparse
import itertools
import math
import time
from dataclasses import dataclass, replace

import numpy as np

from tpslice.electrical.choose import design_circuit
from tpslice.electrical.circuit import touch_response
from tpslice.electrical.design import CircuitRequest, ConduitRequest, DesignParams
from tpslice.profiles import load_profile
from tpslice.sensing.calibrate import SETTLE_S, Calibration, class_stats, quantum_us
from tpslice.sensing.recognize import Recognizer

POINTS = 16
PARTICIPANTS = 100
REPEATS = 3
RATE_HZ = 50
HOLD_S, GAP_S = 0.8, 0.4
#: What ``tpslice sense calibrate`` does by default: touches per point, and the seconds of
#: each it keeps.
CALIBRATE_TOUCHES = 3
CALIBRATE_S = 3.0 - SETTLE_S
SIGMAS_PF = (0, 1, 2, 3, 4, 5)
NOMINAL_PF = 100.0
#: The paper's participants' accuracy with its recogniser (no drift correction).
PAPER_ACCURACY = 0.8949
ORDERS = ("random", "top-down")


@dataclass(frozen=True)
class World:
    """What makes real readings harder than a design's predicted delays."""

    pin_pf: float = 10.0          # receive pin and wire
    ramp_s: float = 0.08          # a touch's capacitance rises and falls over this
    jitter_pf: float = 1.5        # spread of each touch's capacitance
    walk_pf: float = 0.15         # in-session random walk, pF per √s
    noise_us: float = 0.1         # reading noise at no delay, µs
    noise_share: float = 0.003    # and its growth with the delay
    tick_us: float = 0.0625       # firmware rounding
    latency_error_ticks: float = 1.0

    @classmethod
    def kind(cls) -> World:
        """The old benchmark's world: instant touches, constant white noise, nothing else."""
        return cls(0.0, 0.0, 0.0, 0.0, 0.3, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Design:
    """One circuit: the touch rises at 100 pF and the no-touch delay, µs."""

    name: str
    rises_us: np.ndarray
    chain_ohm: float

    def base_us(self, world: World) -> float:
        return math.log(2.0) * self.chain_ohm * world.pin_pf * 1e-12 * 1e6

    def delays_us(self, world: World, finger_pf: np.ndarray | float) -> np.ndarray:
        """Delay of a touch of each point (last axis) with the finger's capacitance."""
        return self.base_us(world) + self.rises_us * np.asarray(finger_pf)[..., None] / \
            NOMINAL_PF

    def least_gap_us(self, world: World) -> float:
        nominal = self.delays_us(world, NOMINAL_PF)
        return float(np.min(np.diff(np.concatenate([[self.base_us(world)], nominal]))))


def designs() -> list[Design]:
    """The ``uniform`` and ``mixed`` circuits (the design tpslice would choose for each)."""
    params = DesignParams.from_board(load_profile("arduino-uno-r4"))
    names = tuple(f"tp{i}" for i in range(1, POINTS + 1))
    mixed = np.random.default_rng(7).uniform(75e3, 200e3, POINTS - 1)
    found = []
    for label, capacities in (("uniform", np.full(POINTS - 1, 120e3)), ("mixed", mixed)):
        conduits = [ConduitRequest("wire-in", names[0], "conductor", 300.0)]
        conduits += [ConduitRequest(a, b, "resistor", float(c))
                     for (a, b), c in zip(itertools.pairwise(names), capacities, strict=True)]
        conduits.append(ConduitRequest(names[-1], "wire-out", "conductor", 300.0))
        request = CircuitRequest("double", names, tuple(conduits))
        result = design_circuit(request, params)
        chosen = next(c for c in result.candidates if c.method == result.method)
        chain = np.array([chosen.external_ohm, *chosen.resistor_ohm])
        rises = touch_response("double", chain, params.constants, request.lead_ohm,
                               request.tail_ohm).delay_s * 1e6
        found.append(Design(f"{label} ({chosen.method})", rises,
                            float(chain.sum() + request.lead_ohm + request.tail_ohm)))
    return found


def readings(design: Design, world: World, finger_pf: np.ndarray, point: np.ndarray,
             rng: np.random.Generator) -> np.ndarray:
    """What the board reports for a finger (pF, per reading) on ``point`` (−1: none)."""
    touched = point >= 0
    delay = np.where(touched, design.delays_us(world, finger_pf)[
        np.arange(len(point)), np.maximum(point, 0)], design.base_us(world))
    noisy = delay + rng.normal(0.0, 1.0, len(delay)) * (world.noise_us
                                                         + world.noise_share * delay)
    if world.tick_us:
        noisy = np.floor(noisy / world.tick_us) * world.tick_us
    return noisy + world.latency_error_ticks * world.tick_us


def calibration(design: Design, world: World, rng: np.random.Generator,
                touches: int = CALIBRATE_TOUCHES) -> Calibration:
    """A calibration at the nominal finger, as ``tpslice sense calibrate`` makes one: no
    touch, then ``touches`` touches of each point, each `CALIBRATE_S` long (what is kept of
    the prompt's seconds)."""
    count = round(CALIBRATE_S * RATE_HZ)
    classes = []
    for point in range(-1, POINTS):
        recorded = []
        for _ in range(touches if point >= 0 else 1):
            finger = NOMINAL_PF + rng.normal(0.0, world.jitter_pf) if point >= 0 else 0.0
            recorded.append(readings(design, world, np.full(count, finger),
                                     np.full(count, point), rng))
        classes.append(class_stats("none" if point < 0 else f"tp{point + 1}", recorded,
                                   quantum_us(62.5)))
    return Calibration(tuple(classes), {"board": "simulated"}, 62.5)


def session(design: Design, world: World, recognizer: Recognizer, finger_pf: float,
            order: str, rng: np.random.Generator) -> tuple[int, int]:
    """One participant's touches: (recognised, total). With an anchored recogniser the
    session starts with a touch of the anchor, which is not counted."""
    if order == "random":
        touches = rng.permutation(np.repeat(np.arange(POINTS), REPEATS))
    else:
        touches = np.tile(np.arange(POINTS)[::-1], REPEATS)
    if recognizer.anchor_index is not None:
        touches = np.concatenate([[recognizer.anchor_index - 1], touches])
    hold, gap = round(HOLD_S * RATE_HZ), round(GAP_S * RATE_HZ)
    per_touch = gap + hold
    t = np.arange(per_touch) / RATE_HZ
    ramp = max(world.ramp_s, 1e-9)
    # How much of the finger is on the point: the release of the last touch, then the next.
    on = np.clip((t - GAP_S) / ramp, 0.0, 1.0)
    off = np.clip(1.0 - t / ramp, 0.0, 1.0) if world.ramp_s else np.zeros_like(t)
    walk = np.cumsum(rng.normal(0.0, world.walk_pf / math.sqrt(RATE_HZ),
                                len(touches) * per_touch)).reshape(len(touches), per_touch)
    recognised, previous, previous_pf = 0, -1, 0.0
    for index, point in enumerate(touches):
        touch_pf = finger_pf + rng.normal(0.0, world.jitter_pf) + walk[index]
        releasing = (off > 0) & (previous >= 0)
        finger = np.where(t >= GAP_S, on * touch_pf, np.where(releasing, off * previous_pf,
                                                              0.0))
        which = np.where(t >= GAP_S, point, np.where(releasing, previous, -1))
        states = [recognizer.feed(float(v)).touchpoint
                  for v in readings(design, world, finger, which, rng)]
        scored = index > 0 or recognizer.anchor_index is None
        recognised += scored and all(s == f"tp{point + 1}" for s in states[gap + hold // 2:])
        previous, previous_pf = point, float(touch_pf[-1])
    return recognised, len(touches) - (recognizer.anchor_index is not None)


def accuracy(design: Design, world: World, sigma_pf: float, mode: str, order: str,
             participants: int) -> float:
    """Share of touches recognised over the participants, with the correction ``off``,
    ``on``, or on and ``anchored`` (the top point touched first); the same people in every
    mode: the seed depends on σ and the order only."""
    rng = np.random.default_rng([round(sigma_pf * 1000), ORDERS.index(order)])
    hits = total = 0
    for _ in range(participants):
        cal = calibration(design, world, rng)
        shift = rng.normal(0.0, sigma_pf) if sigma_pf else 0.0
        recognizer = Recognizer(cal, adaptive=mode != "off",
                                anchor=f"tp{POINTS}" if mode == "anchored" else None)
        result = session(design, world, recognizer, NOMINAL_PF + shift, order, rng)
        hits, total = hits + result[0], total + result[1]
    return hits / total


def paper_sigma(design: Design, world: World, order: str, participants: int) -> float:
    """The σ at which the uncorrected accuracy is the paper's 89.49 % (bisection, ±0.25 pF)."""
    low, high = 0.0, 20.0
    while high - low > 0.5:
        middle = (low + high) / 2
        if accuracy(design, world, middle, "off", order, participants) > PAPER_ACCURACY:
            low = middle
        else:
            high = middle
    return (low + high) / 2


def report(design: Design, world: World, order: str, participants: int) -> None:
    """Print one design's and order's table."""
    print(f"\n{design.name}, {order} order: delays {design.delays_us(world, NOMINAL_PF)[0]:.1f}"
          f" … {design.delays_us(world, NOMINAL_PF)[-1]:.1f} µs over no touch "
          f"{design.base_us(world):.1f} µs, least gap {design.least_gap_us(world):.2f} µs")
    print(f"{'σ (pF)':>7} {'correction on':>14} {'correction off':>15} {'difference':>11} "
          f"{'on, anchored':>13}")
    paper = paper_sigma(design, world, order, participants)
    for sigma in (*SIGMAS_PF, paper):
        on, off, anchored = (accuracy(design, world, sigma, mode, order, participants)
                             for mode in ("on", "off", "anchored"))
        note = "   (σ where uncorrected is the paper's 89.49 %)" if sigma == paper else ""
        print(f"{sigma:7.2f} {on:14.1%} {off:15.1%} {(on - off) * 100:+10.1f} pt "
              f"{anchored:13.1%}{note}", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--participants", type=int, default=PARTICIPANTS)
    parser.add_argument("--kind", action="store_true",
                        help="the old benchmark's world (instant touches, white noise)")
    parser.add_argument("--order", choices=ORDERS, help="one touch order only")
    args = parser.parse_args()
    world = World.kind() if args.kind else World()
    started = time.perf_counter()
    for design in designs():
        for order in [args.order] if args.order else ORDERS:
            report(design, replace(world), order, args.participants)
    print(f"\n({args.participants} participants × {POINTS} points × {REPEATS} touches per σ, "
          f"mode, order and design; {time.perf_counter() - started:.0f} s)")


if __name__ == "__main__":
    main()
