"""The coupon G-code, parsed back: temperatures, bed limits, trace geometry, header, lengths."""

from __future__ import annotations

import base64
import io
import itertools
import json
import re
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
import shapely
from PIL import Image
from pygcode.words import text2words

from tests.conftest import SMALL_COUPONS, run_cli
from tests.parse import parse_gcode
from tpslice.gcode.reader import ParsedGcode
from tpslice.profiles import load_profile

PRINT_TEMP_C = {0: 210.0, 1: 220.0}
LAYER_MM = 0.24


def test_every_command_parses_with_pygcode(small_coupons: tuple[Path, ParsedGcode]) -> None:
    _, parsed = small_coupons
    assert parsed.commands
    for number, command in parsed.commands:
        words = list(text2words(command))
        assert words, f"line {number} {command!r} has no words"


def test_no_command_reaches_96_characters(default_coupons: tuple[Path, ParsedGcode]) -> None:
    path, _ = default_coupons
    for number, line in enumerate(path.read_text().splitlines(), 1):
        command = line.split(";", 1)[0].rstrip()
        assert len(command) < 96, f"line {number}: {command}"


def test_each_tool_waits_for_print_temperature_before_extruding_and_after_every_switch(
        default_coupons: tuple[Path, ParsedGcode]) -> None:
    _, parsed = default_coupons
    extrusions = parsed.extrusions
    # Per extrusion: the M109 target waited for since the tool was last selected.
    for tool, temp in PRINT_TEMP_C.items():
        waited = extrusions.wait_temp_c[extrusions.tool == tool]
        assert len(waited) > 0
        assert np.all(waited >= temp), f"T{tool} extrudes before M109 S{temp:g}"
    # And the same from the events: every T select is followed by an M109 for that tool
    # before the next extrusion line.
    first_extrusion_after = np.sort(extrusions.line_no)
    selects = [e for e in parsed.events if e.code == "T"]
    assert len(selects) >= 100  # the vertical coupons switch tools every layer
    for select in selects:
        nxt = first_extrusion_after[np.searchsorted(first_extrusion_after, select.line_no)]
        waits = [e for e in parsed.events if e.code == "M109" and e.tool == select.tool
                 and select.line_no < e.line_no < nxt]
        assert waits and waits[-1].value >= PRINT_TEMP_C[select.tool], select


def test_a_parked_head_is_hot_again_before_its_switch_and_off_when_done(
        default_coupons: tuple[Path, ParsedGcode]) -> None:
    _, parsed = default_coupons
    events = parsed.events
    selects = [i for i, e in enumerate(events) if e.code == "T"]
    for a, b in itertools.pairwise(selects):
        old = events[a].tool
        back = next((k for k in selects if k > a and events[k].tool == old), None)
        if events[b].tool == old:
            continue
        # Between the switch away from it and its next selection, the head's last target is
        # its print temperature (kept hot, or standby and preheated); after its last
        # selection it is switched off.
        until = back if back is not None else len(events)
        targets = [e.value for e in events[a + 1:until] if e.code == "M104" and e.tool == old]
        if back is None:
            assert targets and targets[-1] == 0.0
        elif targets:
            assert targets[-1] == PRINT_TEMP_C[old]
            assert all(t in (150.0, PRINT_TEMP_C[old]) for t in targets)


def test_every_extrusion_is_inside_the_printable_area(
        default_coupons: tuple[Path, ParsedGcode]) -> None:
    _, parsed = default_coupons
    points = np.vstack([parsed.extrusions.start_mm, parsed.extrusions.end_mm])
    assert points[:, 0].min() >= 12.0 and points[:, 0].max() <= 312.0
    assert points[:, 1].min() >= 0.0 and points[:, 1].max() <= 200.0
    assert parsed.extrusions.z_mm.max() <= 200.0


