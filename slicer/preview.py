"""The design preview: three orthographic views of the model, its conduits and points (PNG).

Each conduit has its own colour in every view, and a legend says what it is (a resistor's
value when the design is known, and the external resistor). Labels never overlap: each is
put at the first of a ring of places round its point, farther out step by step, where it
meets no label already placed, with a leader line when it stands off.
Matplotlib is an optional extra (``pip install 'tpslice[plot]'``).
"""

from __future__ import annotations

import io
from typing import Any

import numpy as np
import trimesh

from tpslice.errors import InputError
from tpslice.routing.template import CircuitTemplate

_VIEWS = (("top (X–Y)", (0, 1), [0, 0, 1]), ("front (X–Z)", (0, 2), [0, 1, 0]),
          ("side (Y–Z)", (1, 2), [1, 0, 0]))
#: Directions a label may stand off its point in, tried in order, then farther out.
_DIRECTIONS = [(1, 1), (1, -1), (-1, 1), (-1, -1), (1, 0), (-1, 0), (0, 1), (0, -1)]
#: Distance of the first ring and of each one after it, points.
_RING_PT = 6.0
_RINGS = 12

Box = tuple[float, float, float, float]


def preview_png(template: CircuitTemplate, report: dict[str, Any] | None = None) -> bytes:
    """Render the template (with the design's values when ``report`` is given);
    deterministic for the same inputs."""
    plt = _pyplot()
    figure, _ = preview_figure(template, report)
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=100, metadata={"Software": None})
    plt.close(figure)
    return buffer.getvalue()


def preview_figure(template: CircuitTemplate, report: dict[str, Any] | None = None
                   ) -> tuple[Any, list[list[Box]]]:
    """The preview's figure and, per view, its labels' boxes in display pixels."""
    plt = _pyplot()
    figure, axes = plt.subplots(1, 3, figsize=(15, 5), layout="constrained")
    mesh = template.model.mesh
    colours = plt.get_cmap("tab10")
    names = _conduit_names(template, report)
    for ax, (title, (i, j), normal) in zip(axes, _VIEWS, strict=True):
        outline = trimesh.path.polygons.projected(mesh, normal=normal, ignore_sign=True)
        if outline is not None:
            for polygon in getattr(outline, "geoms", [outline]):
                xy = _view_coordinates(np.asarray(polygon.exterior.coords), mesh, normal, i, j)
                ax.fill(xy[:, 0], xy[:, 1], color="0.9", edgecolor="0.5", linewidth=0.8)
        for k, conduit in enumerate(template.conduits):
            line = conduit.centreline_mm
            ax.plot(line[:, i], line[:, j], color=colours(k % 10), linewidth=2,
                    linestyle="-" if conduit.kind == "resistor" else ":", label=names[k])
        for point in template.touchpoints:
            ax.plot(point.position_mm[i], point.position_mm[j], "o", color="tab:green")
        for point in template.connections:
            ax.plot(point.position_mm[i], point.position_mm[j], "s", color="tab:red")
        ax.set_title(title)
        ax.set_aspect("equal")
        ax.set_xlabel("XYZ"[i] + " (mm)")
        ax.set_ylabel("XYZ"[j] + " (mm)")
    legend = axes[0].legend(fontsize=7, loc="upper left", bbox_to_anchor=(0.0, -0.12),
                            ncol=2, title=_legend_title(report), title_fontsize=8)
    legend.set_in_layout(True)
    figure.canvas.draw()   # the layout is fixed: labels go where the points now are
    boxes = [_place_labels(figure, ax, template, i, j)
             for ax, (_, (i, j), _) in zip(axes, _VIEWS, strict=True)]
    return figure, boxes


def _pyplot() -> Any:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise InputError("--preview needs matplotlib; install it with "
                         "pip install 'tpslice[plot]'") from None
    return plt


def _conduit_names(template: CircuitTemplate, report: dict[str, Any] | None) -> list[str]:
    """Each conduit's legend entry: its ends, its kind and, when known, its value."""
    from tpslice.electrical.e24 import format_ohm

    entries = report["conduits"] if report else [None] * len(template.conduits)
    names = []
    for conduit, entry in zip(template.conduits, entries, strict=True):
        name = f"{conduit.from_name} → {conduit.to_name}: {conduit.kind}"
        if entry is not None and conduit.kind == "resistor":
            ohm = entry.get("planned_ohm") or entry["target_ohm"]
            name += f" {format_ohm(ohm)}"
        names.append(name)
    return names


def _legend_title(report: dict[str, Any] | None) -> str:
    if not report:
        return "conduits"
    from tpslice.electrical.e24 import format_ohm

    return (f"conduits (external resistor {format_ohm(report['external_resistor_ohm'])}, "
            f"{report['wiring']}-wire)")


def _place_labels(figure: Any, ax: Any, template: CircuitTemplate, i: int, j: int
                  ) -> list[Box]:
    """Label every point of one view where no label of it lies yet; their boxes."""
    renderer = figure.canvas.get_renderer()
    # The view's title is in the way too.
    title = ax.title.get_window_extent(renderer)
    placed: list[Box] = [(title.x0, title.y0, title.x1, title.y1)]
    labels = [(f"{order} {p.name}", p.position_mm, "black")
              for order, p in enumerate(template.touchpoints, 1)]
    labels += [(p.name, p.position_mm, "tab:red") for p in template.connections]
    scale = figure.dpi / 72.0
    for text, position, colour in labels:
        anchor = ax.transData.transform((position[i], position[j]))
        label = ax.annotate(text, (position[i], position[j]), textcoords="offset points",
                            xytext=(0, 0), fontsize=8, color=colour, ha="left", va="bottom")
        size = label.get_window_extent(renderer)
        w, h = size.width, size.height
        for ring in range(1, _RINGS + 1):
            found = None
            for dx, dy in _DIRECTIONS:
                off = np.array([dx, dy]) * _RING_PT * ring * scale
                x0 = anchor[0] + off[0] - (w if dx < 0 else 0 if dx > 0 else w / 2)
                y0 = anchor[1] + off[1] - (h if dy < 0 else 0 if dy > 0 else h / 2)
                box = (x0, y0, x0 + w, y0 + h)
                if not any(_overlap(box, other) for other in placed):
                    found = box
                    break
            if found is not None:
                break
        box = found or box
        label.xyann = ((box[0] - anchor[0]) / scale, (box[1] - anchor[1]) / scale)
        if ring > 1:
            ax.annotate("", (position[i], position[j]), textcoords="offset points",
                        xytext=((box[0] + box[2]) / 2 / scale - anchor[0] / scale,
                                (box[1] + box[3]) / 2 / scale - anchor[1] / scale),
                        arrowprops={"arrowstyle": "-", "color": "0.4", "linewidth": 0.6})
        extent = label.get_window_extent(renderer)
        placed.append((extent.x0, extent.y0, extent.x1, extent.y1))
    return placed[1:]


def _overlap(a: Box, b: Box) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def _view_coordinates(polygon_2d: np.ndarray, mesh: trimesh.Trimesh, normal: list[int],
                      i: int, j: int) -> np.ndarray:
    """trimesh projects onto a plane with its own 2D frame: map the outline back to the two
    printer axes the view shows."""
    to_3d = trimesh.geometry.plane_transform(origin=[0, 0, 0], normal=normal)
    back = np.linalg.inv(to_3d)
    points = np.column_stack([polygon_2d, np.zeros(len(polygon_2d))])
    world = trimesh.transform_points(points, back)
    return world[:, [i, j]]
