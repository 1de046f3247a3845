"""Read a design report (the ``OUT.json`` that ``tpslice`` writes beside its G-code) for
checking, with one-line errors for what is missing or malformed."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from tpslice.errors import InputError
from tpslice.files import read_json


def read_report(path: Path) -> dict[str, Any]:
    """The report at ``path``, checked for what ``tpslice verify`` uses.

    Raises
    ------
    InputError
        Missing file, not JSON, wrong version, or a missing or malformed field, naming it.
    """
    report = read_json(path, "no such report; give the .json that tpslice wrote beside the "
                       "G-code, or --no-report", "give the report tpslice wrote, or --no-report")
    problems = _problems(report)
    if problems:
        raise InputError(*(f"{path}: {p}" for p in problems))
    return report


def _problems(report: Any) -> list[str]:
    if not isinstance(report, dict):
        return ["not a design report (expected a JSON object)"]
    if report.get("version") != 1:
        return [f"version {report.get('version')!r} is not a design report version this "
                "tpslice reads (1)"]
    problems = []
    if report.get("wiring") not in ("single", "double"):
        problems.append(f"wiring {report.get('wiring')!r} must be 'single' or 'double'")
    transform = np.asarray(report.get("transform", []), dtype=object)
    if transform.shape != (4, 4):
        problems.append("transform must be a 4×4 list of numbers")
    if not isinstance(report.get("external_resistor_ohm"), int | float):
        problems.append("external_resistor_ohm must be a number")
    names = set()
    for key in ("touchpoints", "connections"):
        entries = report.get(key)
        if not isinstance(entries, list) or not entries:
            problems.append(f"{key} must be a non-empty list")
            continue
        for i, entry in enumerate(entries):
            position = entry.get("position_mm") if isinstance(entry, dict) else None
            if (not isinstance(entry, dict) or not isinstance(entry.get("name"), str)
                    or not isinstance(position, list) or len(position) != 3):
                problems.append(f"{key}[{i}] needs a name and a position_mm of 3 numbers")
                continue
            names.add(entry["name"])
    conduits = report.get("conduits")
    if not isinstance(conduits, list) or not conduits:
        problems.append("conduits must be a non-empty list")
        return problems
    for i, conduit in enumerate(conduits):
        if not isinstance(conduit, dict):
            problems.append(f"conduits[{i}] must be an object")
            continue
        for end in ("from", "to"):
            if conduit.get(end) not in names:
                problems.append(f"conduits[{i}].{end} {conduit.get(end)!r} is not a touchpoint "
                                "or connection of the report")
        if conduit.get("kind") not in ("conductor", "resistor"):
            problems.append(f"conduits[{i}].kind {conduit.get('kind')!r} must be 'conductor' "
                            "or 'resistor'")
        target = conduit.get("target_ohm")
        if not isinstance(target, int | float) or target <= 0:
            problems.append(f"conduits[{i}].target_ohm {target!r} must be a positive number")
        line = np.asarray(conduit.get("centreline_mm", []), dtype=object)
        if line.ndim != 2 or line.shape[1:] != (3,) or len(line) < 2:
            problems.append(f"conduits[{i}].centreline_mm must be a list of at least two "
                            "[x, y, z] points")
    return problems
