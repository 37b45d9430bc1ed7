"""The one CSV format for flown trajectories.

One row per simulation step, SI units and radians, ``time`` at the end of the step. Frames follow
MODEL.md: world north-east-down (``z`` positive downward), quaternion ``(qx, qy, qz, qw)`` rotating
world to body, so a pure pitch ``θ`` is ``(0, sin θ/2, 0, cos θ/2)``.
"""

from __future__ import annotations

import contextlib
import csv
import math
import os
from collections.abc import Iterator, Mapping, Sequence
from typing import Any

import numpy as np

from ..files import InputError, atomic_path, input_lines

COLUMNS: tuple[str, ...] = (
    "time", "x", "y", "z", "u", "v", "w", "qx", "qy", "qz", "qw",
    "p", "q", "r", "alpha", "airspeed", "elevator", "throttle",
)  # fmt: skip
# Optional columns, written after COLUMNS in this order when present.
# The 6-DoF flight's attitude, sideslip and lateral surfaces (rad) come after the pitch.
EXTRA_COLUMNS: tuple[str, ...] = ("pitch", "phi", "theta", "psi", "beta", "aileron", "rudder",
                                  "reward", "manoeuvre", "segment")

_STRING_COLUMNS = frozenset({"manoeuvre"})
_INT_COLUMNS = frozenset({"segment"})


class TrajectoryError(ValueError):
    """A trajectory CSV that cannot be read; the message names file, row and column."""


def _ordered_columns(names: Sequence[str] | Mapping[str, object]) -> list[str]:
    present = set(names)
    return [c for c in COLUMNS + EXTRA_COLUMNS if c in present]


def _format_cell(name: str, value: object, row: int) -> str:
    if name in _STRING_COLUMNS:
        return str(value)
    if name in _INT_COLUMNS:
        f = float(value)  # type: ignore[arg-type]
        if not f.is_integer():
            raise ValueError(f"row {row}, column {name!r}: segment {value!r} is not an integer")
        return str(int(f))
    f = float(value)  # type: ignore[arg-type]
    if not math.isfinite(f):
        # read_csv rejects these, so refuse to write a file that cannot be read back.
        raise ValueError(f"row {row}, column {name!r}: non-finite value {f!r}")
    # repr gives the shortest string that round-trips exactly: lossless and byte-stable.
    return repr(f)


