"""When each head is hot: standby while parked, preheat ahead of its switch, off when done.

The writer records, in file order, each time a head is switched away from (``off``) or to
(``on``), with the estimated time and the line index. `schedule_heads` decides from those
what each idle spell costs: a short one keeps the head at print temperature (nothing to send;
the wait at its switch is only the settle time), a long one drops it to standby right after
the switch and sets it back to print temperature ``preheat_s`` ahead of its next switch, and
the last one switches it off. It returns the commands to insert and the heat wait at every
switch, for the print-time estimate. Pure: no G-code is written here.
"""

from __future__ import annotations

import bisect
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from tpslice.gcode import format as fmt


@dataclass(frozen=True)
class HeadEvent:
    """A switch seen from one head.

    Attributes
    ----------
    kind
        ``"off"``: the head was switched away from; ``"on"``: switched to (its heat wait
        follows).
    tool
        The head.
    time_s
        Estimated time of the switch without any heat wait, s.
    line_index
        ``off``: where a temperature command for the parked head goes; ``on``: where the
        switch to it starts (a preheat goes no later).
    """

    kind: str
    tool: int
    time_s: float
    line_index: int


@dataclass(frozen=True)
class HeadSettings:
    """What the schedule needs of the profiles (°C, s, °C/s)."""

    print_temp_c: Mapping[int, float]
    standby_c: float
    standby_after_s: float
    preheat_s: float
    heat_rate_c_s: float
    cool_rate_c_s: float
    tolerance_c: float
    settle_s: float


@dataclass(frozen=True)
class HeadSchedule:
    """Commands to insert (line index → lines before it) and the heat waits, in switch order.

    Attributes
    ----------
    inserts
        Line index → commands written just before that line.
    waits_s
        Estimated wait of every ``on`` event, s.
    """

    inserts: dict[int, list[str]]
    waits_s: tuple[float, ...]


def schedule_heads(events: Sequence[HeadEvent], checkpoints: Sequence[tuple[float, int]],
                   settings: HeadSettings) -> HeadSchedule:
    """Standby, preheat and switch-off commands, and the heat waits.

    Parameters
    ----------
    events
        Every switch from each head's side, in file order (at one switch, the old head's
        ``off`` before the new head's ``on``).
    checkpoints
        (estimated time s, line index) at the start of every path, ascending; a preheat goes
        before the last path that starts no later than its time.
    settings
        Temperatures and rates.
    """
    inserts: dict[int, list[str]] = {}
    waits: list[float] = []
    times = [t for t, _ in checkpoints]
    # Each switch's wait delays everything after it: idle spells count in real time.
    shift = 0.0
    parked: dict[int, tuple[float, bool]] = {}   # tool → (real time parked, in standby)
    for index, event in enumerate(events):
        if event.kind == "on":
            since, standby = parked.pop(event.tool, (None, False))
            idle = None if since is None else event.time_s + shift - since
            waits.append(_wait_s(idle if standby else None, settings.print_temp_c[event.tool],
                                 settings))
            shift += waits[-1]
            continue
        following = next((e for e in events[index + 1:]
                          if e.tool == event.tool and e.kind == "on"), None)
        here = inserts.setdefault(event.line_index, [])
        preheat_line = None
        if following is None:
            here.append(f"M104 T{event.tool} S0 ; no more work for this head")
        elif following.time_s - event.time_s > settings.standby_after_s:
            # Before the last path that starts early enough (a path is not split); when
            # that is not after the switch away, the head stays hot.
            k = bisect.bisect_right(times, following.time_s - settings.preheat_s) - 1
            if k >= 0 and event.line_index < checkpoints[k][1] <= following.line_index:
                preheat_line = checkpoints[k][1]
        if preheat_line is not None:
            here.append(f"M104 T{event.tool} S{fmt.number(settings.standby_c)} "
                        "; standby while parked")
            temp = fmt.number(settings.print_temp_c[event.tool])
            inserts.setdefault(preheat_line, []).append(
                f"M104 T{event.tool} S{temp} ; preheat for its next switch")
        parked[event.tool] = (event.time_s + shift, preheat_line is not None)
        if not here:
            del inserts[event.line_index]
    return HeadSchedule(inserts, tuple(waits))


def _wait_s(standby_s: float | None, target: float, settings: HeadSettings) -> float:
    """The heat wait (M109 with tolerance C and settle W) of a head switched to after
    ``standby_s`` parked in standby (None: it stayed hot)."""
    # M109 W: the settle timer starts W/5 ahead when the head is already in the band.
    settled = 1.2 * settings.settle_s
    if standby_s is None:
        return settled
    cooling = max(standby_s - settings.preheat_s, 0.0)
    lowest = max(settings.standby_c, target - settings.cool_rate_c_s * cooling)
    reached = min(target, lowest + settings.heat_rate_c_s * min(settings.preheat_s, standby_s))
    short = target - settings.tolerance_c - reached
    return settled if short <= 0 else short / settings.heat_rate_c_s + settings.settle_s
