"""``profiles/overrides.py``: one setting parser for ``profile set`` and a run's ``--set``."""

from __future__ import annotations

import pytest

from tpslice.errors import InputError, ProfileError
from tpslice.profiles import Profile, load_profile
from tpslice.profiles.defaults import (
    DEFAULT_BOARD,
    DEFAULT_BODY_MATERIAL,
    DEFAULT_PRINTER,
    DEFAULT_TRACE_MATERIAL,
)
from tpslice.profiles.overrides import SettingError, apply_overrides, parse_setting
from tpslice.profiles.store import set_value


@pytest.fixture
def run_profiles() -> tuple[Profile, Profile, Profile, Profile]:
    """The default printer, body material, trace material and board."""
    return (load_profile(DEFAULT_PRINTER, "printer"),
            load_profile(DEFAULT_BODY_MATERIAL, "material"),
            load_profile(DEFAULT_TRACE_MATERIAL, "material"),
            load_profile(DEFAULT_BOARD, "board"))


@pytest.mark.parametrize(("kind", "key", "text", "value"), [
    ("printer", "retraction.length_mm", "1.2", 1.2),
    ("printer", "body.wall_count", "3", 3),
    ("material", "electrical.conductive", "yes", True),
    ("material", "electrical.conductive", "Off", False),
])
def test_a_good_setting_is_parsed_to_the_keys_type(kind: str, key: str, text: str,
                                                   value: object) -> None:
    parsed = parse_setting(kind, key, text)
    assert parsed == value and type(parsed) is type(value)


def test_a_bad_setting_says_whether_the_key_or_the_value_is_wrong() -> None:
    with pytest.raises(SettingError) as unknown:
        parse_setting("printer", "retraction.lenght_mm", "1")
    assert not unknown.value.known
    assert unknown.value.hint == "; did you mean 'retraction.length_mm'?"
    with pytest.raises(SettingError) as out_of_range:
        parse_setting("printer", "retraction.length_mm", "5")
    assert out_of_range.value.known
    assert out_of_range.value.problems == ("5.0 is out of range: allowed 0 to 2 mm",)
    with pytest.raises(SettingError) as not_a_number:
        parse_setting("printer", "retraction.length_mm", "lots")
    assert not_a_number.value.problems == ("must be a number, not 'lots'",)


def test_an_override_applies_to_its_profile_only_and_names_its_source(
        run_profiles: tuple[Profile, ...]) -> None:
    printer, body, trace, board = run_profiles
    changed = apply_overrides(["printer.body.infill_percent=15",
                               " trace-material.trace.layers = 2",
                               "printer.body.infill_percent=25"], *run_profiles)
    assert changed[0]["body.infill_percent"] == 25.0
    assert changed[0].sources["body.infill_percent"] == "--set"
    assert changed[2]["trace.layers"] == 2 and changed[2].sources["trace.layers"] == "--set"
    assert changed[1] is body and changed[3] is board
    # The loaded profiles are not changed.
    assert printer["body.infill_percent"] != 25.0 and trace["trace.layers"] != 2
    assert apply_overrides([], *run_profiles) == run_profiles


def test_bad_overrides_are_refused_together_each_naming_its_setting(
        run_profiles: tuple[Profile, ...]) -> None:
    with pytest.raises(InputError) as refused:
        apply_overrides(["printer.body.infil_percent=5", "board.x",
                         "printer.body.infill_percent=abc",
                         "trace-material.trace.layers=0.5"], *run_profiles)
    assert refused.value.problems == (
        "--set 'printer.body.infil_percent=5': printer profiles have no key "
        "'body.infil_percent'; did you mean 'body.infill_percent'?",
        "--set 'board.x': write PREFIX.KEY=VALUE with PREFIX one of printer, body-material, "
        "trace-material, board, e.g. printer.body.infill_percent=15",
        "--set 'printer.body.infill_percent=abc': body.infill_percent must be a number, "
        "not 'abc'",
        "--set 'trace-material.trace.layers=0.5': trace.layers must be a whole number, "
        "not '0.5'",
    )


def test_profile_set_refuses_the_same_text_with_the_same_reason(
        run_profiles: tuple[Profile, ...]) -> None:
    with pytest.raises(InputError) as by_override:
        apply_overrides(["printer.retraction.length_mm=lots"], *run_profiles)
    with pytest.raises(ProfileError) as by_store:
        set_value(DEFAULT_PRINTER, "retraction.length_mm", "lots")
    reason = "retraction.length_mm must be a number, not 'lots'"
    assert by_override.value.problems[0].endswith(": " + reason)
    assert by_store.value.problems == (f"{DEFAULT_PRINTER}: {reason}",)


def test_a_print_needs_both_tools(run_profiles: tuple[Profile, ...]) -> None:
    with pytest.raises(InputError) as failure:
        apply_overrides(["printer.extruder.count=1"], *run_profiles)
    assert str(failure.value) == ("--set 'printer.extruder.count=1': extruder.count 1 is out "
                                  "of range: allowed only 2")


@pytest.mark.parametrize("command", ["{", "M2000 ; park", "", "park"])
def test_a_park_command_must_be_one_gcode_command(run_profiles: tuple[Profile, ...],
                                                  command: str) -> None:
    # '{' was written as it was: 133 lines the printer ignores, and no head parked.
    with pytest.raises(InputError) as failure:
        apply_overrides([f"printer.toolchange.park_command={command}"], *run_profiles)
    assert f"toolchange.park_command {command!r} is not one G-code command" in str(
        failure.value)
    changed = apply_overrides(["printer.toolchange.park_command=M2000 S200"], *run_profiles)
    assert changed[0]["toolchange.park_command"] == "M2000 S200"
