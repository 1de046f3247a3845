"""The printer-safety checks on a good hand-written file and on copies broken one way each."""

from __future__ import annotations

from tests.parse import parse_gcode
from tests.shipped import printer
from tests.verify.hazard_gcode import good_body, with_header
from tpslice.gcode.j1s import HEADER_KEYS
from tpslice.verify.printer_checks import printer_problems


def _problems(text: str) -> list[str]:
    return printer_problems(parse_gcode(text), printer())


def test_the_good_file_has_no_printer_problem() -> None:
    assert _problems(with_header(good_body())) == []


def test_a_command_as_long_as_the_printers_limit_is_named_by_its_line() -> None:
    limit = printer()["gcode.max_command_chars"]
    body = good_body()
    at = body.index(";LAYER:0")
    # A zero dwell: harmless to every other check.
    body[at:at] = ["G4 P" + "0" * (limit - 5), "G4 P" + "0" * (limit - 4) + " ; comment"]
    text = with_header(body)
    number = text.splitlines().index(body[at + 1]) + 1
    assert _problems(text) == [f"line {number} are {limit} characters or longer without their "
                               "comment (the J1S firmware drops the rest); shorten them"]


def test_a_header_without_a_key_the_touchscreen_reads_is_named() -> None:
    text = with_header(good_body())
    kept = [line for line in text.splitlines() if not line.startswith(";Thumbnail:")]
    assert "Thumbnail" in HEADER_KEYS
    assert any(p.startswith("the header lacks Thumbnail;")
               for p in _problems("\n".join(kept) + "\n"))
