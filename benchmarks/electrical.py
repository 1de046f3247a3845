"""Benchmark of the electrical stage: prints timings (run: python benchmarks/electrical.py).

- the paper's single-wire grid search for N = 16 (target ≤ 50 ms; the paper's implementation
  takes 0.6–2.7 s per call with a symbolic solver),
- a whole design (grid search plus the per-conduit optimisation) for N = 4, 9, 16, both wirings.
"""

from __future__ import annotations

import statistics
import time

from tpslice.electrical.choose import design_circuit
from tpslice.electrical.circuit import WIRINGS
from tpslice.electrical.design import CircuitRequest, ConduitRequest, DesignParams
from tpslice.electrical.search import single_wire_grid
from tpslice.profiles import load_profile


def _request(wiring: str, n: int, max_ohm: float) -> CircuitRequest:
    names = tuple(f"tp{i}" for i in range(1, n + 1))
    conduits = [ConduitRequest("wire", "tp1", "conductor", 2e3)]
    conduits += [ConduitRequest(names[i], names[i + 1], "resistor", max_ohm + 1e5 * i)
                 for i in range(n - 1)]
    if wiring == "double":
        conduits.append(ConduitRequest(names[-1], "wire2", "conductor", 2e3))
    return CircuitRequest(wiring, names, tuple(conduits))  # type: ignore[arg-type]


def main() -> None:
    params = DesignParams.from_board(load_profile("arduino-uno-r4"))
    runs = []
    for _ in range(30):
        started = time.perf_counter()
        grid = single_wire_grid(16, 2.0e6, params.constants, params.limits)
        runs.append(time.perf_counter() - started)
    assert grid is not None
    cells = grid.min_gap_grid_s.size
    print(f"single-wire grid search, N = 16, {cells} cells: median "
          f"{statistics.median(runs) * 1e3:.1f} ms, max {max(runs) * 1e3:.1f} ms "
          f"(target ≤ 50 ms); r1 = {grid.r1_ohm / 1e3:g} kΩ, r = {grid.r_ohm / 1e3:g} kΩ")

    for wiring in WIRINGS:
        for n in (4, 9, 16):
            started = time.perf_counter()
            design = design_circuit(_request(wiring, n, 1.5e6), params)
            elapsed = time.perf_counter() - started
            paper, per_conduit = design.candidates
            print(f"design {wiring}-wire N = {n:2d}: {elapsed:.2f} s; tolerated shift "
                  f"{paper.worst_shift_f * 1e12:.2f} pF (paper) → "
                  f"{per_conduit.worst_shift_f * 1e12:.2f} pF (per-conduit), "
                  f"R1 = {design.external_resistor_ohm / 1e3:g} kΩ")


if __name__ == "__main__":
    main()
