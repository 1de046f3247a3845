"""The electrical design: the paper's grid search, the per-conduit optimisation, E24, errors."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tests.shipped import board, params
from tpslice.electrical.choose import design_circuit
from tpslice.electrical.circuit import touch_response
from tpslice.electrical.design import (
    CircuitRequest,
    ConduitRequest,
    DesignError,
    DesignParams,
)
from tpslice.electrical.e24 import E24_MANTISSAS
from tpslice.electrical.search import minimum_gap_s, single_wire_grid
from tpslice.errors import InputError


def _request(wiring: str, maxima: list[float], lead_ohm: float = 2e3) -> CircuitRequest:
    n = len(maxima) + 1
    names = tuple(f"tp{i}" for i in range(1, n + 1))
    conduits = [ConduitRequest("wire", "tp1", "conductor", lead_ohm)]
    conduits += [ConduitRequest(names[i], names[i + 1], "resistor", m)
                 for i, m in enumerate(maxima)]
    if wiring == "double":
        conduits.append(ConduitRequest(names[-1], "wire2", "conductor", lead_ohm))
    return CircuitRequest(wiring, names, tuple(conduits))  # type: ignore[arg-type]


def _is_e24(value: float) -> bool:
    mantissa = value / 10 ** np.floor(np.log10(value))
    return any(abs(mantissa - m) < 1e-9 for m in E24_MANTISSAS)


def test_grid_search_for_16_touchpoints_is_the_best_feasible_cell() -> None:
    limits = params().limits
    grid = single_wire_grid(16, 2.0e6, params().constants, limits)
    assert grid is not None
    best = np.array([grid.r1_ohm] + [grid.r_ohm] * 15)
    response = touch_response("single", best, params().constants)
    assert np.all(response.initial_v <= 0.9 * 2.5)
    assert minimum_gap_s(response.delay_s) == pytest.approx(grid.min_gap_s)
    # Every other cell, evaluated on its own: none is feasible with a larger minimum gap.
    for r1 in grid.r1_grid_ohm:
        for r in grid.r_grid_ohm:
            cell = touch_response("single", np.array([r1] + [r] * 15), params().constants)
            if np.all(cell.initial_v <= 0.9 * 2.5):
                assert minimum_gap_s(cell.delay_s) <= grid.min_gap_s + 1e-15
    assert grid.r1_grid_ohm[0] == 200e3 and grid.r1_grid_ohm[-1] == pytest.approx(10e6)
    assert np.diff(grid.r_grid_ohm) == pytest.approx(50e3)


@pytest.mark.parametrize("wiring", ["single", "double"])
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_per_conduit_design_is_never_worse_than_equal_resistances(wiring: str,
                                                                   seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 10))
    maxima = list(rng.uniform(0.8e6, 3e6, size=n - 1))
    design = design_circuit(_request(wiring, maxima), params())
    paper, per_conduit = design.candidates
    assert per_conduit.worst_shift_f >= paper.worst_shift_f
    assert design.tolerated_shift_pf == pytest.approx(
        max(paper.worst_shift_f, per_conduit.worst_shift_f) * 1e12)
    for conduit, maximum in zip([c for c in design.conduits if c.kind == "resistor"], maxima,
                                strict=True):
        assert conduit.target_ohm <= maximum * (1 + 1e-9)


def test_per_conduit_design_is_strictly_better_for_nine_single_wire_touchpoints() -> None:
    design = design_circuit(_request("single", [1.5e6] * 8), params())
    paper, per_conduit = design.candidates
    assert design.method == "per-conduit"
    assert per_conduit.worst_shift_f > 2 * paper.worst_shift_f
    assert per_conduit.min_gap_s >= 5e-6 * (1 - 1e-9)
    assert max(per_conduit.initial_v) <= 0.9 * 2.5


@pytest.mark.parametrize("wiring", ["single", "double"])
def test_the_chosen_design_keeps_every_constraint(wiring: str) -> None:
    request = _request(wiring, [2.0e6, 1.2e6, 1.8e6, 2.5e6, 1.1e6])
    design = design_circuit(request, params())
    assert _is_e24(design.external_resistor_ohm)
    chain = np.array([design.external_resistor_ohm]
                     + [c.target_ohm for c in design.conduits if c.kind == "resistor"])
    response = touch_response(wiring, chain, params().constants, 2e3, 2e3 if wiring == "double"
                              else 0.0)
    delays = response.delay_s
    assert [t.delay_us for t in design.touchpoints] == pytest.approx(delays * 1e6)
    if wiring == "single":
        assert np.all(response.initial_v <= 0.9 * 2.5)
        assert minimum_gap_s(delays) >= 5e-6 * (1 - 1e-9)
    else:
        assert np.all(np.diff(np.concatenate([[0], delays])) >= 5e-6 * (1 - 1e-9))
        for conduit in design.conduits:
            if conduit.kind == "resistor":
                assert conduit.min_ohm <= conduit.target_ohm
    assert design.min_gap_cycles == pytest.approx(design.min_gap_us * 48)
    assert design.touchpoints[0].delay_cycles == pytest.approx(delays[0] * 48e6)


def test_same_seed_same_design() -> None:
    request = _request("single", [1.5e6, 2.1e6, 1.7e6, 1.9e6])
    assert design_circuit(request, params(), seed=5) == design_circuit(request, params(), seed=5)


def test_a_conduit_too_short_for_its_resistance_is_named() -> None:
    with pytest.raises(DesignError) as caught:
        design_circuit(_request("double", [500e3, 30e3, 400e3]), params())
    problems = caught.value.problems
    assert any("conduit tp2 → tp3 can hold at most 30 kΩ but needs 72" in p for p in problems)
    assert "longer conduits" in problems[-1] and "a higher-resistivity filament" in problems[-1]


def test_single_wire_with_weak_conduits_names_them_and_suggests_double_wire() -> None:
    with pytest.raises(DesignError) as caught:
        design_circuit(_request("single", [60e3, 2e6, 2e6]), params())
    problems = caught.value.problems
    assert any(p.startswith("conduit tp1 → tp2 can hold at most 60 kΩ but needs 1") for p in
               problems)
    assert "double-wire (needs only 72" in problems[-1]


def test_too_many_single_wire_touchpoints_for_the_resistor_range() -> None:
    with pytest.raises(DesignError, match="no external resistor from 200 kΩ to 10 MΩ gives 80 "
                                          "touchpoints"):
        design_circuit(_request("single", [50e6] * 79), params(), optimise=False)


def test_single_wire_unequal_conduits_rescue_a_design_the_paper_cannot_make() -> None:
    # Equal conduits at the weakest one's 110 kΩ give no 5 µs gap; unequal ones, each within
    # its own capacity, do (keypad_4's first routing held about this much).
    maxima = [112e3, 125e3, 110e3]
    with pytest.raises(DesignError, match="can hold at most 110 kΩ but needs 1"):
        design_circuit(_request("single", maxima), params(), optimise=False)
    design = design_circuit(_request("single", maxima), params())
    assert design.method == "per-conduit" and len(design.candidates) == 1
    targets = [c.target_ohm for c in design.conduits if c.kind == "resistor"]
    assert all(t <= m * (1 + 1e-9) for t, m in zip(targets, maxima, strict=True))
    assert _is_e24(design.external_resistor_ohm)
    response = touch_response("single", np.array([design.external_resistor_ohm, *targets]),
                              params().constants, 2e3)
    assert np.all(response.initial_v <= 0.9 * 2.5)
    assert minimum_gap_s(response.delay_s) >= 5e-6 * (1 - 1e-9)


@pytest.mark.parametrize("gap_us", [5.0, 400.0])
def test_double_wire_minimum_is_the_smallest_equal_r_that_gives_the_gap(gap_us: float) -> None:
    from tpslice.electrical.search import minimum_double_wire_r

    def smallest_gap_s(r: float) -> float:
        delays = touch_response("double", np.full(4, r), params().constants).delay_s
        return float(np.min(np.diff(np.concatenate([[0.0], delays]))))

    r = minimum_double_wire_r(4, params().constants, gap_us * 1e-6)
    # 400 µs needs megaohms per conduit, where the 100 MΩ receive pin already bends the
    # delays: the answer is still the first r that gives the gap.
    assert smallest_gap_s(r) >= gap_us * 1e-6 * (1 - 1e-9)
    assert smallest_gap_s(r * (1 - 1e-6)) < gap_us * 1e-6
    assert r == pytest.approx(gap_us * 1e-6 / (100e-12 * np.log(2)), rel=0.1)


def test_a_double_wire_gap_no_resistance_gives_is_named() -> None:
    from tpslice.electrical.search import minimum_double_wire_r

    strict = dataclasses.replace(params(), limits=dataclasses.replace(params().limits,
                                                                   min_gap_s=40e-3))
    assert minimum_double_wire_r(4, strict.constants, 40e-3) == np.inf
    with pytest.raises(DesignError, match=r"no conduit resistance gives 4 double-wire "
                                          r"touchpoints a 40000 µs gap.*fewer touchpoints"):
        design_circuit(_request("double", [1e9, 1e9, 1e9]), strict)


@pytest.mark.parametrize(("settings", "message"), [
    ({"design.r1_min_ohm": 1e9}, "design.r1_min_ohm 1e+09 (--set) is above design.r1_max_ohm "
                                 "1e+07 (default): no external resistor is between them"),
    ({"design.r1_max_ohm": 1e3}, "design.r1_min_ohm 200000 (default) is above "
                                 "design.r1_max_ohm 1000 (--set)"),
    ({"electrical.threshold_v": 5.0}, "electrical.threshold_v 5 (--set) is not below "
                                      "electrical.supply_v 5 (default): the pin never reads"),
])
def test_board_settings_that_contradict_each_other_are_named(settings: dict[str, float],
                                                             message: str) -> None:
    shipped = board()
    changed = dataclasses.replace(
        shipped, values={**shipped.values, **settings},
        sources={**{key: "default" for key in shipped.values}, **dict.fromkeys(settings,
                                                                                 "--set")})
    with pytest.raises(InputError) as failure:
        DesignParams.from_board(changed)
    assert str(failure.value).startswith(f"board profile 'arduino-uno-r4': {message}")


def test_touchpoints_that_never_trigger_have_no_gap_between_them() -> None:
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # inf − inf must not warn on the user's terminal
        gaps = minimum_gap_s(np.array([[np.inf, np.inf, 1e-5], [2e-5, 1e-5, 4e-5]]))
    assert gaps.tolist() == [0.0, 1e-5]