def test_trace_and_via_beads_are_0_8_mm_wide(default_coupons: tuple[Path, ParsedGcode]) -> None:
    _, parsed = default_coupons
    x = parsed.extrusions
    for feature in ("TRACE", "VIA"):
        beads = x.select((x.feature == feature) & (x.tool == 1))
        assert len(beads) > 0
        assert np.all(np.abs(beads.width_mm - 0.80) <= 0.02), feature
        assert np.allclose(beads.height_mm, LAYER_MM)


def _outside_serpentines(gcode: Path, points_mm: np.ndarray) -> np.ndarray:
    """(n,) which of (n, 2) points lie outside every serpentine coupon's block."""
    summary = json.loads(gcode.with_suffix(".json").read_text())
    outside = np.ones(len(points_mm), bool)
    for coupon in summary["coupons"]:
        if coupon["kind"] == "serpentine":
            low = np.min([p[:2] for p in coupon["pads_mm"]], axis=0) - 2.0
            high = np.max([p[2:] for p in coupon["pads_mm"]], axis=0) + 2.0
            outside &= ~np.all((points_mm >= low) & (points_mm <= high), axis=1)
    return outside


def test_horizontal_traces_have_the_requested_lengths_between_their_pads(
        default_coupons: tuple[Path, ParsedGcode]) -> None:
    gcode, parsed = default_coupons
    x = parsed.extrusions
    straight = _outside_serpentines(gcode, (x.start_mm + x.end_mm) / 2)
    traces = x.select((x.feature == "TRACE") & straight)
    layers = sorted(set(traces.layer.tolist()))
    assert len(layers) == 3  # 3 × 0.24 mm tall
    for layer in layers:
        on_layer = traces.select(traces.layer == layer)
        lengths = sorted(np.round(on_layer.length_mm, 3).tolist())
        assert lengths == pytest.approx(sorted([40, 80, 120, 160] * 3), abs=0.5)
        pads = x.select((x.feature == "CONDUCTOR") & (x.layer == layer))
        pad_points = np.vstack([pads.start_mm, pads.end_mm])
        for end in np.vstack([on_layer.start_mm, on_layer.end_mm]):
            # Each trace end meets a pad: pad beads lie within a bead width of it.
            assert np.hypot(*(pad_points - end).T).min() <= 0.8


def test_vertical_columns_have_the_requested_heights(
        default_coupons: tuple[Path, ParsedGcode]) -> None:
    gcode, parsed = default_coupons
    x = parsed.extrusions
    vias = x.select((x.feature == "VIA") & _outside_serpentines(gcode, (x.start_mm + x.end_mm)
                                                                 / 2))
    centres = np.round((vias.start_mm + vias.end_mm) / 2, 2)
    columns = Counter(map(tuple, centres.tolist()))
    heights = sorted(round(n * LAYER_MM, 3) for n in columns.values())
    assert len(columns) == 12
    for height, requested in zip(heights, sorted([10, 20, 30, 40] * 3), strict=True):
        assert abs(height - requested) <= 0.5
    # Each column is continuous: one via on every layer from its first to its last.
    for centre in columns:
        layers = np.sort(vias.layer[np.all(centres == centre, axis=1)])
        assert np.all(np.diff(layers) == 1)


