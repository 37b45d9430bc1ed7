"""Fly a mission N times and write what happened: trajectory.csv (the first episode),
summary.json (per segment: engaged, succeeded, why it ended, hand-over transients, height
lost; over all episodes) and mission.png (the first episode, through the plots stage)."""

from __future__ import annotations

import csv
import io
import json
import math
import tomllib
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from ..aero.wind import CALM, Wind, parse_wind
from ..control.report import LADDER
from ..files import write_atomic
from ..flight.sim import Simulator
from ..plots.mission_plots import plot_mission
from .fly import COLUMNS, MissionFlight, SegmentResult, result_dict
from .mission import Mission, MissionError

LADDERS = (LADDER, LADDER.with_name("ladder_outdoor.toml"))
_TRANSIENT_KEYS = ("elevator_jump_deg", "elevator_rate_jump_dps", "throttle_jump",
                   "pitch_rate_jump_dps")


def level_wind(name: str) -> Wind:
    """The wind of a robustness-ladder level by name (default and outdoor ladders); a level
    that also changes the airframe, latency or sensors is refused: a mission flies the nominal
    aircraft."""
    names = []
    for ladder in LADDERS:
        for entry in tomllib.loads(ladder.read_text())["level"]:
            names.append(entry["name"])
            if entry["name"] != name:
                continue
            other = sorted(set(entry) - {"name", "wind"})
            if other:
                raise MissionError(f"--level {name!r} also sets {', '.join(other)}: a mission "
                                   "flies the nominal aircraft; pick a wind-only level")
            return parse_wind(entry["wind"], f"--level {name!r}") if "wind" in entry else CALM
    raise MissionError(f"--level {name!r}: no such ladder level; valid: "
                       + ", ".join(dict.fromkeys(names)))


def _stats(values: list[float]) -> dict[str, float]:
    return ({"mean": float(np.mean(values)), "max": float(np.max(values))} if values
            else {"mean": math.nan, "max": math.nan})


def aggregate(mission: Mission, episodes: list[list[SegmentResult]]) -> list[dict[str, Any]]:
    """Per segment over the episodes: rates, end reasons, transients and height lost."""
    out = []
    for seg in mission.segments:
        rs = [ep[seg.index] for ep in episodes]
        flown = [r for r in rs if r.reason != "skipped"]
        row: dict[str, Any] = {
            "name": seg.name, "kind": seg.kind,
            "engaged_rate": sum(r.engaged for r in rs) / len(rs),
            "success_rate": sum(r.success for r in rs) / len(rs),
            "reasons": dict(Counter(_short(r.reason) for r in rs).most_common()),
            "height_lost_m": _stats([r.height_lost for r in flown if r.engaged]),
        }
        hand = [r.handover for r in rs if r.handover is not None]
        row["handover"] = {k: _stats([getattr(h, k) for h in hand]) for k in _TRANSIENT_KEYS}
        out.append(row)
    return out


def _short(reason: str) -> str:
    """A reason without its numbers, so episodes that ended alike count together."""
    return reason.split(" after ")[0].split(" at ")[0].split(":")[0].split(" (")[0]


def fly_mission(mission: Mission, wind: Wind = CALM, episodes: int = 1
                ) -> tuple[np.ndarray, list[list[SegmentResult]]]:
    """Episodes 1..N (turbulence seeds 1..N); the first episode's rows and every result.
    Flown planar (MXS-v0's default in turbulence): the longitudinal aircraft never sideslips, as
    its model assumes, so turbulence cannot yaw it away over a whole mission."""
    sim = Simulator()
    first, results = None, []
    for ep in range(episodes):
        rows, res = MissionFlight(mission, wind, seed=ep + 1, sim=sim).fly()
        first = rows if first is None else first
        results.append(res)
    return first, results


def summary(mission: Mission, wind: Wind, level: str | None,
            results: list[list[SegmentResult]]) -> dict[str, Any]:
    ok = [all(r.success for r in ep) for ep in results]
    return {"mission": mission.name, "file": str(mission.path), "level": level,
            "wind": wind.to_spec(), "episodes": len(results),
            "success_rate": sum(ok) / len(ok), "segments": aggregate(mission, results),
            "first_episode": [result_dict(r) for r in results[0]]}


def write_outputs(out: Path, mission: Mission, rows: np.ndarray,
                  results: list[list[SegmentResult]], s: dict[str, Any]) -> None:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(COLUMNS)
    for row in rows:
        w.writerow([repr(float(v)) if i not in (1, 2) else int(v) for i, v in enumerate(row)])
    write_atomic(out / "trajectory.csv", buf.getvalue())
    write_atomic(out / "summary.json", json.dumps(s, indent=2, default=float) + "\n")
    cols = {name: rows[:, i] for i, name in enumerate(COLUMNS)}
    first = results[0]
    boxes = []
    for seg in mission.segments:
        r = first[seg.index]
        if seg.kind == "manoeuvre" and r.engaged:
            i = int(np.searchsorted(rows[:, 0], r.t_start + 1e-9))
            x0 = float(rows[i - 1, 3]) if i else 0.0
            boxes.append((seg.index, x0, r.height_start, *seg.box))
    plot_mission(cols, [f"{s.name} ({s.kind})" for s in mission.segments], boxes,
                 out / "mission.png", title=mission.name)
