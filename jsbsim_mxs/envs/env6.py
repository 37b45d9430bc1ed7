"""`jsbsim_mxs/MXS6-v0`: the MXS2 in six degrees of freedom, with manoeuvres that need them.

## Description
The 6-DoF aircraft (the published longitudinal model and the tunnel-fitted lateral one, see
docs/LATERAL.md) flying either a manoeuvre that needs the lateral axes, `roll` (an aileron roll
through a full turn inside a box; `jsbsim_mxs.envs.rewards_lateral`), or one of the four published
ones, which now also ask the policy to keep the wings level and the nose straight. Everything
else (starts, noise, wind, `air_data`, `actuator`, `max_steps`, divergence) is `MXS-v0`'s.

## Action space
`Box([-60°/s, 0, -30°, -30°], [+60°/s, 1, +30°, +30°], float32)`: the elevator *rate* and the
throttle exactly as in MXS-v0, first, so a longitudinal policy's layout carries over; then the
aileron and rudder *positions* (rad; positive aileron rolls right wing down, positive rudder
yaws the nose left). Positions, not rates, because these are what a pilot's sticks and the
servos command, and because the lateral axes answer fast (the roll mode's time constant is
0.02 s): an aileron position is in effect a roll-rate command, where a rate action would put an
integrator (and its lag) between the policy and the roll. Zero lateral actions are centred
surfaces, and with them and no sideslip this environment flies MXS-v0's flights exactly.
Finite actions outside the box are clipped to it; NaN or infinite ones raise ValueError.

## Observation space
The full 13-state `(x, y, z, u, v, w, qi, qj, qk, qw, p, q, r)` with the quaternion of the full
attitude (continuous: it stays in one hemisphere), bounded as in MXS-v0; with `air_data=True`
the airspeed, alpha and sideslip beta follow; with several `manoeuvres` a one-hot. There is no
reduced observation.

## Starts
As MXS-v0; `reset(options={"state": {...}})` also takes `v`, `p`, `r`, `phi` (bank, rad;
|pitch| <= 90 deg and no wind), `aileron` and `rudder`.

With `start="spin"` every reset draws a moment of the developed spin; with `spin_lead` L > 0
(training only, a reverse curriculum) the standard recovery (`jsbsim_mxs.flight.spin`) then flies
the first tau ~ U(0, L) s of the episode, rounded to whole steps, inside reset(), and the policy
takes over from there: the steps, height lost and reward state of the lead count as the
episode's own. The lead stops early at its first level step (`spin_recovery`'s
`terms["held"]`), so the policy always flies at least the hold; a lead that reaches the floor
is drawn again. A reset given `options["state"]` flies no lead.

## Info
MXS-v0's keys plus `aileron`, `rudder`, `beta` and `bank` (Euler roll angle, rad); for `roll`,
`terms["turned"]` is the roll angle turned so far.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from ..aero import physics
from ..aero.fits import load_fits
from ..flight.demonstrators import DEMONSTRATORS
from ..flight.sim import Simulator, Start
from ..flight.spin import developed_spin, spin_state
from ..manoeuvres import StepState
from .env import (
    _HIGH,
    _HIGH_LIST,
    _START_KEYS,
    MAX_AIRSPEED,
    MAX_ELEVATOR,
    MAX_RATE,
    STATE_NAMES,
    MXSEnv,
    _le,
    real_action,
)


def _lateral_limits() -> tuple[float, float]:
    lat = load_fits().sections.get("lateral")
    if lat is None:
        raise ValueError("MXS6-v0 needs the fits file's [lateral] table (the 6-DoF aircraft)")
    return math.radians(lat.aileron_limit_deg), math.radians(lat.rudder_limit_deg)


_LEAD_TRIES = 10


class MXS6Env(MXSEnv):
    lateral: ClassVar[bool] = True
    start_keys: ClassVar[tuple[str, ...]] = (*_START_KEYS, "v", "p", "r", "phi", "aileron",
                                             "rudder")

    def __init__(self, manoeuvre: str | None = "roll", **kwargs: Any) -> None:
        if kwargs.get("reduced_observation"):
            raise ValueError("MXS6-v0 has no reduced observation: it observes the full 13-state")
        self.max_aileron, self.max_rudder = _lateral_limits()
        super().__init__(manoeuvre, **kwargs)
        self._kwargs = {"manoeuvre": manoeuvre, **kwargs}
        self.action_space = gym.spaces.Box(
            np.array([-MAX_RATE, 0.0, -self.max_aileron, -self.max_rudder], np.float32),
            np.array([MAX_RATE, 1.0, self.max_aileron, self.max_rudder], np.float32),
            dtype=np.float32)
        self._aileron = self._rudder = 0.0

    def _core_spaces(self) -> tuple[np.ndarray, np.ndarray, list[str]]:
        # The full 13-state, and sideslip in the air data; so the sensor errors, the tail and
        # the observation space are built on this layout once.
        high = _HIGH.copy()
        names = list(STATE_NAMES)
        if self.air_data:
            high = np.concatenate([high, [MAX_AIRSPEED * 2, math.pi, math.pi / 2]])
            names += ["airspeed", "alpha", "beta"]
        low = -high
        if self.air_data:
            low[-3] = 0.0
        return low, high, names

    # --- hooks of MXS-v0 -----------------------------------------------------------------------
    def _make_simulator(self, root: str | None) -> Simulator:
        return Simulator(root, six_dof=True)

    def _start(self, options: dict[str, Any]) -> Start:
        if self.start_kind == "spin" and "state" not in options:
            # A random moment and direction of the developed spin (jsbsim_mxs.flight.spin).
            options = {**options, "state": spin_state(developed_spin(), self.np_random)}
        start = super()._start(options)
        for name, value, limit in (("aileron", start.aileron, self.max_aileron),
                                   ("rudder", start.rudder, self.max_rudder)):
            if abs(value) > limit + 1e-12:
                raise ValueError(f"options['state'] is outside the envelope: {name} "
                                 f"{value:g} rad beyond ±{limit:.6g}")
        for name in ("p", "r"):
            if abs(getattr(start, name)) > _HIGH[10]:
                raise ValueError(f"options['state'] is outside the envelope: {name} beyond "
                                 f"±{_HIGH[10]:g} rad/s")
        self._aileron, self._rudder = start.aileron, start.rudder
        return start

    def _observe(self, s: list[float], air: Any = None) -> np.ndarray:
        if not (self.multi or self.air_data or self.observe_elevator):
            return self._float32(s)
        core = list(s)
        if self.air_data:
            ua, va, wa = self.sim.air_velocity3()
            speed = math.sqrt(ua * ua + va * va + wa * wa)
            core += [speed, math.atan2(wa, ua), math.atan2(va, math.hypot(ua, wa))]
        return self._observe_tail(core)  # elevator only: aileron and rudder are the actions

    def _info(self, s: list[float], terms: dict[str, float], reason: str | None,
              diverged: bool, airspeed: float | None = None,
              pitch: float | None = None, success: bool = False,
              missed: str | None = None) -> dict[str, Any]:
        info = super()._info(s, terms, reason, diverged, airspeed, pitch, success, missed)
        info.update(aileron=self._aileron, rudder=self._rudder, beta=self.sim.beta,
                    bank=self.sim.bank)
        return info

    # --- Gymnasium API -------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        obs, info = super().reset(seed=seed, options=options)
        if not self.spin_lead or "state" in (options or {}):
            return obs, info
        for _ in range(_LEAD_TRIES):
            led = self._fly_lead(info)
            if led is not None:
                return led
            obs, info = super().reset(options=options)  # the next draw of the generator
        raise RuntimeError(f"the standard recovery's lead reached the floor {_LEAD_TRIES} "
                           f"times in a row")

    def _fly_lead(self, info: dict[str, Any]) -> tuple[np.ndarray, dict[str, Any]] | None:
        """The standard recovery's first tau ~ U(0, spin_lead) s, to its first level step (see
        the module); None if it ended the episode."""
        steps = round(self.np_random.uniform(0.0, self.spin_lead) / physics.CONTROL_DT)
        recovery = DEMONSTRATORS["standard_recovery"].start(self)  # against the spin's yaw rate
        start = {k: info[k] for k in ("wind_spec", "airframe", "latency")}
        obs, flown = self._obs.copy(), 0
        while flown < steps and not info["terms"].get("held", 0.0):
            obs, _, terminated, truncated, info = self.step(recovery(info))
            flown += 1
            if terminated or truncated:
                return None
        return obs, {**info, **start, "lead_steps": flown}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._ended:
            raise RuntimeError("the episode has ended (or never started): call reset() first")
        rate, throttle, aileron, rudder = real_action(
            action, ("elevator rate", "throttle", "aileron", "rudder"))
        if not all(map(math.isfinite, (rate, throttle, aileron, rudder))):
            raise ValueError(f"action must be finite, got {action!r}")
        rate = min(max(rate, -MAX_RATE), MAX_RATE)
        self._throttle = min(max(throttle, 0.0), 1.0)
        self._elevator = min(max(self._elevator + rate * physics.CONTROL_DT, -MAX_ELEVATOR),
                             MAX_ELEVATOR)
        self._aileron = min(max(aileron, -self.max_aileron), self.max_aileron)
        self._rudder = min(max(rudder, -self.max_rudder), self.max_rudder)
        sim = self.sim
        sim.set_controls(self._elevator, self._throttle)
        sim.set_lateral_controls(self._aileron, self._rudder)
        s = sim.step()
        self._steps += 1
        airspeed = sim.airspeed
        if not (airspeed <= MAX_AIRSPEED and all(map(_le, map(abs, s), _HIGH_LIST))):
            self._ended = True
            info = self._info(s, {}, "diverged", True)
            info["alpha"] = info["airspeed"] = info["pitch"] = float("nan")
            return self._obs.copy(), 0.0, False, True, info
        x, y, z, u, v, w = s[:6]
        pitch = sim.pitch
        ua, va, wa = sim.air_velocity3()
        out = self.rewards[self._current].step(StepState(
            x, z, u, w, pitch, s[11], math.sqrt(u * u + v * v + w * w), self._steps, ua, wa,
            math.sqrt(ua * ua + va * va + wa * wa), y, v, sim.bank, s[10], s[12],
            sim.fdm["attitude/theta-rad"]))
        truncated = not out.terminated and self._steps >= self.max_steps
        self._ended = out.terminated or truncated
        reason = out.reason if out.terminated else ("max_steps" if truncated else None)
        self._obs = self._observe(s)
        if self.render_mode == "rgb_array":
            self._history.append((float(s[0]), float(s[2])))
        return (self._obs, float(out.reward), bool(out.terminated), truncated,
                self._info(s, out.terms, reason, False, airspeed, pitch,
                           out.success and out.terminated,
                           out.missed if out.terminated else None))

    def render(self) -> str | np.ndarray | None:
        text = super().render()
        if self.render_mode == "ansi" and text is not None:
            s = self.sim.state()
            return (f"{text} y={s[1]:7.2f} bank={math.degrees(self.sim.bank):7.2f}° "
                    f"p={s[10]:6.2f} r={s[12]:6.2f} ail={math.degrees(self._aileron):6.2f}° "
                    f"rud={math.degrees(self._rudder):6.2f}°")
        return text
