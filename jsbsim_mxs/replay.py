"""Fly a logged control sequence through the JSBSim aircraft (compare the model with a flight)."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from .sim import Simulator, Start


class ReplayError(ValueError):
    """A controls file that cannot be flown; the message names the file, row and column."""


def read_controls(path: str | Path) -> np.ndarray:
    """Rows of (elevator rad, throttle 0..1) from a CSV with `elevator` and `throttle` columns."""
    file = Path(path)
    try:
        with file.open(newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
    except OSError as exc:
        raise ReplayError(f"{file}: cannot read ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise ReplayError(f"{file}: not a UTF-8 text CSV file") from None
    if not rows or not any(cell.strip() for cell in rows[0]):
        raise ReplayError(f"{file}: empty file (expected a header with elevator,throttle)")
    header = [c.strip() for c in rows[0]]
    for col in ("elevator", "throttle"):
        if col not in header:
            raise ReplayError(f"{file}: missing column {col!r} (header: {','.join(header)})")
    idx = {c: header.index(c) for c in ("elevator", "throttle")}
    data = [r for r in rows[1:] if any(cell.strip() for cell in r)]
    if not data:
        raise ReplayError(f"{file}: no data rows after the header")
    out = np.empty((len(data), 2))
    for i, row in enumerate(data, start=1):
        for j, col in enumerate(("elevator", "throttle")):
            k = idx[col]
            text = row[k].strip() if k < len(row) else ""
            try:
                v = float(text)
            except ValueError:
                raise ReplayError(
                    f"{file}: row {i}, column {col!r}: not a number: {text!r}") from None
            if not math.isfinite(v):
                raise ReplayError(f"{file}: row {i}, column {col!r}: not finite: {text!r}")
            if col == "throttle" and not 0.0 <= v <= 1.0:
                raise ReplayError(f"{file}: row {i}, column 'throttle': {v:g} is outside 0..1")
            out[i - 1, j] = v
    return out


def fly(sim: Simulator, start: Start, controls: np.ndarray) -> dict[str, np.ndarray]:
    """The state at the end of every 0.01 s step, in the trajectory CSV columns."""
    sim.reset(start)
    n = len(controls)
    cols: dict[str, list[float]] = {k: [] for k in (
        "time", "x", "y", "z", "u", "v", "w", "qx", "qy", "qz", "qw", "p", "q", "r",
        "alpha", "airspeed", "elevator", "throttle", "pitch")}
    names = ("x", "y", "z", "u", "v", "w", "qx", "qy", "qz", "qw", "p", "q", "r")
    for i in range(n):
        eta, tau = float(controls[i, 0]), float(controls[i, 1])
        sim.set_controls(eta, tau)
        s = sim.step()
        cols["time"].append(round((i + 1) * sim.dt, 10))
        for name, v in zip(names, s, strict=True):
            cols[name].append(float(v))
        cols["alpha"].append(sim.alpha)
        cols["airspeed"].append(sim.airspeed)
        cols["elevator"].append(eta)
        cols["throttle"].append(tau)
        cols["pitch"].append(sim.pitch)
    return {k: np.asarray(v) for k, v in cols.items()}
