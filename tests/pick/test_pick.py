"""``tpslice pick`` in a real browser (headless Chromium), and its server's access rules."""

from __future__ import annotations

import json
import os
import shutil
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.parse
import urllib.request
from pathlib import Path

import numpy as np
import pytest
import trimesh

from tpslice.io.points import load_points_v1

ROOT = Path(__file__).resolve().parents[2]
MODEL = ROOT / "examples" / "keypad-4" / "model.stl"
ARTIFACTS = Path(os.environ.get("TPSLICE_TEST_ARTIFACTS", ROOT / "test-artifacts"))


class Picker:
    """A running ``tpslice pick``."""

    def __init__(self, folder: Path, *extra: str, model: Path = MODEL) -> None:
        self.output = folder / "points.json"
        env = {**os.environ, "TPSLICE_CONFIG_DIR": str(folder / "config")}
        self.process = subprocess.Popen(
            [sys.executable, "-m", "tpslice", "pick", str(model), "-o", str(self.output),
             "--no-browser", "-q", *extra], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
            text=True, env=env, cwd=folder)
        line = self.process.stdout.readline()
        assert line.startswith("tpslice pick: http://127.0.0.1:"), \
            line + self.process.stderr.read()
        self.url = line.split()[2]
        self.base = self.url.split("/?")[0]
        self.port = int(self.base.rsplit(":", 1)[1])

    def stop(self) -> None:
        self.process.terminate()
        self.process.wait(10)


@pytest.fixture
def picker(tmp_path: Path):
    running = Picker(tmp_path)
    yield running
    running.stop()


def _status(url: str, headers: dict[str, str] | None = None) -> int:
    try:
        with urllib.request.urlopen(urllib.request.Request(url, headers=headers or {}),
                                    timeout=10) as reply:
            return reply.status
    except urllib.error.HTTPError as err:
        return err.code


def test_requests_need_the_token_and_the_server_is_on_loopback_only(picker: Picker) -> None:
    token = picker.url.split("token=")[1]
    assert _status(picker.url) == 200
    assert _status(f"{picker.base}/api/model?token={token}") == 200
    for path in ("/", "/api/model", "/api/points", "/app.js", "/vendor/three.module.js"):
        assert _status(picker.base + path) == 403, path
    assert _status(f"{picker.base}/api/model?token=wrong") == 403
    # A page on another name that resolves here (DNS rebinding) is refused too.
    assert _status(picker.url, {"Host": f"evil.example:{picker.port}"}) == 403
    # Bound to 127.0.0.1 only: another loopback address, and no other interface, answers.
    with pytest.raises(OSError):
        socket.create_connection(("127.0.0.2", picker.port), timeout=2)
    listening = Path("/proc/net/tcp").read_text().splitlines()[1:]
    mine = [row.split()[1] for row in listening if row.split()[1].endswith(f":{picker.port:04X}")
            and row.split()[3] == "0A"]
    assert mine == [f"0100007F:{picker.port:04X}"]


