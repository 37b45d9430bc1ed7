"""Fly a mission: one continuous JSBSim flight, the autopilot and the learnt controllers handing
over to each other.

The aircraft starts in JSBSim's level trim at the mission's airspeed and height and is never
reset. The autopilot (`jsbsim_mxs.control.autopilot`) flies cruise and recover segments and
holds the aircraft while a manoeuvre's engage conditions are checked; a manoeuvre segment then
flies the agent from the state reached, its observation built as its environment builds it
(position re-based to where it engages, everything else as it is) and its end and success
judged by its own manoeuvre (the env's reward code). Hand-overs are bumpless: the elevator is
one integrator whichever controller drives its rate, and the autopilot takes the throttle
where the agent left it; what changes is measured (`Transient`).

In wind, the ladder's turbulence is flown at the mission's start height (JSBSim scales
MIL-spec turbulence with height above sea level, which is the mission's ground); in calm air
the start is 1000 m up and the ground is `altitude` below it.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np

from ..aero.wind import CALM, Wind
from ..control.autopilot import Autopilot, Reading
from ..flight.sim import Simulator, is_finite
from ..flight.trim import find_trim
from ..manoeuvres import StepState
from .mission import Mission, Segment

DT = 0.01
MAX_AIRSPEED = 60.0
#: Recovered: over the last RECOVERED_FOR seconds, on average, the airspeed within 1 m/s of
#: the target, the vertical speed within 1 m/s of zero and |q| at most 0.2 rad/s. Averages,
#: so that turbulence does not hide a recovery: in the ladder's moderate turbulence the
#: autopilot's own steady cruise has |q| of 0.13 rad/s (median) and 0.5 (99th percentile).
RECOVERED = {"airspeed": 1.0, "climb_rate": 1.0, "q": 0.2}
RECOVERED_FOR = 1.0
TRANSIENT_S = 0.1
COLUMNS = ("t", "segment", "controller", "x", "height", "airspeed", "alpha", "pitch", "q",
           "elevator", "throttle", "heading")


class FlightEndedError(Exception):
    """The flight ended: the ground, a diverged state."""


@dataclass
class Transient:
    """What a hand-over changes: the elevator and throttle over its first step, the largest
    pitch-rate change within TRANSIENT_S after it (deg, deg/s, 1, deg/s)."""

    elevator_jump_deg: float = 0.0
    elevator_rate_jump_dps: float = 0.0
    throttle_jump: float = 0.0
    pitch_rate_jump_dps: float = 0.0


@dataclass
class SegmentResult:
    index: int
    kind: str
    name: str
    engaged: bool = False
    success: bool = False
    reason: str = "skipped"
    t_start: float = math.nan
    t_end: float = math.nan
    height_start: float = math.nan
    height_min: float = math.nan
    handover: Transient | None = None
    end_state: dict[str, float] = field(default_factory=dict)

    @property
    def height_lost(self) -> float:
        return self.height_start - self.height_min


class MissionFlight:
    """One episode of a mission. `fly()` returns (rows, results). `sim`: a simulator to
    reuse (default a new one; MXS-v0's flies turbulence planar); `seed`: the turbulence seed
    (1 and up)."""

    def __init__(self, mission: Mission, wind: Wind = CALM, seed: int = 1,
                 sim: Simulator | None = None) -> None:
        self.mission = mission
        if wind.turbulence is not None:  # the turbulence's ground is the mission's
            wind = replace(wind, turbulence=replace(
                wind.turbulence, height=min(max(mission.altitude, 3.0), 300.0)))
        self.wind, self.seed = wind, seed
        self.sim = sim or Simulator()
        self.ap = Autopilot()
        self.rows: list[tuple[float, ...]] = []
        self.results = [SegmentResult(s.index, s.kind, s.name) for s in mission.segments]

    # --- the aircraft ------------------------------------------------------------------------
    def _start(self) -> None:
        sim = self.sim
        trim = find_trim(sim, self.mission.airspeed)
        sim.reload()  # a fresh JSBSim per episode: it seeds its turbulence at load
        self.s = sim.reset(trim.start(), self.wind, self.seed if self.wind.turbulence else 0)
        self.elevator, self.rate, self.throttle = trim.elevator, 0.0, trim.throttle
        self.ap.engage(trim.elevator, trim.throttle, self.mission.airspeed,
                       self.mission.altitude)
        self.t, self.controller = 0.0, 0

    @property
    def height(self) -> float:
        return self.mission.altitude - self.s[2]

    def _air(self) -> tuple[float, float]:
        return self.sim.air_velocity(self.s)

    def _advance(self, seg: Segment, elevator: float, rate: float, throttle: float) -> None:
        """One 0.01 s step with these controls, recorded; raises at the ground or on divergence."""
        self.elevator, self.rate, self.throttle = elevator, rate, throttle
        sim = self.sim
        sim.set_controls(elevator, throttle)
        self.s = sim.step()
        self.t += DT
        psi = math.remainder(sim.fdm["attitude/psi-rad"], 2 * math.pi)
        self.rows.append((self.t, seg.index, self.controller, self.s[0], self.height,
                          sim.airspeed, sim.alpha, sim.pitch, self.s[11], elevator, throttle,
                          psi))
        r = self.results[seg.index]
        r.height_min = min(r.height_min, self.height) if r.height_min == r.height_min \
            else self.height
        if not (is_finite(self.s) and sim.airspeed <= MAX_AIRSPEED):
            raise FlightEndedError("diverged")
        if self.height <= 0.0:
            raise FlightEndedError(f"hit the ground at x = {self.s[0]:.1f} m")

    def _ap_step(self, seg: Segment) -> None:
        sim = self.sim
        e, rate, thr = self.ap.step(Reading(sim.airspeed, sim.alpha, sim.pitch_unwrapped,
                                            self.s[11], self.height))
        self._advance(seg, e, rate, thr)

    def _hand_over(self, seg: Segment, controller: int) -> None:
        """Note the controls before the first step of the new controller."""
        self.controller = controller
        self._before = (self.elevator, self.rate, self.throttle, self.s[11], len(self.rows))

    def _transient(self) -> Transient:
        e0, r0, t0, q0, i = self._before
        rows = self.rows[i:i + round(TRANSIENT_S / DT)]
        if not rows:
            return Transient()
        first = rows[0]
        rate_new = (first[9] - e0) / DT
        return Transient(math.degrees(abs(first[9] - e0)), math.degrees(abs(rate_new - r0)),
                         abs(first[10] - t0),
                         math.degrees(max(abs(row[8] - q0) for row in rows)))

    def _end_state(self) -> dict[str, float]:
        sim = self.sim
        return {"airspeed": sim.airspeed, "pitch_deg": math.degrees(sim.pitch),
                "q": self.s[11], "height": self.height, "x": self.s[0]}

    # --- the segments ------------------------------------------------------------------------
    def _take_over(self, seg: Segment, airspeed: float, altitude: float) -> None:
        """The autopilot flies from here: bumpless from an agent, retargeted otherwise."""
        if self.controller != 0:
            self._hand_over(seg, 0)
            self.ap.engage(self.elevator, self.throttle, airspeed, altitude)
        else:
            self.ap.airspeed_ref, self.ap.altitude_ref = airspeed, altitude

    def _cruise(self, seg: Segment, r: SegmentResult) -> None:
        self._take_over(seg, seg.airspeed, seg.altitude or self.ap.altitude_ref)
        t0 = self.t
        while True:
            if seg.until_x is not None and self.s[0] >= seg.until_x:
                r.success, r.reason = True, f"reached x = {seg.until_x:g} m"
                return
            if seg.until_time is not None and self.t - t0 >= seg.until_time - 1e-9:
                r.success, r.reason = True, f"held for {seg.until_time:g} s"
                return
            if self.t - t0 >= seg.timeout:
                r.reason = f"timed out after {seg.timeout:g} s at x = {self.s[0]:.1f} m"
                return
            self._ap_step(seg)

    def _conditions(self, seg: Segment) -> str | None:
        """Why the manoeuvre cannot engage now (None: it can)."""
        sim = self.sim
        ua, wa = self._air()
        now = {"airspeed": sim.airspeed, "alpha": math.atan2(wa, ua), "pitch": sim.pitch,
               "q": self.s[11]}
        for key, (lo, hi) in seg.engage.items():
            if not lo <= now[key] <= hi:
                unit = "m/s" if key == "airspeed" else "rad/s" if key == "q" else "rad"
                return f"{key} {now[key]:.4g} {unit} outside [{lo:.4g}, {hi:.4g}]"
        if seg.box[1][1] >= self.height:
            return (f"its box reaches {seg.box[1][1]:g} m down, {self.height:.1f} m above the "
                    "ground")
        return None

    def _observe(self, seg: Segment, origin: tuple[float, float]) -> np.ndarray:
        """The agent's observation, by name, as its environment builds it."""
        s = self.s
        ua, wa = self._air()
        values = {n: s[i] for i, n in enumerate(("x", "y", "z", "u", "v", "w", "qi", "qj", "qk",
                                                  "qw", "p", "q", "r"))}
        values["x"], values["z"] = s[0] - origin[0], s[2] - origin[1]
        values["airspeed"] = math.sqrt(ua * ua + s[4] * s[4] + wa * wa)
        values["alpha"] = math.atan2(wa, ua)
        want = seg.agent.manoeuvre
        return np.array([values[n] if not n.startswith("is_") else float(n[3:] == want)
                         for n in seg.agent.env.observation_names], np.float32)

    def _manoeuvre(self, seg: Segment, r: SegmentResult) -> None:
        waited = 0.0
        while (why := self._conditions(seg)) is not None:
            if waited >= seg.wait - 1e-9:
                r.reason = f"not engaged after {waited:g} s: {why}"
                return
            self._ap_step(seg)
            waited += DT
        r.engaged, agent = True, seg.agent
        origin = (self.s[0], self.s[2])
        (xlo, xhi), (zlo, zhi) = seg.box
        ctl = agent.policy.controller(self.elevator)
        m = agent.env.rewards[agent.manoeuvre]
        m.reset()
        self._hand_over(seg, 1)
        for n in range(1, agent.env.max_steps + 1):
            e, rate, thr = ctl.step(self._observe(seg, origin))
            self._advance(seg, e, rate, thr)
            if n == 1:
                r.handover = self._transient()
            s, ua, wa = self.s, *self._air()
            x, z = s[0] - origin[0], s[2] - origin[1]
            out = m.step(StepState(x, z, s[3], s[5], self.sim.pitch, s[11],
                                   math.sqrt(s[3] ** 2 + s[4] ** 2 + s[5] ** 2), n, ua, wa,
                                   math.sqrt(ua * ua + s[4] ** 2 + wa * wa)))
            if not (xlo <= x <= xhi and zlo <= z <= zhi):
                r.reason = f"left its box at x = {x:.1f} m, z = {z:.1f} m"
                return
            if out.terminated:
                r.success = bool(out.success)
                r.reason = f"{out.reason}" + ("" if out.success else ", missed: "
                                              + (out.missed or "a limit"))
                return
        r.reason = f"max_steps ({agent.env.max_steps})"

    def _recover(self, seg: Segment, r: SegmentResult) -> None:
        target = seg.altitude if seg.altitude is not None else self.height
        came_from_agent = self.controller != 0
        self._take_over(seg, seg.airspeed, target)
        t0, first, window = self.t, True, []
        n = round(RECOVERED_FOR / DT)
        while self.t - t0 < seg.timeout - 1e-9:
            h = self.height
            self._ap_step(seg)
            if first and came_from_agent:
                r.handover, first = self._transient(), False
            window = [*window[1 - n:], (self.sim.airspeed - seg.airspeed,
                                        (self.height - h) / DT, abs(self.s[11]))]
            mean = np.mean(window, axis=0)
            if (len(window) == n and abs(mean[0]) <= RECOVERED["airspeed"]
                    and abs(mean[1]) <= RECOVERED["climb_rate"] and mean[2] <= RECOVERED["q"]):
                r.success = True
                r.reason = f"trimmed level flight after {self.t - t0 - RECOVERED_FOR:.2f} s"
                return
        r.reason = f"not trimmed within {seg.timeout:g} s"

    def fly(self) -> tuple[np.ndarray, list[SegmentResult]]:
        self._start()
        run = {"cruise": self._cruise, "manoeuvre": self._manoeuvre, "recover": self._recover}
        for seg in self.mission.segments:
            r = self.results[seg.index]
            r.t_start, r.height_start, r.reason = self.t, self.height, "flying"
            r.engaged = seg.kind != "manoeuvre"  # the autopilot's segments always engage
            try:
                run[seg.kind](seg, r)
            except FlightEndedError as exc:
                r.success, r.reason = False, str(exc)
                r.t_end, r.end_state = self.t, self._end_state()
                break
            r.t_end, r.end_state = self.t, self._end_state()
            if r.height_min != r.height_min:  # nothing flown (engaged at once, ended at once)
                r.height_min = self.height
        return np.array(self.rows).reshape(-1, len(COLUMNS)), self.results


def result_dict(r: SegmentResult) -> dict[str, Any]:
    d = asdict(r)
    d["height_lost"] = r.height_lost
    return d