def test_header_has_every_key_with_a_well_formed_value(
        default_coupons: tuple[Path, ParsedGcode]) -> None:
    path, parsed = default_coupons
    header = parsed.header
    number = r"-?\d+(\.\d+)?"
    expected = {
        "Version": r"1", "Printer": r"Snapmaker J1", "Estimated Print Time": r"\d+",
        "Lines": r"\d+", "Extruder Mode": r"Default", "Bed Temperature": number,
        "Extruder(s) Used": r"2",
    }
    for tool in (0, 1):
        expected |= {f"Extruder {tool} Nozzle Size": number, f"Extruder {tool} Material": r".+",
                     f"Extruder {tool} Print Temperature": number,
                     f"Extruder {tool} Retraction Distance": number,
                     f"Extruder {tool} Switch Retraction Distance": number}
    for bound in ("Min", "Max"):
        for axis in "XYZ":
            expected[f"Work Range - {bound} {axis}"] = number
    for key, pattern in expected.items():
        assert key in header, key
        assert re.fullmatch(pattern, header[key]), (key, header[key])
        if key != "Thumbnail":
            assert ":" not in header[key]
    lines = path.read_text().splitlines()
    assert lines[0] == ";Header Start"
    assert int(header["Lines"]) == len(lines) == parsed.line_count
    assert float(header["Extruder 1 Print Temperature"]) == 220
    assert float(header["Extruder 0 Switch Retraction Distance"]) <= 2
    points = np.vstack([parsed.extrusions.start_mm, parsed.extrusions.end_mm])
    assert float(header["Work Range - Min X"]) == pytest.approx(points[:, 0].min(), abs=1e-3)
    assert float(header["Work Range - Max Y"]) == pytest.approx(points[:, 1].max(), abs=1e-3)
    assert float(header["Work Range - Max Z"]) == pytest.approx(parsed.extrusions.z_mm.max())
    # Hours of printing: 171 tool changes alone take well over an hour.
    assert 3600 < int(header["Estimated Print Time"]) < 24 * 3600
    prefix = "data:image/png;base64,"
    assert header["Thumbnail"].startswith(prefix)
    image = Image.open(io.BytesIO(base64.b64decode(header["Thumbnail"][len(prefix):])))
    assert image.size == (300, 300)
    assert len(image.getcolors(maxcolors=1 << 17)) >= 3  # background and both tools' colours


def test_end_code_follows_its_marker_and_turns_heaters_off(
        default_coupons: tuple[Path, ParsedGcode]) -> None:
    path, _ = default_coupons
    lines = path.read_text().splitlines()
    marker = lines.index(";--- End G-code Begin ---")
    tail = [line.split(";")[0].strip() for line in lines[marker + 1:]]
    assert {"M104 T0 S0", "M104 T1 S0", "M140 S0"} <= set(tail)
    extrusion_lines = [i for i, line in enumerate(lines) if re.match(r"G1 X\S+ Y\S+ E\d", line)]
    assert max(extrusion_lines) < marker


def test_retractions_stay_within_2_mm(default_coupons: tuple[Path, ParsedGcode]) -> None:
    _, parsed = default_coupons
    pulls = [e.value for e in parsed.events if e.code == "E" and e.value < 0]
    assert pulls and min(pulls) >= -2.0


def test_same_inputs_give_byte_identical_files(tmp_path: Path) -> None:
    first, second = tmp_path / "a.gcode", tmp_path / "b.gcode"
    assert run_cli("-q", "coupon", "-o", str(first), *SMALL_COUPONS) == 0
    assert run_cli("-q", "coupon", "-o", str(second), *SMALL_COUPONS) == 0
    assert first.read_bytes() == second.read_bytes()
    assert first.with_suffix(".csv").read_bytes() == second.with_suffix(".csv").read_bytes()


def test_trace_geometry_follows_the_material_profile(tmp_path: Path) -> None:
    assert run_cli("profile", "set", "protopasta-cdp", "trace.layers", "2") == 0
    out = tmp_path / "two.gcode"
    assert run_cli("-q", "coupon", "-o", str(out), *SMALL_COUPONS) == 0
    parsed = parse_gcode(out.read_text())
    traces = parsed.extrusions.select(parsed.extrusions.feature == "TRACE")
    assert len(set(traces.layer.tolist())) == 2
    assert "trace_height_mm=0.48" in out.with_suffix(".csv").read_text()


