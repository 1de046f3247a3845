"""Read a coupon measurements CSV (``kind,length_mm,sample,ohms``, then tpslice's columns).

Lines starting with ``#`` are comments; a comment of ``key=value`` words (as ``tpslice coupon``
writes) records the material and geometry. Resistances may carry a unit: ``11200``, ``11.2k``,
``11.2 kΩ``, ``1.1M``. A serpentine row also carries what ``tpslice coupon`` predicted for it:
``predicted_ohm`` and the lengths its resistance grows with, ``xy_mm`` (times ρ_xy), ``z_mm``
(times ρ_z) and ``corner_mm`` (what its bends take off). Every bad row is reported with its
line number before anything is fitted.
"""

from __future__ import annotations

import csv
import difflib
import math
import re
from dataclasses import dataclass
from pathlib import Path

from tpslice.errors import CalibrationError

KINDS = ("horizontal", "vertical", "serpentine")
_REQUIRED = ("kind", "length_mm", "ohms")
#: Largest resistance a measurement may be, Ω (a coupon reading more is open).
MAX_OHMS = 1e10
#: What a serpentine row needs besides the required columns (``tpslice coupon`` writes them).
TERM_COLUMNS = ("xy_mm", "z_mm", "corner_mm")
_OHMS = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*([kKmM]?)\s*"
                   r"(?:ohms?|Ω)?\s*$")
_MULTIPLIERS = {"": 1.0, "k": 1e3, "K": 1e3, "M": 1e6, "m": 1e6}


@dataclass(frozen=True)
class Measurement:
    """One measured coupon.

    Attributes
    ----------
    kind
        ``horizontal``, ``vertical`` or ``serpentine``.
    length_mm
        Trace length between the pads, mm.
    sample
        Copy number ("" when the CSV has no sample column).
    ohms
        Measured resistance, Ω.
    line_no
        1-based line of the CSV.
    label
        The coupon's label ("" when the CSV has no label column).
    serpentine_mm
        A serpentine's (xy_mm, z_mm, corner_mm); None for straight coupons.
    """

    kind: str
    length_mm: float
    sample: str
    ohms: float
    line_no: int
    label: str = ""
    serpentine_mm: tuple[float, float, float] | None = None

    @property
    def terms_mm(self) -> tuple[float, float, float]:
        """What R grows with: (times ρ_xy, times ρ_z, bends' saving), mm."""
        if self.serpentine_mm is not None:
            return self.serpentine_mm
        return (self.length_mm, 0.0, 0.0) if self.kind == "horizontal" else \
            (0.0, self.length_mm, 0.0)


@dataclass(frozen=True)
class MeasurementFile:
    """A parsed CSV: its rows and the ``key=value`` metadata of its comments."""

    rows: tuple[Measurement, ...]
    metadata: dict[str, str]


