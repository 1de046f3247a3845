"""Models of several bodies: touching parts join, cavities stay hollow, loose parts are refused."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh

from tests import shipped
from tpslice.errors import InputError
from tpslice.io.mesh import load_model


def _plate_and_key(tmp_path: Path, lift_mm: float) -> Path:
    plate = trimesh.creation.box((40, 40, 10))
    key = trimesh.creation.box((10, 10, 3))
    key.apply_translation((5, 5, 5 + 1.5 + lift_mm))
    path = tmp_path / "pad.stl"
    trimesh.util.concatenate([plate, key]).export(path)
    return path


def test_a_key_resting_on_the_plate_joins_it(tmp_path: Path) -> None:
    model = load_model(_plate_and_key(tmp_path, 0.0), shipped.printer())
    assert model.bodies == 2
    assert model.mesh.is_volume
    assert model.mesh.volume == pytest.approx(40 * 40 * 10 + 10 * 10 * 3, rel=1e-6)
    assert model.mesh.extents[2] == pytest.approx(13.0)


def test_a_floating_key_is_named_with_its_box_and_gap(tmp_path: Path) -> None:
    path = _plate_and_key(tmp_path, 0.6)
    with pytest.raises(InputError) as caught:
        load_model(path, shipped.printer())
    message = str(caught.value)
    assert message.startswith(f"{path}: a part at x, y, z = 0.0…10.0 × 0.0…10.0 × 5.6…8.6 mm "
                              "touches nothing: it is 0.60 mm from the nearest other body")
    assert "--allow-loose" in message and "\n" not in message


def test_allow_loose_keeps_the_floating_key_where_it_is(tmp_path: Path) -> None:
    model = load_model(_plate_and_key(tmp_path, 0.6), shipped.printer(), allow_loose=True)
    assert model.mesh.volume == pytest.approx(40 * 40 * 10 + 10 * 10 * 3, rel=1e-6)
    assert model.mesh.extents[2] == pytest.approx(13.6)
    assert len(model.mesh.split(only_watertight=False)) == 2


def test_a_hollow_part_keeps_its_cavity(tmp_path: Path) -> None:
    outer = trimesh.creation.box((40, 40, 20))
    cavity = trimesh.creation.box((20, 20, 10))
    cavity.invert()
    path = tmp_path / "hollow.stl"
    trimesh.util.concatenate([outer, cavity]).export(path)
    model = load_model(path, shipped.printer())
    assert model.mesh.volume == pytest.approx(40 * 40 * 20 - 20 * 20 * 10, rel=1e-6)
    centre = model.mesh.bounds.mean(axis=0)
    assert not model.mesh.contains([centre])[0]
    assert model.mesh.contains([centre + np.array([15.0, 0.0, 0.0])])[0]


def test_an_inside_out_body_outside_every_other_is_refused(tmp_path: Path) -> None:
    plate = trimesh.creation.box((40, 40, 10))
    stray = trimesh.creation.box((5, 5, 5))
    stray.apply_translation((50, 0, 0))
    stray.invert()
    path = tmp_path / "stray.stl"
    trimesh.util.concatenate([plate, stray]).export(path)
    with pytest.raises(InputError, match=r"stray\.stl: the body at x, y, z = 47\.5…52\.5 × "
                                         r"-2\.5…2\.5 × -2\.5…2\.5 mm is wound inside out"):
        load_model(path, shipped.printer())
