"""The tpsense firmware: host unit tests (g++ and a mock Arduino API), the Uno R3 build, and
the lines it frames read back by the Python parser."""

from __future__ import annotations

import itertools
import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from tpslice.sensing.protocol import DeviceError, Info, Reading, Timeout, parse_line

ROOT = Path(__file__).resolve().parents[2]
SKETCH = ROOT / "firmware" / "tpsense"
MOCK = Path(__file__).parent / "mock"
ARDUINO_FLAGS = "-DDECIMAL_DIG=__DECIMAL_DIG__"  # Debian's AVR core lacks it


def _need(tool: str) -> str:
    """The tool's path; in CI a missing tool is a failure, elsewhere a skip."""
    path = shutil.which(tool)
    if path is None:
        if os.environ.get("CI"):
            pytest.fail(f"{tool} is not installed; .ci/run installs it")
        pytest.skip(f"{tool} is not installed")
    return path


@pytest.fixture(scope="module")
def host_binary(tmp_path_factory: pytest.TempPathFactory) -> Path:
    compiler = _need("g++")
    out = tmp_path_factory.mktemp("firmware") / "test_tpsense"
    subprocess.run([compiler, "-std=c++17", "-Wall", "-Wextra", "-Werror", f"-I{MOCK}",
                    f"-I{SKETCH}", str(Path(__file__).parent / "test_tpsense.cpp"),
                    str(MOCK / "mock_arduino.cpp"), str(SKETCH / "tpsense_core.cpp"),
                    "-o", str(out), "-lm"], check=True, capture_output=True, text=True)
    return out


def test_the_core_passes_its_host_unit_tests(host_binary: Path) -> None:
    run = subprocess.run([str(host_binary)], capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stdout
    assert "all checks passed" in run.stdout


def test_what_the_firmware_frames_the_host_parser_reads(host_binary: Path) -> None:
    run = subprocess.run([str(host_binary), "frames"], capture_output=True, text=True,
                         timeout=60, check=True)
    messages = [parse_line(line) for line in run.stdout.splitlines()]
    assert all(m is not None for m in messages), run.stdout
    info, first, second, timeout, error = messages
    assert isinstance(info, Info) and info.unit_ns == 62.5 and info.fields["cycles"] == "16"
    assert info.fields["timing"] == "capture" and info.fields["edges"] == "both"
    assert info.fields["receive"] == "8" and info.latency_ticks == 1
    for reading in (first, second):
        assert isinstance(reading, Reading) and reading.cycles == 16
        # The mock's RC constant is 1500 ticks: each edge to half way takes 1500·ln 2 ticks.
        assert info.delay_us(reading) == pytest.approx(1500 * 0.6931 * 0.0625, rel=0.003)
        assert reading.rise_ticks == pytest.approx(reading.fall_ticks, abs=16)
    assert first.board_us == 0 and second.board_us > first.board_us
    assert isinstance(timeout, Timeout) and isinstance(error, DeviceError)
    assert timeout.board_us > second.board_us and error.code == "STUCK_HIGH"
    assert [m.sequence for m in messages] == [0, 1, 2, 3, 4]


def test_delays_a_quarter_microsecond_apart_read_apart(host_binary: Path) -> None:
    """Through a polling loop as costly as the R3's old one (67 cycles), a 4.2 µs step."""
    run = subprocess.run([str(host_binary), "resolution"], capture_output=True, text=True,
                         timeout=60, check=True)
    true_us, read_us = zip(*(map(float, line.split()) for line in run.stdout.splitlines()),
                           strict=True)
    assert true_us[0] == 10.0 and true_us[-1] == 12.0 and len(true_us) == 9
    steps = [b - a for a, b in itertools.pairwise(read_us)]
    assert all(abs(step - 0.25) <= 0.0625 for step in steps), steps
    assert all(abs(r - t) <= 0.0625 + 0.0015 * t for r, t in zip(read_us, true_us,
                                                                 strict=True))


def test_the_protocol_document_examples_are_valid_lines() -> None:
    text = (ROOT / "firmware" / "PROTOCOL.md").read_text()
    examples = re.findall(r"^\$TP,\d.*$", text, flags=re.MULTILINE)
    assert len(examples) >= 3
    assert all(parse_line(line) is not None for line in examples)


def test_the_sketch_builds_for_the_uno_r3_and_fits_its_flash(tmp_path: Path) -> None:
    builder = _need("arduino-builder")
    if not Path("/usr/share/arduino/hardware/arduino/avr").is_dir():
        if os.environ.get("CI"):
            pytest.fail("Debian's arduino-core-avr is not installed; .ci/run installs it")
        pytest.skip("arduino-core-avr is not installed")
    sketch = tmp_path / "tpsense"
    shutil.copytree(SKETCH, sketch)
    build = tmp_path / "build"
    build.mkdir()
    run = subprocess.run(
        [builder, "-compile", "-hardware", "/usr/share/arduino/hardware",
         "-hardware", "/usr/share/arduino-builder", "-tools", "/usr/bin",
         "-fqbn", "arduino:avr:uno", "-build-path", str(build),
         f"-prefs=compiler.cpp.extra_flags={ARDUINO_FLAGS}",
         f"-prefs=compiler.c.extra_flags={ARDUINO_FLAGS}", str(sketch / "tpsense.ino")],
        capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stdout + run.stderr
    used = re.search(r"Sketch uses (\d+) bytes .* Maximum is (\d+) bytes", run.stdout)
    assert used, run.stdout
    assert int(used.group(1)) <= int(used.group(2))
    assert (build / "tpsense.ino.hex").is_file()