def read_measurements(path: Path) -> MeasurementFile:
    """Parse and validate a measurements CSV.

    Raises
    ------
    CalibrationError
        Unreadable file, missing columns, unknown kinds, non-numeric, negative or empty
        values, each naming the CSV line.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except OSError as err:
        raise CalibrationError(f"{path}: cannot read the measurements ({err.strerror})") from None
    except UnicodeDecodeError:
        raise CalibrationError(f"{path}: is not UTF-8 text; save the CSV as UTF-8") from None
    metadata: dict[str, str] = {}
    data_lines: list[tuple[int, str]] = []
    for number, line in enumerate(text.splitlines(), 1):
        if line.lstrip().startswith("#"):
            metadata.update(_comment_metadata(path, number, line))
        elif line.strip():
            data_lines.append((number, line))
    if not data_lines:
        raise CalibrationError(f"{path}: has no header line; the first line must be "
                               "kind,length_mm,sample,ohms")
    header_no, header_line = data_lines[0]
    header = [h.strip().lower() for h in next(csv.reader([header_line]))]
    missing = [c for c in _REQUIRED if c not in header]
    if missing:
        raise CalibrationError(f"{path} line {header_no}: the header lacks column "
                               f"{missing[0]!r}; it must read kind,length_mm,sample,ohms")
    problems: list[str] = []
    rows: list[Measurement] = []
    for number, line in data_lines[1:]:
        # One record per line: a quote left open must not swallow the lines after it.
        cells = next(csv.reader([line]))
        where = f"{path} line {number}"
        if len(cells) != len(header):
            problems.append(f"{where}: has {len(cells)} fields, the header has {len(header)}; "
                            "write kind,length_mm,sample,ohms")
            continue
        record = {name: cell.strip() for name, cell in zip(header, cells, strict=True)}
        row_problems: list[str] = []
        kind = record["kind"].lower()
        if kind not in KINDS:
            close = difflib.get_close_matches(kind, KINDS, n=1, cutoff=0.4)
            hint = (f"did you mean {close[0]!r}?" if close
                    else "use horizontal, vertical or serpentine")
            row_problems.append(f"{where}: unknown kind {record['kind']!r}; {hint}")
        length = _number(record["length_mm"])
        if length is None:
            row_problems.append(f"{where}: length_mm {record['length_mm']!r} is not a number; "
                                "write the trace length in mm")
        elif length <= 0:
            row_problems.append(f"{where}: length_mm {record['length_mm']} must be positive")
        ohms = _measured_ohms(where, record["ohms"], row_problems)
        terms = _serpentine_terms(record, where, row_problems) if kind == "serpentine" else None
        problems += row_problems
        if not row_problems:
            assert length is not None and ohms is not None
            rows.append(Measurement(kind, length, record.get("sample", ""), ohms, number,
                                    record.get("label", ""), terms))
    if problems:
        raise CalibrationError(*problems)
    if not rows:
        raise CalibrationError(f"{path}: has no measurement rows; fill in the ohms column")
    return MeasurementFile(tuple(rows), metadata)


def _serpentine_terms(record: dict[str, str], where: str, problems: list[str]
                      ) -> tuple[float, float, float] | None:
    """A serpentine row's (xy_mm, z_mm, corner_mm), each problem appended to ``problems``."""
    values = []
    for column in TERM_COLUMNS:
        text = record.get(column)
        value = None if text is None else _number(text)
        if text is None or value is None or value < 0 or (column == "xy_mm" and value == 0):
            shown = "missing" if text is None else repr(text)
            problems.append(f"{where}: a serpentine row needs the {column} that tpslice coupon "
                            f"wrote (found {shown}); copy the row from the CSV it wrote")
            return None
        values.append(value)
    return values[0], values[1], values[2]


def _comment_metadata(path: Path, number: int, line: str) -> dict[str, str]:
    """The ``key=value`` pairs of a comment line; a ``*_mm`` value must be a positive length."""
    found = dict(re.findall(r"([A-Za-z_]+)=(\S+)", line))
    for key, value in found.items():
        length = _number(value) if key.endswith("_mm") else 1.0
        if length is None or length <= 0:
            raise CalibrationError(f"{path} line {number}: {key} {value!r} is not a positive "
                                   "number of mm; correct or delete that comment")
    return found


def _number(text: str) -> float | None:
    try:
        value = float(text)
    except ValueError:
        return None
    return value if math.isfinite(value) else None


def _measured_ohms(where: str, text: str, problems: list[str]) -> float | None:
    """The ohms column of one row, or None with the problem added to ``problems``."""
    ohms = _ohms(text)
    if text == "":
        problems.append(f"{where}: ohms is empty; fill in the measured resistance or delete "
                        "the row")
    elif ohms is None:
        problems.append(f"{where}: ohms {text!r} is not a resistance; write a number of ohms "
                        "such as 11200 or 11.2k")
    elif ohms <= 0:
        problems.append(f"{where}: ohms {text} must be positive; re-measure that coupon")
    elif ohms > MAX_OHMS:
        problems.append(f"{where}: ohms {text} is past any multimeter's range ({MAX_OHMS:g} "
                        "Ω); an open coupon is left out, not written down: re-measure it or "
                        "delete its row")
    else:
        return ohms
    return None


def parse_ohms(text: str) -> float | None:
    """A resistance written as ``11200``, ``11.2k``, ``11.2 kΩ`` or ``1.1M``; None if not."""
    return _ohms(text)


def _ohms(text: str) -> float | None:
    match = _OHMS.match(text)
    if not match:
        return None
    value = float(match.group(1)) * _MULTIPLIERS[match.group(2)]
    return value if math.isfinite(value) else None
