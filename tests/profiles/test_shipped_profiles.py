"""The shipped printer profile states each J1S fact once: only what differs from the schema."""

from __future__ import annotations

import tomllib
from pathlib import Path

from tpslice.profiles.loader import builtin_dir
from tpslice.profiles.schema import PRINTER_KEYS


def _flat(table: dict, prefix: str = "") -> dict:
    flat = {}
    for name, value in table.items():
        if isinstance(value, dict):
            flat |= _flat(value, f"{prefix}{name}.")
        else:
            flat[prefix + name] = value
    return flat


def test_the_printer_profile_restates_no_schema_default() -> None:
    defaults = {key.name: key.default for key in PRINTER_KEYS}
    for path in sorted(Path(builtin_dir("printer")).glob("*.toml")):
        values = _flat(tomllib.loads(path.read_text(encoding="utf-8")))
        restated = sorted(k for k, v in values.items() if k in defaults and defaults[k] == v)
        assert not restated, f"{path.name} restates schema defaults: {restated}"
