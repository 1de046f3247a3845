"""Fuzz the measurements CSV of ``tpslice calibrate`` and the calibration JSON of
``tpslice sense``."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from tests.fuzz.cases import check_cli, json_values
from tests.groups import fuzz_group

pytestmark = [pytest.mark.fuzz, pytest.mark.xdist_group(fuzz_group(__name__))]

_CELLS = ["horizontal", "vertical", "Horizontal", "diagonal", "40", "80", "120", "0", "-5",
          "nan", "inf", "1e999", "11.2k", "2.2M", "11.2 kΩ", "", "abc", '"40', '"a,b"', "1",
          "1e-300", "9" * 400]
_cell = st.one_of(st.sampled_from(_CELLS), st.text(max_size=8))
_header = st.one_of(st.just("kind,length_mm,sample,ohms"), st.just("ohms,kind,length_mm"),
                    st.text(max_size=30))
_row = st.lists(_cell, min_size=0, max_size=5).map(",".join)
_comment = st.builds(lambda key, value: f"# {key}={value}",
                     st.sampled_from(["trace_width_mm", "trace_height_mm", "via_size_mm",
                                      "material", "x"]), _cell)
_csv = st.builds(lambda header, rows: "\n".join([header, *rows]), _header,
                 st.lists(st.one_of(_row, _comment), max_size=12))


@given(_csv, st.booleans())
def test_any_measurements_csv_fits_or_is_refused_in_lines(
        capsys: pytest.CaptureFixture[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        text: str, write: bool) -> None:
    path = tmp_path / "coupons.csv"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    config = tmp_path / "config"
    monkeypatch.setenv("TPSLICE_CONFIG_DIR", str(config))
    status, out = check_cli(capsys, tmp_path, (str(path),), "calibrate", str(path), "--json",
                            *(["--write"] if write else []))
    if status == 0:
        fits = json.loads(out)
        assert set(fits) <= {"horizontal", "vertical"} and fits
        assert all(math.isfinite(fit["ohm_per_mm"]) for fit in fits.values())
    if status == 0 and write:
        assert (config / "profiles" / "materials" / "protopasta-cdp.toml").is_file()
        assert check_cli(capsys, tmp_path, ("protopasta-cdp",), "profile", "show",
                         "protopasta-cdp")[0] == 0
    for item in (config / "profiles" / "materials").glob("*"):
        os.remove(item)


_class = st.fixed_dictionaries(
    {"name": st.one_of(st.sampled_from(["none", "a", "b"]), json_values),
     "mean_us": st.one_of(st.floats(0, 100), st.sampled_from([10 ** 400, -1.0]), json_values),
     "std_us": st.one_of(st.floats(0, 5), st.sampled_from([float("nan"), -1.0]), json_values),
     "count": st.one_of(st.integers(0, 500), json_values)})
_calibration = st.one_of(
    st.fixed_dictionaries({"version": st.one_of(st.just(2), json_values),
                           "unit_ns": st.one_of(st.just(62.5), json_values),
                           "classes": st.one_of(st.lists(_class, max_size=5), json_values)},
                          optional={"board": json_values, "design": json_values}),
    json_values)


@given(_calibration)
def test_any_sensing_calibration_is_read_or_refused_in_lines(
        capsys: pytest.CaptureFixture[str], tmp_path: Path, document: object) -> None:
    path = tmp_path / "calibration.json"
    path.write_text(json.dumps(document))
    check_cli(capsys, tmp_path, (str(path),), "sense", "snr", "--calibration", str(path),
              "--json")
