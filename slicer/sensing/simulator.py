"""A simulated tpsense board: readings from a design's predicted delays, with noise, a script
of touches and capacitance drift (the ``sim://`` URL, see `protocol_sim`).

URL: ``sim://REPORT.json?touch=1,3,2&drift=2pF&noise=0.2us`` or ``sim://?delays=5,10,15``.

| option | meaning | default |
| --- | --- | --- |
| ``delays`` | touch delays, µs, in series order (instead of a report) | the report's |
| ``touch`` | touchpoints touched one after another (1-based numbers or names) | none |
| ``hold``, ``gap`` | seconds each scripted touch lasts, and the pause before each | 1.5, 1 |
| ``noise`` | standard deviation of a reading, µs (``us`` optional) | 0.15 |
| ``drift`` | finger capacitance drift, pF per minute (``pF`` optional) | 0 |
| ``drift_max`` | most the drift adds or takes away in all, pF | 20 |
| ``base`` | no-touch delay, µs | 15 % of the smallest delay |
| ``rate`` | readings per second | 100 |
| ``speed`` | simulated seconds per real second | 1 |
| ``seed`` | noise seed | 0 |

Commands besides the firmware's: ``#TOUCH k`` touches point k (0: none) until the next one,
overriding the script (calibration on a ``sim://`` port uses it so it runs unattended);
``#WIRE 0`` takes the wire off (every charge times out) and ``#WIRE 1`` puts it back;
``#RESTART`` restarts the board (its line numbers start again at 0).

Drift changes the finger's capacitance, so it scales how far a touch delay stands above the
no-touch one (which comes from the pin, the wire and the object, not the finger).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import parse_qs, unquote, urlsplit

import numpy as np

from tpslice.errors import InputError
from tpslice.files import read_json
from tpslice.sensing.protocol import frame

#: The simulated board's tick, ns (an Uno R3 at 16 MHz).
UNIT_NS = 62.5
#: Finger capacitance the design's delays are predicted for, pF.
NOMINAL_PF = 100.0
CYCLES = 16
#: The firmware's timeout (10 ms) in ticks.
TIMEOUT_TICKS = 160000


@dataclass
class SimulatedBoard:
    """State of one simulated board; `lines_until` yields what it has sent by a time."""

    delays_us: list[float]
    names: list[str]
    script: list[int] = field(default_factory=list)   # 1-based touchpoints, 0 = none
    hold_s: float = 1.5
    gap_s: float = 1.0
    noise_us: float = 0.15
    drift_pf_per_min: float = 0.0
    drift_max_pf: float = 20.0
    base_us: float | None = None
    rate_hz: float = 100.0
    speed: float = 1.0
    seed: int = 0
    cycles: int = CYCLES
    forced: int | None = None
    wired: bool = True
    sequence: int = 0
    next_reading_s: float = 0.0
    pending: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.random = np.random.default_rng(self.seed)
        if self.base_us is None:
            self.base_us = 0.15 * min(self.delays_us)

    def touched(self, t_s: float) -> int:
        """Touchpoint (1-based) touched at simulated time t, 0 for none."""
        if self.forced is not None:
            return self.forced
        period = self.hold_s + self.gap_s
        index = int(t_s // period)
        if index < len(self.script) and t_s - index * period >= self.gap_s:
            return self.script[index]
        return 0

    def delay_us(self, t_s: float) -> float:
        """True delay at t: the touched point's, its rise above the no-touch delay scaled by
        the drift, or the no-touch one."""
        point = self.touched(t_s)
        if not point:
            return self.base_us
        drift_pf = self.drift_pf_per_min * t_s / 60.0
        drift_pf = min(max(drift_pf, -self.drift_max_pf), self.drift_max_pf)
        scale = (NOMINAL_PF + drift_pf) / NOMINAL_PF
        return self.base_us + (self.delays_us[point - 1] - self.base_us) * scale

    def command(self, line: str) -> None:
        """Answer one line from the host."""
        line = line.strip()
        if line == "?":
            self._send(self.info_body())
        elif line.startswith("#TOUCH"):
            try:
                point = int(line.split()[1])
            except (IndexError, ValueError):
                self._send("E,BAD_COMMAND")
                return
            self.forced = point if 0 <= point <= len(self.delays_us) else self.forced
        elif line in ("#WIRE 0", "#WIRE 1"):
            self.wired = line.endswith("1")
        elif line == "#RESTART":
            self.sequence = 0
        elif line.startswith("N"):
            try:
                cycles = int(line[1:])
            except ValueError:
                cycles = 0
            if 1 <= cycles <= 1024:
                self.cycles = cycles
                self._send(self.info_body())
            else:
                self._send("E,BAD_CYCLES")
        elif line:
            self._send("E,BAD_COMMAND")

    def info_body(self) -> str:
        return (f"I,board=sim,fw=2.0.0,unit_ns={UNIT_NS:.3f},cycles={self.cycles},send=4,"
                "receive=8,timeout_us=10000,timing=sim,edges=both,latency_ticks=0")

    def lines_until(self, t_s: float) -> list[str]:
        """Lines sent up to simulated time t (replies first, then readings in time order)."""
        out, self.pending = self.pending, []
        while self.next_reading_s <= t_s:
            at = self.next_reading_s
            board_us = round(at * 1e6) % 2 ** 32
            if not self.wired:
                out.append(self._frame(f"T,{board_us},{TIMEOUT_TICKS}"))
            else:
                delay = self.delay_us(at) + self.random.normal(0.0, self.noise_us)
                ticks = max(1, round(max(delay, 0.01) * 1000.0 / UNIT_NS * self.cycles))
                out.append(self._frame(f"R,{board_us},{ticks},{ticks},{self.cycles}"))
            self.next_reading_s += 1.0 / self.rate_hz
        return out

    def _send(self, body: str) -> None:
        self.pending.append(self._frame(body))

    def _frame(self, body: str) -> str:
        line = frame(self.sequence, body)
        self.sequence = (self.sequence + 1) % 2 ** 32
        return line


_UNIT = re.compile(r"^\s*([-+0-9.eE]+)\s*([a-zA-Zµ]*)\s*$")


def board_from_url(url: str) -> SimulatedBoard:
    """Build the board a ``sim://`` URL describes.

    Raises
    ------
    InputError
        An unreadable report or a bad option, naming it.
    """
    parts = urlsplit(url)
    options = {k: v[-1] for k, v in parse_qs(parts.query, keep_blank_values=True).items()}
    known = {"delays", "touch", "hold", "gap", "noise", "drift", "drift_max", "base", "rate",
             "speed", "seed"}
    unknown = sorted(set(options) - known)
    if unknown:
        raise InputError(f"{url}: unknown option {unknown[0]!r}; the simulator knows "
                         f"{', '.join(sorted(known))}")
    path = unquote(parts.netloc + parts.path)
    if "delays" in options:
        delays = [_number(url, "delays", v, ("us", "µs")) for v in options["delays"].split(",")]
        names = [f"tp{i}" for i in range(1, len(delays) + 1)]
    elif path:
        delays, names = _report_delays(url, Path(path))
    else:
        raise InputError(f"{url}: give a design report (sim://out.json) or delays=…")
    if not delays or any(d <= 0 for d in delays):
        raise InputError(f"{url}: delays must be positive µs values")
    script = []
    for item in filter(None, options.get("touch", "").split(",")):
        item = item.strip()
        if item.isdigit() and 0 <= int(item) <= len(delays):
            script.append(int(item))
        elif item in names:
            script.append(names.index(item) + 1)
        else:
            raise InputError(f"{url}: touch {item!r} is not a touchpoint number (1–"
                             f"{len(delays)}) or name ({', '.join(names)})")
    board = SimulatedBoard(delays, names, script)
    for key, attr, units in (("hold", "hold_s", ("s",)), ("gap", "gap_s", ("s",)),
                             ("noise", "noise_us", ("us", "µs")),
                             ("drift", "drift_pf_per_min", ("pf", "pF")),
                             ("drift_max", "drift_max_pf", ("pf", "pF")),
                             ("base", "base_us", ("us", "µs")), ("rate", "rate_hz", ("hz",)),
                             ("speed", "speed", ())):
        if key in options:
            setattr(board, attr, _number(url, key, options[key], units))
    if "seed" in options:
        board.seed = int(_number(url, "seed", options["seed"], ()))
    board.__post_init__()
    if board.rate_hz <= 0 or board.speed <= 0 or board.noise_us < 0:
        raise InputError(f"{url}: rate and speed must be positive and noise not negative")
    return board


def _number(url: str, key: str, text: str, units: tuple[str, ...]) -> float:
    match = _UNIT.match(text)
    unit = match.group(2).lower() if match else ""
    if match and (not unit or unit in {u.lower() for u in units}):
        try:
            value = float(match.group(1))
            if math.isfinite(value):
                return value
        except ValueError:
            pass
    shown = f" ({'/'.join(units)} optional)" if units else ""
    raise InputError(f"{url}: {key}={text!r} is not a number{shown}")


def _report_delays(url: str, path: Path) -> tuple[list[float], list[str]]:
    report = read_json(path, f"no design report here (from {url}); give the .json tpslice "
                       "wrote", "give the .json tpslice wrote")
    try:
        points = report["touchpoints"]
        return ([float(p["predicted_delay_us"]) for p in points],
                [str(p["name"]) for p in points])
    except (ValueError, KeyError, TypeError) as err:
        raise InputError(f"{url}: {path} is not a design report with touchpoint delays "
                         f"({err})") from None
