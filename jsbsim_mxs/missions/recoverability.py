"""Which agents' ends can the autopilot recover (issue 25, section 4)?

For an agent, fly its manoeuvre in its own environment from its training starts (its start
noise, seeds 1..N), nominal aircraft, no latency or sensor errors, in calm air or a ladder
level's wind; where the episode ends, the same JSBSim flight goes on under the autopilot
(engaged bumplessly, 15 m/s, holding the height reached). Recovered: trimmed level flight by
the mission's test (`fly.RECOVERED`) within `TIMEOUT` s. The height needed is the drop below
the manoeuvre's end on the way. Flown planar, as every MXS-v0 flight in turbulence is.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..aero.wind import CALM, Wind
from ..control.autopilot import Autopilot, Reading
from .fly import DT, RECOVERED, RECOVERED_FOR
from .mission import load_agent

TIMEOUT = 15.0
AIRSPEED = 15.0
_NOMINAL = {"wind_randomisation": None, "airframe_randomisation": None, "latency": 0,
            "sensor_noise": 0.0, "sensor_bias": 0.0, "condition": ""}


def _recover(env: Any, ap: Autopilot) -> tuple[float, float]:
    """(seconds to trimmed flight or nan, height lost) from where the episode left JSBSim."""
    sim = env.sim
    s = sim.state()
    h0 = -s[2]
    ap.engage(env._elevator, env._throttle, AIRSPEED, h0)
    window, lowest, n = [], h0, round(RECOVERED_FOR / DT)
    for k in range(round(TIMEOUT / DT)):
        h = -s[2]
        e, _, thr = ap.step(Reading(sim.airspeed, sim.alpha, sim.pitch_unwrapped, s[11], h))
        sim.set_controls(e, thr)
        s = sim.step()
        if not (np.isfinite(s).all() and sim.airspeed <= 60.0):
            return math.nan, h0 - lowest
        lowest = min(lowest, -s[2])
        window = [*window[1 - n:], (sim.airspeed - AIRSPEED, (-s[2] - h) / DT, abs(s[11]))]
        mean = np.mean(window, axis=0)
        if (len(window) == n and abs(mean[0]) <= RECOVERED["airspeed"]
                and abs(mean[1]) <= RECOVERED["climb_rate"] and mean[2] <= RECOVERED["q"]):
            return (k + 1) * DT - RECOVERED_FOR, h0 - lowest
    return math.nan, h0 - lowest


def recoverability(agent: str, wind: Wind = CALM, episodes: int = 50) -> dict[str, Any]:
    """The fraction of the agent's ends the autopilot recovers and the height it needs.
    `agent`: a shipped controller or folder, `NAME:MANOEUVRE` for one of several."""
    name, _, manoeuvre = agent.rpartition(":") if ":" in agent else (agent, "", "")
    a = load_agent(name, None, "", manoeuvre or None)
    wind_spec = wind.to_spec() if not wind.calm else None
    env = a.env.__class__(**{**a.env._kwargs, **_NOMINAL, "wind": wind_spec})
    ap = Autopilot()
    done_ok, times, lost, ends = 0, [], [], []
    for seed in range(1, episodes + 1):
        obs, _ = env.reset(seed=seed, options={"manoeuvre": a.manoeuvre} if env.multi else None)
        while True:
            obs, _, term, trunc, info = env.step(a.policy.act(obs))
            if term or trunc:
                break
        done_ok += bool(info["success"])
        ends.append({"airspeed": info["airspeed"], "pitch_deg": math.degrees(info["pitch"])})
        if info["diverged"]:
            times.append(math.nan)
            lost.append(math.nan)
            continue
        t, h = _recover(env, ap)
        times.append(t)
        lost.append(h)
    rec = [t == t for t in times]
    hl = [h for h, ok in zip(lost, rec, strict=True) if ok]
    return {"agent": agent, "manoeuvre": a.manoeuvre, "episodes": episodes,
            "wind": wind.to_spec(), "manoeuvre_success_rate": done_ok / episodes,
            "recovered_rate": sum(rec) / episodes,
            "height_needed_m": {"median": float(np.median(hl)) if hl else math.nan,
                                "max": float(np.max(hl)) if hl else math.nan},
            "time_to_trim_s": float(np.median([t for t in times if t == t])) if hl else math.nan,
            "end_airspeed_median": float(np.median([e["airspeed"] for e in ends])),
            "end_pitch_deg_median": float(np.median([e["pitch_deg"] for e in ends]))}