def _browser():
    chrome = shutil.which("chromium") or shutil.which("chromium-browser")
    driver_path = shutil.which("chromedriver")
    if chrome is None or driver_path is None:
        if os.environ.get("CI"):
            pytest.fail("Debian's chromium and chromium-driver are not installed; .ci/run "
                        "installs them")
        pytest.skip("chromium and chromedriver are not installed")
    webdriver = pytest.importorskip("selenium.webdriver")
    _need_three()
    options = webdriver.ChromeOptions()
    options.binary_location = chrome
    for flag in ("--headless=new", "--no-sandbox", "--window-size=1280,900",
                 "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                 "--disable-dev-shm-usage"):
        options.add_argument(flag)
    return webdriver.Chrome(service=webdriver.ChromeService(driver_path), options=options)


def _need_three() -> None:
    """The page needs three.js: from ``npm ci``'s node_modules, else from the CDN."""
    from tpslice.pick import vendor

    if vendor.local_three() is not None:
        return
    host = urllib.parse.urlparse(vendor.CDN).hostname
    try:
        socket.create_connection((host, 443), timeout=5).close()
    except OSError as err:
        reason = (f"three.js is not in node_modules (run 'npm ci') and {host} is unreachable "
                  f"({err})")
        if os.environ.get("CI"):
            pytest.fail(reason)
        pytest.skip(reason)


def _wait(driver, script: str, seconds: float = 30.0):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        value = driver.execute_script(f"return {script}")
        if value:
            return value
        time.sleep(0.05)
    logs = driver.get_log("browser") if hasattr(driver, "get_log") else []
    raise AssertionError(f"timed out waiting for {script}; browser log: {logs}")


def _surface_from_above(x: float, y: float) -> np.ndarray:
    mesh = trimesh.load(MODEL, force="mesh")
    hits, _, _ = mesh.ray.intersects_location([[x, y, 500.0]], [[0.0, 0.0, -1.0]])
    return hits[np.argmax(hits[:, 2])]


def test_points_placed_in_the_browser_are_saved_where_they_were_clicked(
        picker: Picker) -> None:
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys

    targets = {"a": _surface_from_above(-20, -20), "b": _surface_from_above(20, -20),
               "c": _surface_from_above(-20, 20), "wire": _surface_from_above(0, -34)}
    moved_to, extra = _surface_from_above(20, 20), _surface_from_above(0, 0)
    driver = _browser()
    try:
        driver.get(picker.url)
        _wait(driver, "window.tpslice && window.tpslice.ready")
        canvas = driver.find_element(By.CSS_SELECTOR, "#view canvas")
        box = driver.execute_script(
            "const r = arguments[0].getBoundingClientRect(); return [r.left, r.top, r.width,"
            " r.height];", canvas)

        def click_on(target: np.ndarray, shift: bool = False) -> None:
            at = driver.execute_script("return window.tpslice.project(...arguments)",
                                       *map(float, target))
            dx = round(at["x"] - (box[0] + box[2] / 2))
            dy = round(at["y"] - (box[1] + box[3] / 2))
            actions = ActionChains(driver).move_to_element_with_offset(canvas, dx, dy)
            if shift:
                actions = actions.key_down(Keys.SHIFT).click().key_up(Keys.SHIFT)
            else:
                actions = actions.click()
            actions.perform()

        def button(index: int, action: str):
            return driver.find_elements(By.CSS_SELECTOR, "#points li")[index].find_element(
                By.CSS_SELECTOR, f"button[data-action={action}]")

        for count, (key, target) in enumerate(targets.items(), 1):
            click_on(target, shift=key == "wire")
            _wait(driver, f"window.tpslice.points().length === {count} && "
                          "window.tpslice.settled")
        # Move the third touchpoint elsewhere; place one more and delete it again.
        button(2, "move").click()
        click_on(moved_to)
        _wait(driver, "window.tpslice.settled && Math.hypot(window.tpslice.points()[2]"
                      f".position[0] - {moved_to[0]}, window.tpslice.points()[2].position[1]"
                      f" - {moved_to[1]}) < 0.5")
        click_on(extra)
        _wait(driver, "window.tpslice.points().length === 5 && window.tpslice.settled")
        button(4, "delete").click()
        _wait(driver, "window.tpslice.points().length === 4 && window.tpslice.settled")
        names = driver.find_elements(By.CSS_SELECTOR, "#points input.name")
        names[1].clear()
        names[1].send_keys("middle", Keys.ENTER)
        _wait(driver, "window.tpslice.points()[1].name === 'middle' && window.tpslice.settled")
        button(0, "down").click()
        _wait(driver, "window.tpslice.points()[0].name === 'middle' && window.tpslice.settled")
        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        driver.save_screenshot(str(ARTIFACTS / "pick.png"))
        problems = driver.find_element(By.ID, "problems").text
        driver.find_element(By.ID, "save").click()
        _wait(driver, "window.tpslice.saved")
    finally:
        driver.quit()
    assert problems == ""
    saved = load_points_v1(picker.output)
    document = json.loads(picker.output.read_text())
    assert document["version"] == 1 and document["wiring"] == "single"
    assert [p.name for p in saved.touchpoints] == ["middle", "tp1", "tp3"]
    assert [p.name for p in saved.connections] == ["wire1"]
    expected = [targets["b"], targets["a"], moved_to]
    for point, target in zip(saved.touchpoints, expected, strict=True):
        assert np.linalg.norm(np.subtract(point.position_mm, target)) <= 0.5, point
    wire = saved.connections[0]
    assert np.linalg.norm(np.subtract(wire.position_mm, targets["wire"])) <= 0.5
    assert np.allclose(wire.normal, [0, 0, 1], atol=1e-3)
    assert (ARTIFACTS / "pick.png").stat().st_size > 10_000


def test_reopening_loads_the_saved_points_for_editing(tmp_path: Path) -> None:
    points = {"version": 1, "wiring": "single", "order": "given",
              "connections": [{"name": "w", "position": [0, -34, 16], "normal": [0, 0, 1]}],
              "touchpoints": [{"name": "k", "position": [-20, -20, 18]}]}
    (tmp_path / "points.json").write_text(json.dumps(points))
    running = Picker(tmp_path)
    try:
        token = running.url.split("token=")[1]
        with urllib.request.urlopen(f"{running.base}/api/points?token={token}") as reply:
            loaded = json.loads(reply.read())

        def post(path: str, body: dict) -> dict:
            request = urllib.request.Request(f"{running.base}{path}?token={token}",
                                             json.dumps(body).encode(),
                                             {"Content-Type": "application/json"})
            with urllib.request.urlopen(request, timeout=120) as reply:
                return json.loads(reply.read())

        placed = loaded["points"] + [{"kind": "touchpoint", "name": "near",
                                      "position": [-15, -20, 18], "normal": None}]
        flags = post("/api/flags", {"wiring": "single", "points": placed})
        far = {"kind": "touchpoint", "name": "far", "position": [20, 20, 18]}
        checked = post("/api/check", {"wiring": "single",
                                      "points": [*loaded["points"][:2], far]})
    finally:
        running.stop()
    assert any("'k'" in p and "'near'" in p and "apart" in p for p in flags["problems"])
    assert checked["ok"], checked
    assert [(c["from"], c["to"], c["kind"]) for c in checked["conduits"]] == [
        ("w", "k", "conductor"), ("k", "far", "resistor")]
    first = np.asarray(checked["conduits"][1]["points"])
    # In the model file's frame: it starts inside k's sphere (printer coordinates are far off).
    assert np.linalg.norm(first[0] - [-20, -20, 18]) < 9.0
    assert [(p["kind"], p["name"]) for p in loaded["points"]] == [("wiring", "w"),
                                                                  ("touchpoint", "k")]
    assert loaded["points"][1]["position"] == [-20, -20, 18]


def test_three_comes_from_npm_when_installed_else_from_the_cdn_at_the_pinned_version(
        monkeypatch: pytest.MonkeyPatch) -> None:
    from tpslice.pick import vendor

    pinned = json.loads((ROOT / "package.json").read_text())["devDependencies"]["three"]
    assert pinned == vendor.THREE_VERSION
    monkeypatch.setattr(vendor, "local_three", lambda: None)
    local, remote = vendor.vendor_file("/vendor/three.module.js")
    assert local is None
    assert remote == f"https://cdn.jsdelivr.net/npm/three@{pinned}/build/three.module.js"
    _, addon = vendor.vendor_file("/vendor/addons/controls/OrbitControls.js")
    assert addon.endswith(f"three@{pinned}/examples/jsm/controls/OrbitControls.js")
    assert vendor.vendor_file("/vendor/../../etc/passwd.js") == (None, "")
    assert not list(ROOT.glob("slicer/**/three*.js")), "no copy of three.js in the repository"


def test_a_model_in_inches_is_picked_with_scale_and_its_points_are_in_mm(
        tmp_path: Path) -> None:
    inches = trimesh.load(MODEL)
    inches.apply_scale(1 / 25.4)
    model = tmp_path / "inches.stl"
    inches.export(model)
    refused = subprocess.run([sys.executable, "-m", "tpslice", "pick", str(model),
                              "--no-browser", "-q"], capture_output=True, text=True,
                             cwd=tmp_path, timeout=60)
    assert refused.returncode == 2 and "add --scale 25.4" in refused.stderr
    running = Picker(tmp_path, "--scale", "25.4", model=model)
    try:
        token = running.url.split("token=")[1]
        with urllib.request.urlopen(f"{running.base}/api/model?token={token}") as reply:
            shown = json.loads(reply.read())
        points = [{"kind": "wiring", "name": "w", "position": [0, -34, 16],
                   "normal": [0, 0, 1]},
                  {"kind": "touchpoint", "name": "k", "position": [-20, -20, 18]},
                  {"kind": "touchpoint", "name": "far", "position": [20, 20, 18]}]
        request = urllib.request.Request(f"{running.base}/api/check?token={token}",
                                         json.dumps({"wiring": "single",
                                                     "points": points}).encode(),
                                         {"Content-Type": "application/json"})
        with urllib.request.urlopen(request, timeout=120) as reply:
            checked = json.loads(reply.read())
    finally:
        running.stop()
    vertices = np.asarray(shown["vertices"]).reshape(-1, 3)
    assert vertices.max(axis=0) - vertices.min(axis=0) == pytest.approx(
        trimesh.load(MODEL).extents, abs=1e-3)
    assert checked["ok"], checked
    first = np.asarray(checked["conduits"][1]["points"])
    assert np.linalg.norm(first[0] - [-20, -20, 18]) < 9.0
