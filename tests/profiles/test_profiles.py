"""Profiles: built-in values, sources, user overrides, inheritance and every kind of bad input."""

from __future__ import annotations

import json
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from tests.conftest import run_cli
from tpslice.errors import ProfileError
from tpslice.profiles import load_profile, load_profile_file
from tpslice.profiles.loader import builtin_dir, user_dir
from tpslice.profiles.schema import MATERIAL_KEYS, PRINTER_KEYS


def test_builtin_profiles_hold_the_j1s_and_material_facts() -> None:
    j1s = load_profile("snapmaker-j1s")
    assert (j1s["bed.min_x_mm"], j1s["bed.max_x_mm"]) == (12.0, 312.0)
    assert (j1s["bed.min_y_mm"], j1s["bed.max_y_mm"], j1s["bed.max_z_mm"]) == (0, 200, 200)
    assert j1s["extruder.nozzle_diameter_mm"] == 0.4
    assert j1s["temperature.standby_c"] == 150
    assert (j1s["retraction.length_mm"], j1s["retraction.speed_mm_s"]) == (0.8, 25)
    assert j1s["retraction.toolchange_length_mm"] == 2.0
    assert j1s["toolchange.park_command"] == "M2000 S200 V250 A6000"
    pla = load_profile("pla")
    assert (pla["temperature.nozzle_c"], pla["temperature.bed_c"]) == (210, 60)
    cdp = load_profile("protopasta-cdp")
    assert cdp["temperature.nozzle_c"] == 220 and cdp["electrical.conductive"]
    assert (cdp["resistivity.xy_ohm_per_mm"], cdp["resistivity.z_ohm_per_mm"]) == (256, 1013)
    assert (cdp["trace.width_mm"], cdp["trace.layers"]) == (0.8, 3)
    assert "starting point" in cdp["calibration.source"]


def test_every_schema_key_is_documented_once() -> None:
    for keys in (PRINTER_KEYS, MATERIAL_KEYS):
        names = [k.name for k in keys]
        assert len(names) == len(set(names))
        for key in keys:
            assert key.help.strip()
            assert key.problems(key.default) == [], key.name


