"""Fly a logged control sequence through the JSBSim aircraft (compare the model with a flight).

The controls file is read, checked and flown one row at a time, so a flight of any length runs in
constant memory. Controls must lie in the model's range: elevator within ± the fits file's
`elevator.limit_deg` (30°, as the environment holds it) and throttle 0..1. A flight that leaves
the model's validity as the environment judges it (airspeed above 60 m/s, or a non-finite state)
stops there: `fly` reports the row, and the rows before it are kept.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..files import InputError, input_lines
from .sim import Simulator, Start

#: Airspeed above which the model is not valid (m/s); `jsbsim_mxs.envs.env.MAX_AIRSPEED` too.
MAX_AIRSPEED = 60.0
#: Body rate beyond which the state counts as diverged (rad/s), as the environment's bound.
MAX_RATE = 50.0
COLUMNS = ("elevator", "throttle")
_NAMES = ("x", "y", "z", "u", "v", "w", "qx", "qy", "qz", "qw", "p", "q", "r")


class ReplayError(ValueError):
    """A controls file that cannot be flown; the message names the file, row and column."""


def _show(text: str, limit: int = 40) -> str:
    return repr(text) if len(text) <= limit else repr(text[:limit]) + f"... ({len(text):,} chars)"


def iter_controls(path: str | Path, elevator_limit: float = math.radians(30.0)
                  ) -> Iterator[tuple[float, float]]:
    """(elevator rad, throttle) per data row of a CSV with `elevator` and `throttle` columns,
    each checked as it is read; other columns are ignored. Raises ReplayError naming the row."""
    file = Path(path)
    lines = input_lines(file)
    reader = csv.reader(lines)
    line = 0
    header = None
    data_row = 0
    try:
        for row in reader:
            line += 1
            if header is None:
                header = [c.strip() for c in row]
                if not any(header):
                    raise ReplayError(
                        f"{file}: empty file (expected a header with elevator,throttle)")
                for col in COLUMNS:
                    if header.count(col) > 1:
                        raise ReplayError(f"{file}: duplicate column {col!r} in the header")
                    if col not in header:
                        raise ReplayError(f"{file}: missing column {col!r} (header: "
                                          f"{_show(','.join(header), 80)})")
                idx = [header.index(c) for c in COLUMNS]
                continue
            if not any(cell.strip() for cell in row):
                continue
            data_row += 1
            if len(row) > len(header):  # a lost separator or a merged row: not what was meant
                raise ReplayError(f"{file}: row {data_row} has {len(row)} cells, the header "
                                  f"{len(header)}")
            yield _parse(file, data_row, row, idx, elevator_limit)
    except csv.Error as exc:
        raise ReplayError(f"{file}: line {line + 1}: not readable as CSV ({exc})") from None
    except InputError as exc:
        raise ReplayError(str(exc)) from None
    finally:
        lines.close()
    if header is None:
        raise ReplayError(f"{file}: empty file (expected a header with elevator,throttle)")
    if data_row == 0:
        raise ReplayError(f"{file}: no data rows after the header")


def _parse(file: Path, i: int, row: list[str], idx: list[int],
           elevator_limit: float) -> tuple[float, float]:
    values = []
    for col, k in zip(COLUMNS, idx, strict=True):
        text = row[k].strip() if k < len(row) else ""
        try:
            v = float(text)
        except ValueError:
            raise ReplayError(f"{file}: row {i}, column {col!r}: not a number: "
                              f"{_show(text)}") from None
        if not math.isfinite(v):
            raise ReplayError(f"{file}: row {i}, column {col!r}: not finite: {_show(text)}")
        values.append(v)
    eta, tau = values
    if not -elevator_limit - 1e-12 <= eta <= elevator_limit + 1e-12:
        # repr, not rounded: 0.5236 and a limit of 0.5235987755982988 must not read equal
        raise ReplayError(f"{file}: row {i}, column 'elevator': {eta!r} rad is outside the "
                          f"model's ±{elevator_limit:.4f} rad (±{math.degrees(elevator_limit):g}°, "
                          f"exactly ±{elevator_limit!r})")
    if not 0.0 <= tau <= 1.0:
        raise ReplayError(f"{file}: row {i}, column 'throttle': {tau!r} is outside 0..1")
    return eta, tau


def read_controls(path: str | Path, elevator_limit: float = math.radians(30.0)) -> np.ndarray:
    """All rows of `iter_controls` as an (n, 2) array."""
    return np.array(list(iter_controls(path, elevator_limit)), dtype=float).reshape(-1, 2)


@dataclass
class Divergence:
    """Where a replayed flight left the model's validity."""

    row: int
    time: float
    reason: str


def fly(sim: Simulator, start: Start, controls: Iterable[tuple[float, float]],
        stopped: list[Divergence] | None = None) -> Iterator[list[float]]:
    """The state at the end of every 0.01 s step, as a row of the trajectory columns.

    Stops before the first step whose state the environment would call diverged; if `stopped`
    is given, a `Divergence` naming that row is appended to it.
    """
    sim.reset(start)
    dt = sim.dt
    for i, (eta, tau) in enumerate(controls, start=1):
        sim.set_controls(eta, tau)
        s = sim.step()
        airspeed = sim.airspeed
        reason = None
        if not all(map(math.isfinite, s)) or not math.isfinite(airspeed):
            reason = "the state is not finite"
        elif airspeed > MAX_AIRSPEED:
            reason = f"airspeed {airspeed:.1f} m/s is above the model's {MAX_AIRSPEED:g} m/s"
        elif max(abs(s[10]), abs(s[11]), abs(s[12])) > MAX_RATE:
            reason = f"a body rate is beyond {MAX_RATE:g} rad/s"
        if reason is not None:
            if stopped is not None:
                stopped.append(Divergence(i, round(i * dt, 10), reason))
            return
        yield [round(i * dt, 10), *s, sim.alpha, airspeed, eta, tau]
