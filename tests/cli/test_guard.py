"""A bug in tpslice reaches the user as one sentence naming the command and the step."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.conftest import SMALL_COUPONS, run_cli
from tpslice.cli import EXIT_INTERNAL_ERROR


def _broken_planner(*args: object) -> None:
    raise RuntimeError("planner exploded\nbadly")


def test_an_unexpected_exception_is_one_line_with_the_step(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setattr("tpslice.calibration.coupon_files.plan_coupons", _broken_planner)
    out = tmp_path / "c.gcode"
    assert run_cli("-q", "coupon", "-o", str(out), *SMALL_COUPONS) == EXIT_INTERNAL_ERROR == 70
    assert capsys.readouterr().err == (
        "tpslice: internal error in 'coupon' while planning coupons: RuntimeError: planner "
        "exploded badly; please report it to the tpslice maintainers with the command you "
        "ran\n")
    assert list(tmp_path.iterdir()) == []


def test_verbose_prints_the_traceback_before_the_line(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setattr("tpslice.calibration.coupon_files.plan_coupons", _broken_planner)
    assert run_cli("-v", "coupon", "-o", str(tmp_path / "c.gcode"), *SMALL_COUPONS) == 70
    err = capsys.readouterr().err.strip().splitlines()
    assert "Traceback (most recent call last):" in err
    assert err.index("Traceback (most recent call last):") < err.index("RuntimeError: planner "
                                                                        "exploded")
    assert err[-1].startswith("tpslice: internal error in 'coupon' while planning coupons: "
                              "RuntimeError: planner exploded badly; please report it")


def test_outside_any_step_the_command_with_its_action_is_named(
        monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    def broken(*args: object) -> int:
        raise KeyError("kind")

    monkeypatch.setattr("tpslice.cli.commands.profile._profile_list", broken)
    assert run_cli("profile", "list") == 70
    assert capsys.readouterr().err == (
        "tpslice: internal error in 'profile list' while running 'profile list': KeyError: "
        "'kind'; please report it to the tpslice maintainers with the command you ran\n")


def test_a_step_that_failed_earlier_and_was_handled_is_not_blamed(
        monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    from tpslice.progress import Progress

    def handled_then_broken(args: object, progress: Progress) -> int:
        try:
            with progress.step("trying something"):
                raise ValueError("handled")
        except ValueError:
            pass
        raise RuntimeError("later")

    monkeypatch.setattr("tpslice.cli.commands.profile._profile_list", handled_then_broken)
    assert run_cli("-q", "profile", "list") == 70
    assert "while running 'profile list': RuntimeError: later;" in capsys.readouterr().err