def write_csv(path: str | os.PathLike[str], data: Mapping[str, np.ndarray | list]) -> None:
    """Write a trajectory atomically: COLUMNS, then any EXTRA_COLUMNS present, in that order."""
    unknown = sorted(set(data) - set(COLUMNS) - set(EXTRA_COLUMNS))
    if unknown:
        raise ValueError(f"unknown trajectory column(s): {', '.join(unknown)}")
    missing = [c for c in COLUMNS if c not in data]
    if missing:
        raise ValueError(f"missing required trajectory column {missing[0]!r}")
    names = _ordered_columns(data)
    arrays = {}
    for name in names:
        arr = np.asarray(data[name], dtype=str if name in _STRING_COLUMNS else None)
        if arr.ndim != 1:
            raise ValueError(f"column {name!r} must be one-dimensional, got shape {arr.shape}")
        arrays[name] = arr
    n = len(arrays["time"])
    for name, arr in arrays.items():
        if len(arr) != n:
            raise ValueError(f"column {name!r} has {len(arr)} rows, 'time' has {n}")

    # Format everything before touching the disk, so bad data never creates a file.
    rows = [[_format_cell(name, arrays[name][i], i + 1) for name in names] for i in range(n)]
    with atomic_path(path) as tmp, open(tmp, "x", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(names)
        writer.writerows(rows)


class RowWriter:
    """Streams rows to a trajectory CSV (constant memory); see `open_writer`."""

    def __init__(self, fh: Any, names: list[str]) -> None:
        self._writer = csv.writer(fh, lineterminator="\n")
        self.names = names
        self.rows = 0
        self._writer.writerow(names)

    def write(self, values: Sequence[object]) -> None:
        """One row, values in the order of `names`, formatted as `write_csv` formats them."""
        self.rows += 1
        self._writer.writerow([_format_cell(n, v, self.rows)
                               for n, v in zip(self.names, values, strict=True)])


@contextlib.contextmanager
def open_writer(path: str | os.PathLike[str],
                names: Sequence[str] = COLUMNS) -> Iterator[RowWriter]:
    """Write a trajectory row by row: the file appears at `path`, complete, only when the block
    ends without an error (otherwise nothing is written)."""
    unknown = sorted(set(names) - set(COLUMNS) - set(EXTRA_COLUMNS))
    if unknown:
        raise ValueError(f"unknown trajectory column(s): {', '.join(unknown)}")
    ordered = _ordered_columns(names)
    if list(names) != ordered or any(c not in names for c in COLUMNS):
        raise ValueError(f"columns must be {', '.join(COLUMNS)} then optional ones in order")
    with atomic_path(path) as tmp, open(tmp, "x", newline="", encoding="utf-8") as fh:
        yield RowWriter(fh, ordered)


def read_csv(path: str | os.PathLike[str]) -> dict[str, np.ndarray]:
    """Read a trajectory CSV into float arrays (``manoeuvre`` str, ``segment`` int)."""
    where = str(path)
    try:
        lines = list(csv.reader(input_lines(path)))
    except InputError as exc:
        raise TrajectoryError(str(exc)) from None
    except csv.Error as exc:
        raise TrajectoryError(f"{where}: cannot read: {exc}") from None
    if not lines or not any(cell.strip() for cell in lines[0]):
        raise TrajectoryError(f"{where}: empty file (no header)")
    header = [h.strip() for h in lines[0]]
    for name in header:
        if name not in COLUMNS and name not in EXTRA_COLUMNS:
            raise TrajectoryError(f"{where}: unknown column {name!r}")
        if header.count(name) > 1:
            raise TrajectoryError(f"{where}: duplicate column {name!r}")
    for name in COLUMNS:
        if name not in header:
            raise TrajectoryError(f"{where}: missing required column {name!r}")
    body = lines[1:]
    while body and not body[-1]:  # tolerate a trailing blank line
        body.pop()
    if not body:
        raise TrajectoryError(f"{where}: no data rows")

    cells: dict[str, list] = {name: [] for name in header}
    for r, row in enumerate(body, start=1):
        if len(row) != len(header):
            raise TrajectoryError(f"{where}: row {r}: {len(row)} values for {len(header)} columns")
        for name, text in zip(header, row, strict=True):
            if name in _STRING_COLUMNS:
                cells[name].append(text)
                continue
            try:
                value = float(text)
            except ValueError:
                raise TrajectoryError(
                    f"{where}: row {r}, column {name!r}: non-numeric value {text!r}"
                ) from None
            if not math.isfinite(value):
                raise TrajectoryError(
                    f"{where}: row {r}, column {name!r}: non-finite value {text!r}"
                )
            if name in _INT_COLUMNS:
                if not value.is_integer():
                    raise TrajectoryError(
                        f"{where}: row {r}, column {name!r}: not an integer {text!r}"
                    )
                value = int(value)
            cells[name].append(value)

    out: dict[str, np.ndarray] = {}
    for name in _ordered_columns(header):
        if name in _STRING_COLUMNS:
            out[name] = np.array(cells[name], dtype=str)
        elif name in _INT_COLUMNS:
            out[name] = np.array(cells[name], dtype=np.int64)
        else:
            out[name] = np.array(cells[name], dtype=np.float64)
    return out


def pitch_from_quaternion(qy: np.ndarray | float, qw: np.ndarray | float) -> np.ndarray:
    """Pitch θ = 2·atan2(qy, qw) in (-π, π]; continuous through ±90°, and q and -q agree."""
    theta = 2.0 * np.arctan2(np.asarray(qy, dtype=float), np.asarray(qw, dtype=float))
    # Fold (-2π, 2π] into (-π, π]; this form maps -π to +π, keeping the interval half-open.
    return np.pi - np.mod(np.pi - theta, 2.0 * np.pi)


def pitch_of(traj: Mapping[str, np.ndarray]) -> np.ndarray:
    """The trajectory's pitch: its ``pitch`` column if present, else from the quaternion."""
    if "pitch" in traj:
        return np.asarray(traj["pitch"], dtype=float)
    for name in ("qy", "qw"):
        if name not in traj:
            raise ValueError(f"trajectory has neither 'pitch' nor {name!r}")
    return pitch_from_quaternion(traj["qy"], traj["qw"])
