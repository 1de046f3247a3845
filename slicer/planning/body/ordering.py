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
    # Rows of the paths not yet printed (in their order, so ties go as they would over all
    # of them): their starts, then their ends. Printed rows are dropped now and then.
    rows = np.arange(len(remaining))
    ends = np.array([p.points_mm[0] for p in remaining] + [p.points_mm[-1] for p in remaining])
    alive = np.ones(len(rows), dtype=bool)
    ordered: list[Toolpath] = []
    for _ in range(len(remaining)):
        count = len(rows)
        distance = np.hypot(ends[:, 0] - position[0], ends[:, 1] - position[1])
        distance[np.concatenate([~alive, ~alive])] = np.inf
        i_start, i_end = int(np.argmin(distance[:count])), int(np.argmin(distance[count:]))
        if distance[count + i_end] < distance[i_start] and not remaining[rows[i_end]].closed:
            chosen, path = i_end, remaining[rows[i_end]].reversed()
        else:
            chosen, path = i_start, remaining[rows[i_start]]
            if path.closed:
                ring = path.points_mm[:-1]
                path = path.starting_at(int(np.argmin(np.hypot(*(ring - position).T))))
        alive[chosen] = False
        ordered.append(path)
        position = path.points_mm[-1]
        if 2 * alive.sum() < count and count > 16:
            rows, ends = rows[alive], ends[np.concatenate([alive, alive])]
            alive = np.ones(len(rows), dtype=bool)
    return ordered
