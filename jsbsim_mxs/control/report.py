"""What the classical autopilot does, measured: margins, step responses (linear and JSBSim) and
airspeed/altitude tracking in the robustness ladder's turbulence. `jsbsim-mxs autopilot`."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from ..aero.wind import CALM, Wind, parse_wind
from ..flight.sim import Simulator, Start
from ..flight.trim import find_trim
from . import design
from .autopilot import Autopilot, Reading, Schedule, load_schedule

LADDER = Path(__file__).resolve().parent.parent / "data" / "ladder.toml"
TURBULENCE_LEVELS = ("turbulence light", "turbulence moderate")


def ladder_wind(level: str, ladder: Path = LADDER) -> Wind:
    """The wind of one level of the robustness ladder, by name."""
    for entry in tomllib.loads(ladder.read_text())["level"]:
        if entry["name"] == level:
            return parse_wind(entry.get("wind"), f"{ladder.name} [{level}]") \
                if entry.get("wind") else CALM
    raise ValueError(f"no level {level!r} in {ladder}")


def reading(sim: Simulator, s: list[float]) -> Reading:
    """What the autopilot measures, from the simulator (altitude = height above the start)."""
    return Reading(sim.airspeed, sim.alpha, sim.pitch_unwrapped, s[11], -s[2])


def hold(sim: Simulator, ap: Autopilot, start: Start, airspeed_ref: float,
         altitude_ref: float, seconds: float, wind: Wind = CALM,
         seed: int = 0) -> np.ndarray:
    """Fly under the autopilot from `start`; rows (t, airspeed, altitude, elevator, throttle,
    heading). A fresh JSBSim instance per flight: JSBSim seeds its turbulence at load."""
    sim.reload()
    s = sim.reset(start, wind, seed)
    ap.engage(start.elevator, start.throttle, airspeed_ref, altitude_ref)
    rows = []
    for k in range(round(seconds / design.DT)):
        e, _, thr = ap.step(reading(sim, s))
        sim.set_controls(e, thr)
        s = sim.step()
        rows.append(((k + 1) * design.DT, sim.airspeed, -s[2], e, thr,
                     math.remainder(sim.fdm["attitude/psi-rad"], 2 * math.pi)))
    return np.array(rows)


def steps(sim: Simulator, schedule: Schedule, airspeed: float,
          seconds: float = 20.0) -> dict[str, Any]:
    """1 m/s and 1 m reference steps from trim at `airspeed`, linear model and JSBSim."""
    point = design.design(sim, (airspeed,))[0]
    trim = find_trim(sim, airspeed)
    ap = Autopilot(schedule)
    out: dict[str, Any] = {}
    for name, dv, dh in (("airspeed", 1.0, 0.0), ("altitude", 0.0, 1.0)):
        lin = design.linear_step(point, dv, dh, seconds)[1:]
        jsb = hold(sim, ap, trim.start(), airspeed + dv, dh, seconds)
        col, target = (1, dv) if dv else (2, dh)
        y_jsb = jsb[:, 1] - airspeed if dv else jsb[:, 2]
        out[name] = {
            "linear": design.step_metrics(lin[:, 0], lin[:, col], target),
            "jsbsim": design.step_metrics(jsb[:, 0], y_jsb, target),
            # The largest gap between JSBSim and the linear model it was designed on.
            "max_gap_airspeed_mps": float(np.max(np.abs(jsb[:, 1] - airspeed - lin[:, 1]))),
            "max_gap_altitude_m": float(np.max(np.abs(jsb[:, 2] - lin[:, 2]))),
            "elevator_peak_deg": float(np.degrees(np.max(np.abs(jsb[:, 3] - trim.elevator)))),
        }
    return out


def tracking(sim: Simulator, schedule: Schedule, level: str, episodes: int,
             seconds: float = 30.0, airspeed: float = 15.0) -> dict[str, float]:
    """Airspeed and altitude hold in one of the ladder's turbulence levels: the RMS and the
    largest error over `episodes` seeded flights of `seconds` each, engaged at trim, seeds
    1..episodes (JSBSim maps turbulence seed 0 to 1). Fly it planar (MXS-v0's
    default in turbulence): the longitudinal aircraft, which nothing holds on its heading,
    otherwise yaws away within seconds in turbulence (docs/AUTOPILOT.md, "Turbulence"); the
    largest heading change is reported."""
    wind = ladder_wind(level)
    trim = find_trim(sim, airspeed)
    ap = Autopilot(schedule)
    dv, dh, de, heading = [], [], [], []
    for seed in range(1, episodes + 1):
        rows = hold(sim, ap, trim.start(), airspeed, 0.0, seconds, wind, seed)
        dv.append(rows[:, 1] - airspeed)
        dh.append(rows[:, 2])
        de.append(np.degrees(rows[:, 3] - trim.elevator))
        heading.append(float(np.degrees(np.max(np.abs(rows[:, 5])))))
    v, h, e = np.concatenate(dv), np.concatenate(dh), np.concatenate(de)
    return {"episodes": episodes, "seconds": seconds, "planar": sim.planar,
            "airspeed_rms_mps": float(np.sqrt(np.mean(v**2))),
            "airspeed_max_mps": float(np.max(np.abs(v))),
            "altitude_rms_m": float(np.sqrt(np.mean(h**2))),
            "altitude_max_m": float(np.max(np.abs(h))),
            "elevator_rms_deg": float(np.sqrt(np.mean(e**2))),
            "heading_change_max_deg": max(heading)}


def report(episodes: int = 10, seconds: float = 30.0,
           schedule: Schedule | None = None) -> dict[str, Any]:
    """Margins at every design airspeed, steps at 15 m/s, tracking in light and moderate
    turbulence (the numbers of docs/AUTOPILOT.md)."""
    sim, planar = Simulator(), Simulator()  # the tracking on a fresh simulator of its own
    schedule = schedule or load_schedule()
    points = design.design(sim, schedule.airspeeds)
    rows = []
    for p in points:
        row: dict[str, Any] = {"airspeed": p.airspeed}
        for ch, name in ((0, "elevator"), (1, "throttle")):
            row[name] = design.margins(p, ch)
        rows.append(row)
    return {"margins": rows, "steps_15mps": steps(sim, schedule, 15.0),
            "turbulence": {lv: tracking(planar, schedule, lv, episodes, seconds)
                           for lv in TURBULENCE_LEVELS}}


def format_report(r: dict[str, Any]) -> str:
    """The report as the tables of docs/AUTOPILOT.md."""
    def db(x: float) -> str:
        return "inf" if math.isinf(x) else f"{x:.1f}"

    lines = ["| airspeed (m/s) | elevator loop: GM up / down (dB), PM (deg) at (rad/s), "
             "delay margin (ms) | throttle loop: same |", "| --- | --- | --- |"]
    for row in r["margins"]:
        cells = []
        for name in ("elevator", "throttle"):
            m = row[name]
            cells.append(f"{db(m['gain_margin_up_db'])} / {db(m['gain_margin_down_db'])}, "
                         f"{m['phase_margin_deg']:.1f} at {m['crossover_rad_s']:.1f}, "
                         f"{1000 * m['delay_margin_s']:.0f}")
        lines.append(f"| {row['airspeed']:g} | {cells[0]} | {cells[1]} |")
    lines += ["", "| 15 m/s step | model | rise 10-90 % (s) | overshoot (%) | settling 2 % (s) "
              "| largest JSBSim - linear gap |", "| --- | --- | --- | --- | --- | --- |"]
    for name, s in r["steps_15mps"].items():
        gap = (f"{s['max_gap_airspeed_mps']:.3f} m/s, {s['max_gap_altitude_m']:.3f} m")
        for model in ("linear", "jsbsim"):
            m = s[model]
            lines.append(f"| +1 {'m/s' if name == 'airspeed' else 'm'} {name} | {model} | "
                         f"{m['rise_s']:.2f} | {m['overshoot_pct']:.1f} | {m['settling_s']:.2f} "
                         f"| {gap if model == 'jsbsim' else ''} |")
    lines += ["", "| ladder level | airspeed error RMS / max (m/s) | altitude error RMS / max (m)"
              " | elevator RMS (deg) | largest heading change (deg) |",
              "| --- | --- | --- | --- | --- |"]
    for lv, t in r["turbulence"].items():
        lines.append(f"| {lv} ({t['episodes']} x {t['seconds']:g} s) | "
                     f"{t['airspeed_rms_mps']:.3f} / {t['airspeed_max_mps']:.3f} | "
                     f"{t['altitude_rms_m']:.3f} / {t['altitude_max_m']:.3f} | "
                     f"{t['elevator_rms_deg']:.2f} | "
                     f"{t['heading_change_max_deg']:.2f} |")
    return "\n".join(lines)
