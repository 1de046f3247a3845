"""Print order within a layer: group by tool, shortest travel within a tool.

Tools print in ascending order on every layer: T0, the body, first, so that the PLA around
the conductive channels stands before T1 lays its beads into them (a bead laid first has no
wall beside it and spreads into the gap). A layer that needs both tools costs a switch to T0
when the previous layer ended with T1; a layer that needs one tool costs none when that tool
is active.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from tpslice.model.toolpath import Toolpath


def tool_sequence(tools: set[int]) -> list[int]:
    """Order in which a layer's tools print: ascending, the body tool (T0) first."""
    return sorted(tools)


def order_by_travel(paths: Sequence[Toolpath], start_xy: np.ndarray | None) -> list[Toolpath]:
    """Greedy nearest-neighbour order; open paths may be reversed, loops re-threaded.

    Parameters
    ----------
    paths
        Toolpaths of one tool on one layer.
    start_xy
        (2,) where the nozzle is before the first of them, or None.

    Returns
    -------
    list of Toolpath
        The same paths, each possibly reversed or rotated, in print order.
    """
    remaining = list(paths)
    if not remaining:
        return []
    position = remaining[0].points_mm[0] if start_xy is None else np.asarray(start_xy)
    starts = np.array([p.points_mm[0] for p in remaining])
    ends = np.array([p.points_mm[-1] for p in remaining])
    alive = np.ones(len(remaining), dtype=bool)
    ordered: list[Toolpath] = []
    for _ in range(len(remaining)):
        d_start = np.where(alive, np.hypot(*(starts - position).T), np.inf)
        d_end = np.where(alive, np.hypot(*(ends - position).T), np.inf)
        i_start, i_end = int(np.argmin(d_start)), int(np.argmin(d_end))
        if d_end[i_end] < d_start[i_start] and not remaining[i_end].closed:
            chosen, path = i_end, remaining[i_end].reversed()
        else:
            chosen, path = i_start, remaining[i_start]
            if path.closed:
                ring = path.points_mm[:-1]
                path = path.starting_at(int(np.argmin(np.hypot(*(ring - position).T))))
        alive[chosen] = False
        ordered.append(path)
        position = path.points_mm[-1]
    return ordered