def test_every_module_and_profile_ships_inside_the_wheel(tmp_path: Path) -> None:
    project = Path(__file__).resolve().parents[2]
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
                    "-q", "-w", str(tmp_path), str(project)], check=True)
    (wheel,) = tmp_path.glob("tpslice-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    # The top-level profiles/ folder ships as tpslice.profiles.shipped.
    shipped = sorted((project / "profiles").rglob("*.toml"))
    assert {p.relative_to(project / "profiles").as_posix() for p in shipped} >= {
        "printers/snapmaker-j1s.toml", "materials/pla.toml", "materials/protopasta-cdp.toml",
        "boards/arduino-uno-r4.toml", "boards/arduino-uno-r3.toml"}
    for data in shipped:
        assert "tpslice/profiles/shipped/" + data.relative_to(project / "profiles").as_posix() \
            in names
    # Every module of the source tree is in the wheel (an editable install would hide one).
    for module in (project / "slicer").rglob("*.py"):
        assert "tpslice/" + module.relative_to(project / "slicer").as_posix() in names, module
    assert (builtin_dir("printer") / "snapmaker-j1s.toml").is_file()


def test_show_names_where_each_value_comes_from(capsys: pytest.CaptureFixture[str]) -> None:
    assert run_cli("profile", "set", "pla", "temperature.nozzle_c", "205") == 0
    capsys.readouterr()
    assert run_cli("profile", "show", "pla", "--json") == 0
    shown = json.loads(capsys.readouterr().out)["values"]
    assert shown["temperature.nozzle_c"]["value"] == 205
    assert shown["temperature.nozzle_c"]["source"] == str(user_dir("material") / "pla.toml")
    assert shown["temperature.bed_c"]["source"].endswith("materials/pla.toml")
    assert shown["temperature.bed_c"]["unit"] == "°C"
    assert "trace.width_mm" not in shown  # conductive-only keys are hidden for PLA
    assert run_cli("profile", "show", "protopasta-cdp") == 0
    text = capsys.readouterr().out
    assert "resistivity.xy_ohm_per_mm = 256 Ω/mm" in text


def test_set_is_validated_and_stored_in_the_user_copy_only() -> None:
    builtin = (builtin_dir("printer") / "snapmaker-j1s.toml").read_text()
    assert run_cli("profile", "set", "snapmaker-j1s", "retraction.length_mm", "1.2") == 0
    assert load_profile("snapmaker-j1s")["retraction.length_mm"] == 1.2
    assert (builtin_dir("printer") / "snapmaker-j1s.toml").read_text() == builtin
    user = user_dir("printer") / "snapmaker-j1s.toml"
    assert "length_mm = 1.2" in user.read_text()
    assert run_cli("profile", "reset", "snapmaker-j1s") == 0
    assert not user.exists()
    assert load_profile("snapmaker-j1s")["retraction.length_mm"] == 0.8


@pytest.mark.parametrize(("args", "message"), [
    (["snapmaker-j1s", "retraction.lenght_mm", "1"],
     "unknown key 'retraction.lenght_mm'; did you mean 'retraction.length_mm'?"),
    (["snapmaker-j1s", "retraction.length_mm", "5"],
     "retraction.length_mm 5.0 is out of range: allowed 0 to 2 mm"),
    (["snapmaker-j1s", "retraction.length_mm", "lots"],
     "retraction.length_mm must be a number, not 'lots'"),
    (["snapmaker-j1s", "body.wall_count", "2.5"], "body.wall_count must be a whole number"),
    (["protopasta-cdp", "electrical.conductive", "maybe"], "must be true or false"),
    (["snapmakr-j1s", "retraction.length_mm", "1"],
     "there is no profile named 'snapmakr-j1s'; did you mean 'snapmaker-j1s'?"),
    (["snapmaker-j1s", "gcode.end", "M104 S{nozzle}"], "uses unknown placeholder {nozzle}"),
])
def test_bad_set_is_refused_with_a_clear_line_and_status_2(
        args: list[str], message: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert run_cli("profile", "set", *args) == 2
    err = capsys.readouterr().err
    assert message in err
    assert len(err.strip().splitlines()) == 1
    assert not (user_dir("printer") / "snapmaker-j1s.toml").exists()


def _write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def test_validate_reports_unknown_keys_and_ranges_together(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = _write(tmp_path / "printers" / "mine.toml",
                 'inherits = "snapmaker-j1s"\n[retraction]\nlenght_mm = 1\n'
                 '[bed]\nmax_z_mm = 5000\n')
    assert run_cli("profile", "validate", str(bad)) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2
    assert f"{bad}: unknown key 'retraction.lenght_mm'; did you mean 'retraction.length_mm'?" \
        in err[0]
    assert "bed.max_z_mm 5000 is out of range: allowed 1 to 1000 mm" in err[1]


def test_validate_reports_broken_toml_with_its_line(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    broken = _write(tmp_path / "materials" / "broken.toml", 'name = "x"\n[speed\nmax_mm_s = 3\n')
    assert run_cli("profile", "validate", str(broken)) == 2
    err = capsys.readouterr().err
    assert f"{broken}: broken TOML:" in err and "line 2" in err
    assert len(err.strip().splitlines()) == 1


def test_validate_accepts_a_good_file_and_resolves_its_base(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    good = _write(tmp_path / "fast.toml",
                  'kind = "printer"\ninherits = "snapmaker-j1s"\n[speed]\ntravel_mm_s = 200\n')
    assert run_cli("profile", "validate", str(good)) == 0
    assert "valid printer profile (1 keys set)" in capsys.readouterr().out
    profile = load_profile_file(good)
    assert profile["speed.travel_mm_s"] == 200 and profile["bed.max_x_mm"] == 312


def test_validate_needs_to_know_the_kind(tmp_path: Path) -> None:
    loose = _write(tmp_path / "loose.toml", 'name = "x"\n')
    with pytest.raises(ProfileError, match='kind = "material" or kind = "board"'):
        load_profile_file(loose)


def test_user_profiles_inherit_and_cycles_are_refused() -> None:
    _write(user_dir("material") / "cdp-hot.toml",
           'inherits = "protopasta-cdp"\n[temperature]\nnozzle_c = 230\n')
    hot = load_profile("cdp-hot")
    assert hot["temperature.nozzle_c"] == 230 and hot["resistivity.z_ohm_per_mm"] == 1013
    _write(user_dir("material") / "a.toml", 'inherits = "b"\n')
    _write(user_dir("material") / "b.toml", 'inherits = "a"\n')
    with pytest.raises(ProfileError, match="inherits itself"):
        load_profile("a")


def test_list_shows_builtin_and_user_profiles(capsys: pytest.CaptureFixture[str]) -> None:
    _write(user_dir("material") / "mine.toml", 'inherits = "pla"\n')
    assert run_cli("profile", "set", "pla", "fan.percent", "50") == 0
    capsys.readouterr()
    assert run_cli("profile", "list", "--json") == 0
    rows = {r["name"]: r for r in json.loads(capsys.readouterr().out)}
    assert rows["snapmaker-j1s"]["kind"] == "printer"
    assert rows["protopasta-cdp"]["source"] == "built-in"
    assert rows["pla"]["source"] == "built-in + your changes"
    assert rows["mine"]["source"] == "yours"


def _editor(tmp_path: Path, text: str) -> str:
    script = tmp_path / "editor.py"
    script.write_text("import sys\nopen(sys.argv[1], 'w').write(" + repr(text) + ")\n")
    return f"{sys.executable} {script}"


def test_edit_saves_a_valid_edit(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("VISUAL", raising=False)
    monkeypatch.setenv("EDITOR", _editor(tmp_path, "[temperature]\nbed_c = 65\n"))
    assert run_cli("profile", "edit", "pla") == 0
    assert load_profile("pla")["temperature.bed_c"] == 65


def test_an_invalid_edit_is_reported_and_the_previous_file_kept(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    assert run_cli("profile", "set", "pla", "temperature.bed_c", "55") == 0
    user = user_dir("material") / "pla.toml"
    before = user.read_text()
    monkeypatch.delenv("VISUAL", raising=False)
    monkeypatch.setenv("EDITOR", _editor(tmp_path, "[temperature]\nbed_c = 500\n"))
    capsys.readouterr()
    assert run_cli("profile", "edit", "pla") == 2
    err = capsys.readouterr().err
    assert "temperature.bed_c 500 is out of range: allowed 0 to 120 °C" in err
    assert "the edit was not saved" in err
    assert user.read_text() == before
    assert user.with_suffix(".toml.rejected").read_text() == "[temperature]\nbed_c = 500\n"
    assert load_profile("pla")["temperature.bed_c"] == 55


def test_a_new_users_edit_starts_from_the_current_values(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    copy = tmp_path / "seen.toml"
    script = tmp_path / "peek.py"
    script.write_text(f"import shutil, sys\nshutil.copy(sys.argv[1], {str(copy)!r})\n")
    monkeypatch.delenv("VISUAL", raising=False)
    monkeypatch.setenv("EDITOR", f"{sys.executable} {script}")
    assert run_cli("profile", "edit", "protopasta-cdp") == 0
    seen = copy.read_text()
    assert "# resistivity.xy_ohm_per_mm = 256.0" in seen
    assert load_profile("protopasta-cdp")["resistivity.xy_ohm_per_mm"] == 256


def test_a_config_directory_that_cannot_be_made_is_one_line(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    # Was an OSError traceback from mkdir.
    blocker = tmp_path / "config"
    blocker.write_text("a file where the config folder should be")
    monkeypatch.setenv("TPSLICE_CONFIG_DIR", str(blocker))
    assert run_cli("profile", "set", "pla", "temperature.nozzle_c", "205") == 2
    err = capsys.readouterr().err
    assert err.startswith(f"tpslice: error: {blocker / 'profiles' / 'materials'}: cannot be "
                          "created (")
    assert err.count("\n") == 1
