"""Raised labels: text as strokes of a seven-segment font, for marking printed parts.

Each character is drawn in a cell ``width × height`` mm; strokes are polylines whose beads
(of the given width) stay inside the cell.
"""

from __future__ import annotations

import numpy as np

#: Segment endpoints in a unit cell (x, y in 0..1): a top, b upper right, c lower right,
#: d bottom, e lower left, f upper left, g middle.
_SEGMENTS = {
    "a": ((0, 1), (1, 1)), "b": ((1, 1), (1, 0.5)), "c": ((1, 0.5), (1, 0)),
    "d": ((1, 0), (0, 0)), "e": ((0, 0), (0, 0.5)), "f": ((0, 0.5), (0, 1)),
    "g": ((0, 0.5), (1, 0.5)),
}
_GLYPHS = {
    "0": "abcdef", "1": "bc", "2": "abged", "3": "abgcd", "4": "fgbc", "5": "afgcd",
    "6": "afgedc", "7": "abc", "8": "abcdefg", "9": "abcdfg", "-": "g",
    "H": "bcefg", "V": "bcdef", "P": "abefg",
}
SUPPORTED = frozenset(_GLYPHS) | {".", " "}


def text_strokes(text: str, origin_xy_mm: tuple[float, float], height_mm: float,
                 stroke_mm: float) -> list[np.ndarray]:
    """Strokes that write ``text`` with its lower-left corner at ``origin_xy_mm``.

    Parameters
    ----------
    text
        Characters from `SUPPORTED` (digits, ``-``, ``.``, ``H``, ``V``, ``P``, space).
    origin_xy_mm
        Lower-left corner of the first character cell, mm.
    height_mm
        Character height, mm (width is 0.6 × height).
    stroke_mm
        Bead width; strokes are inset by half of it so beads stay inside the cells.

    Returns
    -------
    list of (n, 2) arrays
    """
    unknown = sorted(set(text) - SUPPORTED)
    if unknown:
        raise ValueError(f"labels cannot draw {unknown[0]!r}")
    width = 0.6 * height_mm
    inset = stroke_mm / 2
    scale = np.array([width - 2 * inset, height_mm - 2 * inset])
    strokes: list[np.ndarray] = []
    x = origin_xy_mm[0]
    for char in text:
        corner = np.array([x + inset, origin_xy_mm[1] + inset])
        if char == ".":
            dot = corner + np.array([[0.0, 0.0], [stroke_mm, 0.0]])
            strokes.append(dot)
            x += 2 * stroke_mm + inset
            continue
        for name in _GLYPHS.get(char, ""):
            start, end = _SEGMENTS[name]
            strokes.append(corner + np.array([start, end]) * scale)
        x += width + 0.4 * height_mm * 0.6 + stroke_mm
    return strokes


def text_width_mm(text: str, height_mm: float, stroke_mm: float) -> float:
    """Horizontal extent of `text_strokes` for the same arguments, mm."""
    strokes = text_strokes(text, (0.0, 0.0), height_mm, stroke_mm)
    if not strokes:
        return 0.0
    return float(max(s[:, 0].max() for s in strokes)) + stroke_mm / 2
