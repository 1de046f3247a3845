"""The design preview: three orthographic views of the model, its conduits and points (PNG).

Matplotlib is an optional extra (``pip install 'tpslice[plot]'``).
"""

from __future__ import annotations

import io

import numpy as np
import trimesh

from tpslice.errors import InputError
from tpslice.routing.template import CircuitTemplate

_VIEWS = (("top (X–Y)", (0, 1), [0, 0, 1]), ("front (X–Z)", (0, 2), [0, 1, 0]),
          ("side (Y–Z)", (1, 2), [1, 0, 0]))
_COLOURS = {"conductor": "tab:orange", "resistor": "tab:blue"}


def preview_png(template: CircuitTemplate) -> bytes:
    """Render the template; deterministic for the same template."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise InputError("--preview needs matplotlib; install it with "
                         "pip install 'tpslice[plot]'") from None
    figure, axes = plt.subplots(1, 3, figsize=(15, 5), layout="constrained")
    mesh = template.model.mesh
    for ax, (title, (i, j), normal) in zip(axes, _VIEWS, strict=True):
        outline = trimesh.path.polygons.projected(mesh, normal=normal, ignore_sign=True)
        if outline is not None:
            for polygon in getattr(outline, "geoms", [outline]):
                xy = _view_coordinates(np.asarray(polygon.exterior.coords), mesh, normal, i, j)
                ax.fill(xy[:, 0], xy[:, 1], color="0.9", edgecolor="0.5", linewidth=0.8)
        for conduit in template.conduits:
            line = conduit.centreline_mm
            ax.plot(line[:, i], line[:, j], color=_COLOURS[conduit.kind], linewidth=2)
        for order, point in enumerate(template.touchpoints, 1):
            ax.plot(point.position_mm[i], point.position_mm[j], "o", color="tab:green")
            ax.annotate(f"{order} {point.name}", (point.position_mm[i], point.position_mm[j]),
                        textcoords="offset points", xytext=(4, 4), fontsize=8)
        for point in template.connections:
            ax.plot(point.position_mm[i], point.position_mm[j], "s", color="tab:red")
            ax.annotate(point.name, (point.position_mm[i], point.position_mm[j]),
                        textcoords="offset points", xytext=(4, -10), fontsize=8,
                        color="tab:red")
        ax.set_title(title)
        ax.set_aspect("equal")
        ax.set_xlabel("XYZ"[i] + " (mm)")
        ax.set_ylabel("XYZ"[j] + " (mm)")
    handles = [plt.Line2D([], [], color=c, linewidth=2, label=k) for k, c in _COLOURS.items()]
    axes[0].legend(handles=handles, loc="upper right", fontsize=8)
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=100, metadata={"Software": None})
    plt.close(figure)
    return buffer.getvalue()


def _view_coordinates(polygon_2d: np.ndarray, mesh: trimesh.Trimesh, normal: list[int],
                      i: int, j: int) -> np.ndarray:
    """trimesh projects onto a plane with its own 2D frame: map the outline back to the two
    printer axes the view shows."""
    to_3d = trimesh.geometry.plane_transform(origin=[0, 0, 0], normal=normal)
    back = np.linalg.inv(to_3d)
    points = np.column_stack([polygon_2d, np.zeros(len(polygon_2d))])
    world = trimesh.transform_points(points, back)
    return world[:, [i, j]]
