"""The jog table behind `tpslice.deposit.corners.JOG_KEPT`, made again from field solves.

Run from the repository's root: ``python benchmarks/jogs.py [--check]``. A jog is a segment
between two bends of opposite senses (what a serpentine cut short leaves of its chords). For
each turn of `TURN_DEG` and middle length of `JOG_LENGTH_W` it field-solves (0.025 mm grid,
one layer) a jog with long arms and a straight bar, and takes the jog's saving (its
centreline less its field-solved length, in squares) over its two bends' isolated savings.
Rows are scaled to 1 at the longest middles, made non-decreasing, and below 60° repeat the
60° row (see the constant's comment). Prints the table as the module holds it, the largest
difference from the module's table, and, with ``--check``, the network against the field on
serpentines cut short (about five minutes on one core).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from tpslice.deposit.corners import JOG_KEPT, JOG_LENGTH_W, SAVED_SQUARES, TURN_DEG
from tpslice.verify.field import rasterise, resistance

W = 0.8
H = 0.24
CELL = 0.025
#: Rows below this turn repeat its row, degrees.
FLOOR_DEG = 60.0


def field_mm(points: np.ndarray, split_y: float | None) -> float:
    """Field-solved length between cells 1 mm in from each end (split at ``split_y``)."""
    deposit = rasterise(points[:-1], points[1:], np.zeros(len(points) - 1, int),
                        np.full(len(points) - 1, W), H, CELL)
    x, y = deposit.centres_mm()[:, 0], deposit.centres_mm()[:, 1]
    high, low = x <= points[0, 0] + 1.0, x >= points[-1, 0] - 1.0
    if split_y is not None:
        high, low = high & (y <= split_y), low & (y >= split_y)
    return resistance(deposit, high, low, 1.0, 1.0).ohm * W * H


def jog_saved_squares(turn_deg: float, middle_w: float) -> float:
    """What a jog with long arms saves, in squares."""
    middle = middle_w * W
    arm = 6.0 + middle
    a = math.radians(turn_deg)
    p1 = np.array([arm, 0.0])
    p2 = p1 + middle * np.array([math.cos(a), math.sin(a)])
    jog = np.array([[0.0, 0.0], p1, p2, p2 + np.array([arm, 0.0])])
    straight = np.array([[0.0, 0.0], [2 * arm, 0.0]])
    # A sharp jog's arms pass each other: its terminals are split between them.
    added = field_mm(jog, p2[1] / 2 if turn_deg > 90 else None) - field_mm(straight, None)
    return (middle - added) / W


def table() -> np.ndarray:
    """(len(TURN_DEG), len(JOG_LENGTH_W)) `JOG_KEPT` from field solves."""
    saved = np.zeros((len(TURN_DEG), len(JOG_LENGTH_W)))
    for i, turn in enumerate(TURN_DEG[1:], 1):
        saved[i, 1:] = [jog_saved_squares(turn, w) for w in JOG_LENGTH_W[1:]]
        print(f"  {turn:5.1f}° solved", file=sys.stderr, flush=True)
    kept = saved / np.maximum(2 * SAVED_SQUARES[:, None], 1e-12)
    kept[1:] /= kept[1:, -3:].mean(axis=1, keepdims=True)
    floor = int(np.searchsorted(TURN_DEG, FLOOR_DEG))
    kept[1:floor] = kept[floor]
    kept = np.minimum(np.maximum.accumulate(np.clip(kept, 0.0, None), axis=1), 1.0)
    kept[0] = 1.0
    return kept


def check() -> None:
    """The network against the field on serpentines cut short, 3 layers."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from tests.deposit.test_against_field import both_ohm, serpentine
    print("chord mm  slant °  network Ω   field Ω  network/field")
    for chord in (0.4, 0.56, 0.82, 1.2, 2.0):
        for slant in (67.5, 90.0):
            network, field = both_ohm([(serpentine(chord, 12, slant), [0, 1, 2])])
            print(f"{chord:8.2f} {slant:8.1f} {network:10.0f} {field:9.0f} "
                  f"{network / field - 1:+13.2%}", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--check", action="store_true", help="also check cut serpentines")
    args = parser.parse_args()
    kept = table()
    print("JOG_KEPT = np.array([")
    for row in kept:
        print("    [" + ", ".join(f"{v:.3f}" for v in row) + "],")
    print("])")
    print(f"largest difference from the module's table: {np.abs(kept - JOG_KEPT).max():.4f}")
    if args.check:
        check()


if __name__ == "__main__":
    main()
