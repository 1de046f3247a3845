"""The 3D design page in headless Chromium: it loads without errors and shows every conduit."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

from tests.conftest import run_cli
from tests.pick.test_pick import _browser, _wait

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
#: Where the page's screenshot is kept (CI keeps the folder as an artifact).
ARTIFACTS = Path(os.environ.get("TPSLICE_ARTIFACTS", Path(__file__).resolve().parents[1]
                                / "build" / "artifacts"))


def test_the_design_page_loads_and_shows_one_tube_per_conduit(tmp_path: Path) -> None:
    page = tmp_path / "keypad-4.html"
    report = tmp_path / "keypad-4.json"
    assert run_cli("-q", str(EXAMPLES / "keypad-4" / "model.stl"),
                   str(EXAMPLES / "keypad-4" / "points.json"), "--design-only", "--report",
                   str(report), "--preview", str(page)) == 0
    conduits = json.loads(report.read_text())["conduits"]
    html = page.read_text()
    assert "one → two: resistor, target" in html
    driver = _browser()
    try:
        driver.get(page.as_uri())
        shown = _wait(driver, "window.tpslicePreview && window.tpslicePreview.ready && "
                              "window.tpslicePreview")
        assert shown["conduits"] == len(conduits)
        errors = [e for e in driver.get_log("browser") if e["level"] == "SEVERE"]
        assert errors == []
        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        shot = ARTIFACTS / "design-page-keypad-4.png"
        assert driver.save_screenshot(str(shot))
        assert shot.stat().st_size > 10_000
    finally:
        driver.quit()
    shutil.copy(page, ARTIFACTS / "design-page-keypad-4.html")


def test_the_page_draws_each_planned_level_and_via_at_its_height() -> None:
    from types import SimpleNamespace

    import numpy as np
    import trimesh

    from tpslice.calibration.serpentines import (
        DEFAULT_SERPENTINES,
        block_shape,
        block_slices,
        thread_block,
    )
    from tpslice.model.trace_geometry import TraceGeometry
    from tpslice.preview_html import preview_html
    from tpslice.profiles import load_profile

    printer, trace_material = load_profile("snapmaker-j1s", "printer"), load_profile(
        "protopasta-cdp")
    geometry = TraceGeometry.from_profiles(printer, trace_material)
    spec = DEFAULT_SERPENTINES[1]                      # short chords on every level
    block = block_shape(spec, (10.0, 10.0), 1.2, printer, "P")
    slices = block_slices([block], round(block.top_z_mm / 0.24), 5, 0.24)
    trace = thread_block(slices, block, spec, geometry)
    a, b = block.ends
    template = SimpleNamespace(
        model=SimpleNamespace(mesh=trimesh.creation.box(bounds=[[0, 0, 0], [30, 60, 10]])),
        touchpoints=[SimpleNamespace(name=p.name, position_mm=p.samples_mm[0]) for p in (a, b)],
        connections=[], conduits=[SimpleNamespace(
            from_name=a.name, to_name=b.name, kind="resistor",
            centreline_mm=block.conduit.samples_mm)])
    page = preview_html(template, None, (trace,))   # type: ignore[arg-type]
    data = json.loads(page.split("const data = ")[1].split(";\n")[0])
    paths = data["conduits"][0]["paths"]
    assert len(paths) == len(trace.levels) + len(trace.vias)
    for level, path in zip(trace.levels, paths, strict=False):
        z = (level.bottom_layer + geometry.layers / 2) * 0.24
        assert np.allclose(np.asarray(path)[:, 2], z)
        assert np.allclose(np.asarray(path)[:, :2], level.points_mm, atol=1e-3)
