"""Fuzz profile TOML: files given to ``profile validate``, values given to ``profile set``, text
saved from ``profile edit`` and ``inherits`` chains and loops among the user's files."""

from __future__ import annotations

import shlex
import sys
from pathlib import Path
from typing import Any

import pytest
import tomli_w
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.fuzz.cases import check_cli, examples
from tests.groups import fuzz_group
from tpslice.profiles.schema import SCHEMAS

pytestmark = [pytest.mark.fuzz, pytest.mark.xdist_group(fuzz_group(__name__))]

_KEYS = sorted({key for schema in SCHEMAS.values() for key in schema})
_NAMES = ["snapmaker-j1s", "pla", "protopasta-cdp", "arduino-uno-r4", "mine", "p0", "p1", ""]
_toml_scalars = st.one_of(st.booleans(), st.integers(-10 ** 6, 10 ** 6),
                          st.integers(-2 ** 63, 2 ** 63 - 1),
                          st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=20))
_toml_values = st.one_of(_toml_scalars, st.lists(_toml_scalars, max_size=3))


def _nest(flat: dict[str, Any]) -> dict[str, Any]:
    document: dict[str, Any] = {}
    for dotted, value in flat.items():
        *tables, leaf = dotted.split(".")
        node = document
        for table in tables:
            child = node.setdefault(table, {})
            if not isinstance(child, dict):
                break
            node = child
        else:
            node[leaf] = value
    return document


_documents = st.builds(
    _nest, st.dictionaries(st.one_of(st.sampled_from([*_KEYS, "kind", "name", "inherits"]),
                                     st.text(min_size=1, max_size=12)),
                           st.one_of(_toml_values, st.sampled_from([*_NAMES, "printer"])),
                           max_size=6))
_texts = st.one_of(_documents.map(tomli_w.dumps), st.text(max_size=200),
                   st.sampled_from(["[speed\n", "a = \n", "inherits = 3\n", "[[x]]\n[x]\n"]))


@settings(max_examples=examples(0.5))
@given(_texts, st.sampled_from(["printers", "materials", "boards", "."]))
def test_any_profile_file_validates_or_is_refused_in_lines(
        capsys: pytest.CaptureFixture[str], tmp_path: Path, text: str, folder: str) -> None:
    path = tmp_path / folder / "mine.toml"
    path.parent.mkdir(exist_ok=True)
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    check_cli(capsys, tmp_path, (str(path),), "profile", "validate", str(path))


@settings(max_examples=examples(0.5))
@given(st.sampled_from(_NAMES), st.one_of(st.sampled_from(_KEYS), st.text(max_size=20)),
       st.one_of(st.sampled_from(["1", "-1", "nan", "inf", "1e999", "true", "[1, 2]", "x",
                                  '"quoted"', ""]), st.text(max_size=20)))
def test_any_profile_set_is_stored_or_refused_in_lines(
        capsys: pytest.CaptureFixture[str], isolated_config: Path, name: str, key: str,
        value: str) -> None:
    # "--": a value such as "-x" is the value, not an option (as a user would have to write).
    status, _ = check_cli(capsys, isolated_config, (name, key, "profile"), "profile", "set",
                          "--", name, key, value)
    if status == 0:  # what was stored loads again
        assert check_cli(capsys, isolated_config, (name,), "profile", "show", name)[0] == 0
    check_cli(capsys, isolated_config, (name,), "profile", "reset", name, watch=False)


@settings(max_examples=examples(0.5))
@given(st.lists(st.one_of(st.sampled_from(_NAMES), st.none()), min_size=1, max_size=4),
       st.sampled_from(["materials", "printers"]))
def test_any_inherits_chain_or_loop_resolves_or_is_refused(
        capsys: pytest.CaptureFixture[str], isolated_config: Path, parents: list[str | None],
        folder: str) -> None:
    # User profiles p0, p1, …: each inherits the next name drawn (itself, another, a shipped
    # profile of either kind, one that does not exist, or nothing).
    kind = isolated_config / "profiles" / folder
    kind.mkdir(parents=True, exist_ok=True)
    for old in kind.glob("*"):
        old.unlink()
    for index, parent in enumerate(parents):
        (kind / f"p{index}.toml").write_text("" if parent is None
                                             else f"inherits = {parent!r}\n".replace("'", '"'))
    check_cli(capsys, isolated_config, ("p0", "inherit"), "profile", "show", "p0")


@settings(max_examples=examples(0.3))
@given(_texts)
def test_any_edit_is_saved_or_refused_keeping_the_old_file(
        capsys: pytest.CaptureFixture[str], isolated_config: Path, tmp_path: Path,
        monkeypatch: pytest.MonkeyPatch, text: str) -> None:
    edited = tmp_path / "edited.toml"
    edited.write_text(text, encoding="utf-8", errors="surrogatepass")
    # The "editor" copies the fuzzed text over the draft it is given.
    copy = f"import shutil, sys; shutil.copy({str(edited)!r}, sys.argv[1])"
    monkeypatch.setenv("EDITOR", f"{shlex.quote(sys.executable)} -c {shlex.quote(copy)}")
    user = isolated_config / "profiles" / "materials" / "pla.toml"
    before = user.read_bytes() if user.exists() else None
    status, _ = check_cli(capsys, isolated_config, ("pla",), "profile", "edit", "pla",
                          watch=False)
    if status == 2:
        assert (user.read_bytes() if user.exists() else None) == before
