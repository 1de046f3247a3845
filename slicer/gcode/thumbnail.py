"""The touchscreen thumbnail: the print seen from above, as a PNG."""

from __future__ import annotations

import io

import numpy as np
from PIL import Image, ImageDraw

_BACKGROUND = (32, 32, 36)
_TOOL_COLOURS = ((236, 236, 226), (255, 140, 0))


def render_thumbnail(segments_mm: np.ndarray, tools: np.ndarray, width_px: int,
                     height_px: int) -> bytes:
    """Draw extrusion segments seen from above.

    Parameters
    ----------
    segments_mm
        (k, 4) array of x0, y0, x1, y1 in mm.
    tools
        (k,) extruder index of each segment (0 drawn light, 1 orange).
    width_px, height_px
        Image size.

    Returns
    -------
    bytes
        PNG file contents (deterministic for the same input).
    """
    image = Image.new("RGB", (width_px, height_px), _BACKGROUND)
    if len(segments_mm):
        draw = ImageDraw.Draw(image)
        xs = segments_mm[:, [0, 2]]
        ys = segments_mm[:, [1, 3]]
        low = np.array([xs.min(), ys.min()])
        span = np.array([xs.max(), ys.max()]) - low
        margin = 0.06 * min(width_px, height_px)
        scale = min((width_px - 2 * margin) / max(span[0], 1e-6),
                    (height_px - 2 * margin) / max(span[1], 1e-6))
        offset = (np.array([width_px, height_px]) - span * scale) / 2
        pixels = np.empty((len(segments_mm), 5), dtype=np.int64)
        pixels[:, 0:4:2] = np.rint(offset[0] + (xs - low[0]) * scale)
        pixels[:, 1:4:2] = np.rint(height_px - offset[1] - (ys - low[1]) * scale)
        pixels[:, 4] = np.asarray(tools) % len(_TOOL_COLOURS)
        # Many layers repeat the same pixels: draw each pixel segment once, at its last (top)
        # occurrence, in print order so that upper layers hide lower ones.
        # (One integer per row: np.unique on rows sorts a structured view, far slower.)
        low_px = pixels.min(axis=0)
        rows = np.ravel_multi_index((pixels - low_px).T, pixels.max(axis=0) - low_px + 1)
        _, last_from_end = np.unique(rows[::-1], return_index=True)
        keep = np.sort(len(pixels) - 1 - last_from_end)
        line_px = max(1, round(0.5 * scale))
        for x0, y0, x1, y1, colour in pixels[keep].tolist():
            draw.line([(x0, y0), (x1, y1)], fill=_TOOL_COLOURS[colour], width=line_px)
    buffer = io.BytesIO()
    image.save(buffer, format="PNG", optimize=True)
    return buffer.getvalue()
