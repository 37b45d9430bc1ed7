"""Waypoint files for `--waypoints`: CSV (x,z), TOML or JSON."""

from __future__ import annotations

import csv
import io
import json
import math
import os
from pathlib import Path
from typing import Any

from .runconfig import _parse_toml, _read
from .schema import _WAYPOINTS, ConfigError


def _csv_waypoints(text: str, where: str) -> list[list[float]]:
    reader = csv.reader(io.StringIO(text))
    pairs: list[list[float]] = []
    header = None
    for row in reader:
        if not any(cell.strip() for cell in row):
            continue  # blank lines
        if header is None:
            header = [cell.strip().lower() for cell in row]
            if header != ["x", "z"]:
                raise ConfigError(f"{where}: the first row must be the header x,z, got {row!r}")
            continue
        try:
            pair = [float(cell) for cell in row]
        except ValueError:
            pair = []
        if len(pair) != 2 or not all(map(math.isfinite, pair)):
            raise ConfigError(
                f"{where}: row {reader.line_num} must be two numbers x,z, got {row!r}"
            )
        pairs.append(pair)
    if header is None:
        raise ConfigError(f"{where}: the first row must be the header x,z; the file is empty")
    return pairs


def load_waypoints(path: str | os.PathLike[str]) -> tuple[tuple[float, float], ...]:
    """Waypoints (x, z) in metres: a CSV file with header ``x,z``, or a list of [x, z] pairs in
    JSON (top level, or under ``waypoints``) or TOML (under ``waypoints``)."""
    where, suffix = str(path), Path(path).suffix.lower()
    if suffix not in (".csv", ".toml", ".json"):
        raise ConfigError(f"{where}: waypoint files must be .csv, .toml or .json")
    text = _read(path, where)
    if suffix == ".csv":
        data: Any = _csv_waypoints(text, where)
    elif suffix == ".toml":
        table = _parse_toml(text, where)
        if set(table) != {"waypoints"}:
            raise ConfigError(f"{where}: expected just the key waypoints, got {sorted(table)}")
        data = table["waypoints"]
    else:
        try:
            data = json.loads(text)
        except ValueError as e:
            raise ConfigError(f"{where}: invalid JSON: {e}") from e
        if isinstance(data, dict) and set(data) == {"waypoints"}:
            data = data["waypoints"]
    if not _WAYPOINTS.test(data):
        raise ConfigError(f"{where}: waypoints must be {_WAYPOINTS.what}, got {data!r}")
    if not data:
        raise ConfigError(f"{where}: no waypoints")
    return _WAYPOINTS.convert(data)