def test_csv_template_lists_every_coupon(small_coupons: tuple[Path, ParsedGcode]) -> None:
    path, _ = small_coupons
    lines = path.with_suffix(".csv").read_text().splitlines()
    rows = [line for line in lines if not line.startswith("#")]
    assert rows[0] == "kind,length_mm,sample,ohms,label,predicted_ohm,xy_mm,z_mm,corner_mm"
    # Lengths as printed (vertical: whole 0.24 mm layers), ohms to fill in, then the label
    # and the prediction at the profile's 256 Ω/mm and 1013 Ω/mm.
    assert rows[1:] == [
        "horizontal,20,1,,H20-1,5120,20.0000,0.0000,0.0000",
        "horizontal,20,2,,H20-2,5120,20.0000,0.0000,0.0000",
        "horizontal,30,1,,H30-1,7680,30.0000,0.0000,0.0000",
        "horizontal,30,2,,H30-2,7680,30.0000,0.0000,0.0000",
        "vertical,1.92,1,,V2-1,1945,0.0000,1.9200,0.0000",
        "vertical,1.92,2,,V2-2,1945,0.0000,1.9200,0.0000",
        "vertical,2.88,1,,V3-1,2917,0.0000,2.8800,0.0000",
        "vertical,2.88,2,,V3-2,2917,0.0000,2.8800,0.0000"]


def test_writer_uses_the_printer_profile_for_retraction(tmp_path: Path) -> None:
    assert run_cli("profile", "set", "snapmaker-j1s", "retraction.length_mm", "1.5") == 0
    out = tmp_path / "r.gcode"
    assert run_cli("-q", "coupon", "-o", str(out), *SMALL_COUPONS) == 0
    parsed = parse_gcode(out.read_text())
    pulls = {round(-e.value, 5) for e in parsed.events if e.code == "E" and e.value < 0}
    assert 1.5 in pulls and 0.8 not in pulls
    assert load_profile("snapmaker-j1s")["retraction.length_mm"] == 1.5


def _beads(parsed: ParsedGcode, mask: np.ndarray) -> shapely.Geometry:
    """Footprints of the selected extrusions as one shapely geometry (flat bead ends)."""
    x = parsed.extrusions.select(mask)
    lines = shapely.linestrings(np.stack([x.start_mm, x.end_mm], axis=1))
    return shapely.union_all(shapely.buffer(lines, x.width_mm / 2, cap_style="flat"))


def test_pads_are_at_least_6_mm_square_and_the_bottom_pads_stay_uncovered(
        small_coupons: tuple[Path, ParsedGcode], capsys: pytest.CaptureFixture[str]) -> None:
    path, parsed = small_coupons
    assert run_cli("-q", "coupon", "-o", str(path.with_name("again.gcode")), "--json",
                   *SMALL_COUPONS) == 0
    coupons = json.loads(capsys.readouterr().out)["coupons"]
    x = parsed.extrusions
    conductor = _beads(parsed, (x.feature == "CONDUCTOR") & (x.tool == 1))
    for coupon in coupons:
        for pad in coupon["pads_mm"]:
            rect = shapely.box(*pad)
            assert pad[2] - pad[0] >= 6 and pad[3] - pad[1] >= 6
            # The pad is filled solid with conductive beads.
            assert conductor.intersection(rect).area >= 0.97 * rect.area, coupon["label"]
        if coupon["kind"] == "vertical":
            exposed = shapely.box(*coupon["pads_mm"][0])
            pad_top = max(x.z_mm[(x.feature == "CONDUCTOR") & (x.layer <= 7)])
            above = _beads(parsed, x.z_mm > pad_top + 1e-6)
            assert above.intersection(exposed).area == pytest.approx(0.0, abs=1e-9)


def test_body_and_conductive_beads_never_overlap(small_coupons: tuple[Path, ParsedGcode]) -> None:
    _, parsed = small_coupons
    x = parsed.extrusions
    not_tower = x.feature != "PRIME-TOWER"
    for layer in sorted(set(x.layer[x.tool == 1].tolist())):
        on_layer = (x.layer == layer) & not_tower
        body = _beads(parsed, on_layer & (x.tool == 0))
        conductive = _beads(parsed, on_layer & (x.tool == 1))
        assert body.intersection(conductive).area < 1e-3, layer
