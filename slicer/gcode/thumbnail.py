"""The touchscreen thumbnail: the object seen from the front left, above, shaded, as a PNG.

Like the slicers' thumbnails it shows the part itself, zoomed to fill the picture: the
extrusions that can be seen from outside (outer walls, skins, conductive solids) are sampled
every `SAMPLE_MM`, projected isometrically onto a depth buffer at twice the picture's size,
shaded by the surface the buffer describes (its slope lit from the upper left) in each tool's
colour, and averaged down, which smooths the edges. Prime towers and purge lines are left out.
"""

from __future__ import annotations

import io

import numpy as np
from PIL import Image

_BACKGROUND = np.array([32, 32, 36], float)
_TOOL_COLOURS = np.array([(236, 236, 226), (255, 140, 0)], float)
#: Distance between the points each extrusion is sampled at, mm.
SAMPLE_MM = 0.3
#: Drawn at this many times the picture's size, then averaged down.
_SUPERSAMPLE = 2
#: Into the scene from the camera (front left, above), and the screen's right and up.
_VIEW = np.array([1.0, 1.0, -1.0]) / np.sqrt(3.0)
_RIGHT = np.array([1.0, -1.0, 0.0]) / np.sqrt(2.0)
_UP = np.array([1.0, 1.0, 2.0]) / np.sqrt(6.0)
#: Towards the light, in screen coordinates (right, up, towards the camera): from above and a
#: little left, so tops are brightest and the two visible sides differ.
_LIGHT = np.array([-0.3, 0.8, 0.55]) / np.linalg.norm([-0.3, 0.8, 0.55])


def render_thumbnail(segments_mm: np.ndarray, tools: np.ndarray, width_px: int,
                     height_px: int) -> bytes:
    """Draw the object's visible extrusions as a shaded isometric picture.

    Parameters
    ----------
    segments_mm
        (k, 5) x0, y0, x1, y1 and the nozzle height z of each extrusion segment seen from
        outside, mm.
    tools
        (k,) extruder index of each segment (0 drawn light, 1 orange).
    width_px, height_px
        Image size.

    Returns
    -------
    bytes
        PNG file contents (deterministic for the same input).
    """
    w, h = width_px * _SUPERSAMPLE, height_px * _SUPERSAMPLE
    image = np.tile(_BACKGROUND, (h, w, 1))
    if len(segments_mm):
        points, colour = _samples(np.asarray(segments_mm, float), np.asarray(tools))
        screen = np.column_stack([points @ _RIGHT, points @ _UP])
        depth = points @ _VIEW
        # Per column: a reduction down the long axis of an (n, 2) array is many times slower.
        low = np.array([screen[:, 0].min(), screen[:, 1].min()])
        high = np.array([screen[:, 0].max(), screen[:, 1].max()])
        margin = 0.05 * min(w, h)
        scale = min((w - 2 * margin) / max(high[0] - low[0], 1e-6),
                    (h - 2 * margin) / max(high[1] - low[1], 1e-6))
        offset = (np.array([w, h]) - (high - low) * scale) / 2
        col = offset[0] + (screen[:, 0] - low[0]) * scale
        row = h - (offset[1] + (screen[:, 1] - low[1]) * scale)
        nearest, tool = _depth_buffer(col, row, depth, colour, w, h,
                                      max(1, int(np.ceil(0.35 * scale))))
        drawn = np.isfinite(nearest)
        light = _lighting(nearest, drawn, scale)
        image[drawn] = _TOOL_COLOURS[tool[drawn]] * light[drawn, None]
    small = image.reshape(height_px, _SUPERSAMPLE, width_px, _SUPERSAMPLE, 3).mean(axis=(1, 3))
    buffer = io.BytesIO()
    Image.fromarray(np.clip(np.rint(small), 0, 255).astype(np.uint8)).save(
        buffer, format="PNG", optimize=True)
    return buffer.getvalue()


def _samples(segments: np.ndarray, tools: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(n, 3) points every `SAMPLE_MM` along the segments (ends included) and their tools."""
    start, end, z = segments[:, :2], segments[:, 2:4], segments[:, 4]
    count = np.maximum(1, np.ceil(np.hypot(*(end - start).T) / SAMPLE_MM).astype(int)) + 1
    # Each segment's values repeated for its samples (np.repeat: far quicker than indexing).
    t = (np.arange(int(count.sum())) - np.repeat(np.cumsum(count) - count, count)) / np.repeat(
        count - 1, count)
    xy = np.repeat(start, count, axis=0) + t[:, None] * np.repeat(end - start, count, axis=0)
    return (np.column_stack([xy, np.repeat(z, count)]),
            np.repeat(tools, count).astype(int) % len(_TOOL_COLOURS))


def _depth_buffer(col: np.ndarray, row: np.ndarray, depth: np.ndarray, colour: np.ndarray,
                  w: int, h: int, radius: int) -> tuple[np.ndarray, np.ndarray]:
    """(h, w) nearest depth (inf where nothing) and the tool seen there; each point covers
    the pixels within ``radius``."""
    nearest = np.full(h * w, np.inf)
    seen = np.zeros(h * w, int)
    base_c, base_r = np.rint(col).astype(int), np.rint(row).astype(int)
    offsets = [(dr, dc) for dr in range(-radius, radius + 1)
               for dc in range(-radius, radius + 1) if dr * dr + dc * dc <= radius * radius]
    base = base_r * w + base_c
    # The picture's margin usually keeps every point's pixels inside it: then no offset
    # needs its own test.
    everywhere = bool(base_c.min() >= radius and base_c.max() < w - radius
                      and base_r.min() >= radius and base_r.max() < h - radius)

    def covered(dr: int, dc: int) -> tuple[np.ndarray, np.ndarray | slice]:
        if everywhere:
            return base + (dr * w + dc), slice(None)
        c, r = base_c + dc, base_r + dr
        inside = (c >= 0) & (c < w) & (r >= 0) & (r < h)
        return r[inside] * w + c[inside], inside

    for dr, dc in offsets:
        pixel, inside = covered(dr, dc)
        np.minimum.at(nearest, pixel, depth[inside])
    # The tool of the nearest point at each pixel: the points that reach the buffer's depth.
    for dr, dc in offsets:
        pixel, inside = covered(dr, dc)
        front = depth[inside] <= nearest[pixel]
        seen[pixel[front]] = colour[inside][front]
    return nearest.reshape(h, w), seen.reshape(h, w)


def _lighting(nearest: np.ndarray, drawn: np.ndarray, scale: float) -> np.ndarray:
    """(h, w) brightness from the slope of the depth buffer (mm per pixel: ``1 / scale``)."""
    depth = np.where(drawn, nearest, np.nan)
    # Holes and edges: a missing neighbour is taken as level with the pixel.
    right = np.where(np.isnan(np.roll(depth, -1, axis=1)), depth, np.roll(depth, -1, axis=1))
    below = np.where(np.isnan(np.roll(depth, -1, axis=0)), depth, np.roll(depth, -1, axis=0))
    du = np.nan_to_num((right - depth) * scale)     # depth change per mm across the screen
    dv = np.nan_to_num((depth - below) * scale)     # per mm up the screen
    # Depth growing up the screen is a face turned up (a top seen from above): the normal
    # towards the camera is (du, dv, 1).
    normal = np.stack([du, dv, np.ones_like(du)], axis=-1)
    normal /= np.linalg.norm(normal, axis=-1, keepdims=True)
    lit = np.clip(normal @ _LIGHT, 0.0, 1.0)
    return 0.35 + 0.65 * lit
