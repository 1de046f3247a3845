"""The generated 16-key pad (benchmarks/inputs.py) in single wire: it designs, its lattice is
searched coarse to fine, and routing again lengthens every short conduit in one pass, leaving
the others as they were."""

from __future__ import annotations

import importlib.util
import itertools
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree

from tests.shipped import board, printer, trace
from tpslice.electrical.design import DesignError
from tpslice.pipeline import DesignRun, _longer_margin, run_design
from tpslice.planning.resistor.search import ThreadingError
from tpslice.routing.template import _routing_graph, build_template

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def pad(tmp_path_factory: pytest.TempPathFactory) -> DesignRun:
    spec = importlib.util.spec_from_file_location("inputs", ROOT / "benchmarks" / "inputs.py")
    inputs = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(inputs)
    model, points = inputs.pad16(tmp_path_factory.mktemp("pad16"))["single"]
    return run_design(model, points, printer(), trace(), board(), "single")


def test_the_16_key_pad_designs_in_single_wire(pad: DesignRun) -> None:
    template = pad.template
    assert [t.name for t in template.touchpoints] == [f"tp{k}" for k in range(1, 17)]
    kinds = [c.kind for c in template.conduits]
    assert kinds == ["conductor"] + ["resistor"] * 15
    # Every resistor conduit reaches the length asked of it (about three times the 50 mm
    # between neighbouring keys).
    for conduit, asked in zip(template.conduits, template.min_lengths_mm, strict=True):
        assert conduit.length_mm >= asked
    assert min(template.min_lengths_mm[1:]) > 2.5 * 50
    graph = _routing_graph(template.model.grid, printer()["template.keep_out_mm"],
                           printer()["template.conduit_diameter_mm"])
    assert graph.coarse is not None and len(graph.positions_mm) > 1_000_000
    assert pad.design.external_resistor_ohm > 0
    delays = [t["predicted_delay_us"] for t in pad.report["touchpoints"]]
    assert delays == sorted(delays, reverse=True) and delays[-1] > 0
    for first, second in itertools.combinations(template.conduits, 2):
        shared = {first.from_name, first.to_name} & {second.from_name, second.to_name}
        if not shared:
            gap = cKDTree(second.centreline_mm).query(first.centreline_mm)[0].min()
            assert gap >= 5.8 - 1e-6, (first.from_name, second.from_name)


def test_one_reroute_lengthens_every_short_conduit_and_keeps_the_others(pad: DesignRun
                                                                         ) -> None:
    template = pad.template
    resistors = len(template.conduits) - 1
    margin = np.full(resistors, 1.2)
    needed = 100e3
    held = np.full(resistors, 150e3)
    short = [1, 4, 9]
    held[short] = [70e3, 90e3, 95e3]
    longer = _longer_margin(margin, DesignError("no design fits"), list(held), needed,
                            resistors, set())
    assert np.flatnonzero(longer > margin).tolist() == short
    # Routed again once with those lengths: only those conduits change, each as long as
    # asked now; the others are the same arrays.
    lengths = np.array(template.min_lengths_mm[1:]) * longer / margin
    again = build_template(template.model, pad.points, printer(), lengths, earlier=template)
    changed = [k for k in range(resistors)
               if again.conduits[k + 1].centreline_mm is not template.conduits[k + 1]
               .centreline_mm]
    assert changed == short
    for k in short:
        assert again.conduits[k + 1].length_mm >= lengths[k]
    assert again.conduits[0].centreline_mm is template.conduits[0].centreline_mm


def test_a_conduit_no_serpentine_fits_is_routed_again_alone() -> None:
    margin = np.full(5, 1.2)
    error = ThreadingError("conduit c → d: the trace cannot reach touchpoint d's solid", (2,))
    assert _longer_margin(margin, error, [], 1e5, 5, set()).tolist() == pytest.approx(
        [1.2, 1.2, 1.32, 1.2, 1.2])


def test_a_conduit_that_failed_alone_before_has_every_conduit_routed_again() -> None:
    # The others' tubes round its ends stay when it is routed alone (the dome's pad-4 →
    # pad-5 failed four times so): the second failure lengthens them all.
    margin = np.array([1.2, 1.2, 1.32, 1.2, 1.2])
    error = ThreadingError("conduit c → d: the trace cannot reach touchpoint c's solid", (2,))
    assert _longer_margin(margin, error, [], 1e5, 5, {2}).tolist() == pytest.approx(
        (margin * 1.1).tolist())
