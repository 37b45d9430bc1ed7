"""`jsbsim_mxs/MXS-v0`: the MXS2 high-alpha manoeuvres as a Gymnasium environment on JSBSim.

## Description
The FMS MXS2 (1.2 kg aerobatic UAV) flies in the vertical plane from trimmed level flight, and
the agent must fly a manoeuvre in confined space: a constrained `descent` (optionally through
waypoints), a transition to `hover`, a `turnaround` or a `climb`. JSBSim, through
`jsbsim_mxs.sim.Simulator`, is the only physics.

## Action space
`Box([-60°/s, 0], [+60°/s, 1], float32)`: an elevator *rate* (rad/s, positive trailing edge up,
i.e. nose up) and the throttle. Each 0.01 s step the elevator moves by rate × 0.01 s and is held
within ±30°; the throttle is set directly. Finite actions outside the box are clipped to it; NaN
or infinite actions raise `ValueError`.

## Observation space
`Box(float32)` of the 13-state `(x, y, z, u, v, w, qi, qj, qk, qw, p, q, r)`: world
north-east-down position from the start (m, z down), body velocities (m/s), world-to-body
quaternion (continuous through loops) and body rates (rad/s), bounded by ±1000 m, ±100 m/s,
±1 and ±50 rad/s (a state beyond them counts as diverged). With `reduced_observation=True`
the 7-state `(x, z, u, w, qj, qw, q)`. With several `manoeuvres`, a one-hot of the demanded one
is appended (in the order given). A seeded reset restarts the alternation at the first.

## Rewards and ends
As `jsbsim_mxs.rewards` documents, exactly as published: sparse end rewards (descent: depth
scaled by energy, climb-back and pitch; hover: 110 + z on reaching hover, else a closeness score
at `hover_steps`; turnaround: 1 + a bonus for speed and height kept; climb: height + 10, -100
below 7 m/s), -1000 for the descent's limits, plus the descent's per-step waypoint term.
`terminated` is a manoeuvre's own end; `truncated` is the cut at `max_steps` (1000 = 10 s, reward
of that step as usual) or a diverged state (non-finite, outside the observation bounds, or
airspeed above 60 m/s, the model's validity): then `info["diverged"]` is True, reward 0 and
the last finite observation is returned.

## Starts
`start="published"` (default): the published level-flight trim at `airspeed` (15 m/s), as the
paper's episodes began; `start="trim"`: the JSBSim model's true trim at `airspeed` (10–25 m/s).
Start noise, drawn uniformly within ± the given half-ranges from the env's seeded generator:
`airspeed_noise` (m/s) on the start airspeed; `alpha_noise` (rad), the published run G form,
rotates the body velocity with the attitude left at trim (α = trim α + n, flight path −n);
`gamma_noise` (rad) instead keeps α at trim and moves the pitch (flight path +γ).
`reset(options={"state": {...}})` starts from a given state (`u, w, theta, q, elevator,
throttle`) with position re-based to zero (for linking manoeuvres); `options={"manoeuvre": m}`
picks the demanded manoeuvre in multi-manoeuvre mode (otherwise episodes alternate).

## Info
`alpha`, `airspeed`, `pitch`, `elevator`, `throttle`, `manoeuvre`, `steps`, `terms` (the
reward's terms), `end_reason` (None while flying, else why it ended), `diverged` and `success`
(False while flying; at the end, whether the manoeuvre was done, as `jsbsim_mxs.rewards` and
MANOEUVRES.md "Success" define it; a cut or diverged episode never succeeds).
"""

from __future__ import annotations

import math
import operator
from collections.abc import Sequence
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from . import physics
from .fits import load_fits
from .manoeuvres import Manoeuvre, StepState, build_manoeuvres
from .sim import Simulator, Start

MAX_RATE = math.radians(60.0)
MAX_ELEVATOR = math.radians(30.0)
MAX_AIRSPEED = 60.0
# Observation bounds: beyond them the model is meaningless, and the env calls it diverged.
MAX_POSITION = 1000.0   # m; 10 s at 60 m/s is 600 m
MAX_VELOCITY = 100.0    # m/s per body component
MAX_RATE_BODY = 50.0    # rad/s
_HIGH = np.array([MAX_POSITION] * 3 + [MAX_VELOCITY] * 3 + [1.0] * 4 + [MAX_RATE_BODY] * 3)
_HIGH_LIST = _HIGH.tolist()
_le = operator.le
REDUCED = (0, 2, 3, 5, 7, 9, 11)  # x, z, u, w, qj, qw, q within the 13-state


class MXSEnv(gym.Env):
    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["ansi", "rgb_array"], "render_fps": 100}

    def __init__(self, manoeuvre: str | None = "descent", *,
                 manoeuvres: Sequence[str] | None = None, reduced_observation: bool = False,
                 start: str = "published", airspeed: float = 15.0, airspeed_noise: float = 0.0,
                 alpha_noise: float = 0.0, gamma_noise: float = 0.0, max_steps: int = 1000,
                 render_mode: str | None = None,
                 root: str | None = None, **reward_params: Any) -> None:
        # Names, "module:Class" or "file.py:Class" specs, or classes (jsbsim_mxs.manoeuvres).
        self.rewards: dict[str, Manoeuvre] = build_manoeuvres(
            tuple(manoeuvres) if manoeuvres else (manoeuvre,), reward_params)
        names = tuple(self.rewards)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']}")
        if start not in ("published", "trim"):
            raise ValueError(f"start must be 'published' or 'trim', got {start!r}")
        for label, v in (("airspeed_noise", airspeed_noise), ("alpha_noise", alpha_noise),
                         ("gamma_noise", gamma_noise)):
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{label} must be a finite number >= 0, got {v!r}")
        if int(max_steps) < 1:
            raise ValueError(f"max_steps must be >= 1, got {max_steps!r}")
        self.manoeuvre_names = names
        self.multi = manoeuvres is not None and len(names) > 0 and bool(manoeuvres)
        self.reduced = bool(reduced_observation)
        self.max_steps = int(max_steps)
        self.render_mode = render_mode
        self.airspeed_noise = float(airspeed_noise)
        self.alpha_noise, self.gamma_noise = float(alpha_noise), float(gamma_noise)

        self.sim = Simulator(root)
        if start == "trim":
            from .trim import find_trim

            t = find_trim(self.sim, airspeed)
            self._trim = (t.alpha, t.elevator, t.throttle)
        else:
            p = load_fits().published_trim(airspeed)
            self._trim = (math.radians(p.alpha_deg), math.radians(p.elevator_deg), p.throttle)
        self.airspeed = float(airspeed)
        self.start_kind = start

        high = _HIGH[list(REDUCED)] if self.reduced else _HIGH
        low = -high
        if self.multi:
            low = np.concatenate([low, np.zeros(len(names))])
            high = np.concatenate([high, np.ones(len(names))])
        self.observation_space = gym.spaces.Box(low.astype(np.float32), high.astype(np.float32),
                                                dtype=np.float32)
        n_obs = len(high)
        self.action_space = gym.spaces.Box(np.array([-MAX_RATE, 0.0], np.float32),
                                           np.array([MAX_RATE, 1.0], np.float32), dtype=np.float32)
        self._episodes = 0
        self._current = names[0]
        self._elevator = self._throttle = 0.0
        self._steps = 0
        self._obs = np.zeros(n_obs, np.float32)
        self._history: list[tuple[float, float]] = []

    # --- helpers -----------------------------------------------------------------------------
    def _observe(self, s: list[float]) -> np.ndarray:
        if not (self.reduced or self.multi):
            return np.array(s, dtype=np.float32)
        core = [s[i] for i in REDUCED] if self.reduced else list(s)
        if self.multi:
            core += [1.0 if n == self._current else 0.0 for n in self.manoeuvre_names]
        return np.array(core, dtype=np.float32)

    def _info(self, s: list[float], terms: dict[str, float], reason: str | None,
              diverged: bool, airspeed: float | None = None,
              pitch: float | None = None, success: bool = False) -> dict[str, Any]:
        sim = self.sim
        return {"alpha": sim.alpha, "airspeed": sim.airspeed if airspeed is None else airspeed,
                "pitch": sim.pitch if pitch is None else pitch,
                "elevator": self._elevator, "throttle": self._throttle,
                "manoeuvre": self._current, "steps": self._steps, "terms": terms,
                "end_reason": reason, "diverged": diverged, "success": success}

    def _start(self, options: dict[str, Any]) -> Start:
        if "state" in options:
            st = dict(options["state"])
            allowed = {"u", "w", "theta", "q", "elevator", "throttle"}
            bad = set(st) - allowed
            if bad or not {"u", "w", "theta"} <= set(st):
                raise ValueError(f"options['state'] needs u, w, theta (and optionally q, "
                                 f"elevator, throttle); got {sorted(st)}")
            values = {k: float(v) for k, v in st.items()}
            if not all(math.isfinite(v) for v in values.values()):
                raise ValueError(f"options['state'] has a non-finite value: {values}")
            values.setdefault("elevator", self._trim[1])
            values.setdefault("throttle", self._trim[2])
            values["elevator"] = min(max(values["elevator"], -MAX_ELEVATOR), MAX_ELEVATOR)
            values["throttle"] = min(max(values["throttle"], 0.0), 1.0)
            return Start(**values)
        alpha, elevator, throttle = self._trim
        v, n_alpha, gamma = self.airspeed, 0.0, 0.0
        rng = self.np_random
        # Drawn in this order (airspeed, angle), as the published code drew its two numbers.
        if self.airspeed_noise > 0:
            v += float(rng.uniform(-self.airspeed_noise, self.airspeed_noise))
        if self.alpha_noise > 0:
            n_alpha = float(rng.uniform(-self.alpha_noise, self.alpha_noise))
        if self.gamma_noise > 0:
            gamma = float(rng.uniform(-self.gamma_noise, self.gamma_noise))
        # alpha_noise (published run G): the body velocity is rotated, the attitude stays at
        # trim, so alpha = trim + n and the flight path = -n. gamma_noise: the velocity stays
        # along the body at trim alpha and the pitch moves, so the flight path = +gamma.
        a = alpha + n_alpha
        return Start(v * math.cos(a), v * math.sin(a), alpha + gamma,
                     elevator=elevator, throttle=throttle)

    # --- Gymnasium API -----------------------------------------------------------------------
    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        if seed is not None:
            # A seeded reset restarts the alternation and JSBSim itself, so it reproduces the
            # same trajectory bit for bit whatever was flown before.
            self._episodes = 0
            self.sim.reload()
        options = options or {}
        if "manoeuvre" in options:
            if options["manoeuvre"] not in self.manoeuvre_names:
                raise ValueError(f"manoeuvre {options['manoeuvre']!r} is not one of "
                                 f"{self.manoeuvre_names}")
            self._current = options["manoeuvre"]
        else:
            self._current = self.manoeuvre_names[self._episodes % len(self.manoeuvre_names)]
        self._episodes += 1
        start = self._start(options)
        s = self.sim.reset(start)
        self._elevator, self._throttle = start.elevator, start.throttle
        self._steps = 0
        self.rewards[self._current].reset()
        self._obs = self._observe(s)
        self._history = [(0.0, 0.0)]
        return self._obs.copy(), self._info(s, {}, None, False)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        try:
            if type(action) is np.ndarray and action.shape == (2,):  # what SB3 and Gymnasium pass
                rate, throttle = float(action[0]), float(action[1])
            else:
                rate, throttle = (float(v) for v in np.ravel(action))
        except (TypeError, ValueError):
            raise ValueError(f"action must be 2 numbers (elevator rate, throttle), "
                             f"got {action!r}") from None
        if not (math.isfinite(rate) and math.isfinite(throttle)):
            raise ValueError(f"action must be finite, got {action!r}")
        rate = min(max(rate, -MAX_RATE), MAX_RATE)
        self._throttle = min(max(throttle, 0.0), 1.0)
        self._elevator = min(max(self._elevator + rate * physics.CONTROL_DT, -MAX_ELEVATOR),
                             MAX_ELEVATOR)
        sim = self.sim
        sim.set_controls(self._elevator, self._throttle)
        s = sim.step()
        self._steps += 1
        airspeed = sim.airspeed
        # Plain comparisons, which NaN fails too. The quaternion is sin/cos of the pitch, so a
        # finite pitch rate and position cover it.
        if not (airspeed <= MAX_AIRSPEED
                and all(map(_le, map(abs, s), _HIGH_LIST))):
            info = self._info(s, {}, "diverged", True)
            info["alpha"] = info["airspeed"] = info["pitch"] = float("nan")
            return self._obs.copy(), 0.0, False, True, info
        x, _, z, u, v, w = s[:6]
        pitch = sim.pitch
        out = self.rewards[self._current].step(
            StepState(x, z, u, w, pitch, s[11], math.sqrt(u * u + v * v + w * w), self._steps))
        truncated = not out.terminated and self._steps >= self.max_steps
        reason = out.reason if out.terminated else ("max_steps" if truncated else None)
        self._obs = self._observe(s)
        if self.render_mode == "rgb_array":
            self._history.append((float(s[0]), float(s[2])))
        # _observe builds a new array each step, so no copy is needed.
        return (self._obs, float(out.reward), bool(out.terminated), truncated,
                self._info(s, out.terms, reason, False, airspeed, pitch,
                           out.success and out.terminated))

    def render(self) -> str | np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='ansi' or "
                            "'rgb_array' to gymnasium.make")
            return None
        s = self.sim.state()
        if self.render_mode == "ansi":
            return (f"t={self._steps * physics.CONTROL_DT:5.2f}s {self._current} "
                    f"x={s[0]:7.2f} z={s[2]:7.2f} u={s[3]:6.2f} w={s[5]:6.2f} "
                    f"pitch={math.degrees(self.sim.pitch):7.2f}° "
                    f"alpha={math.degrees(self.sim.alpha):7.2f}° q={s[11]:6.2f} "
                    f"elev={math.degrees(self._elevator):6.2f}° thr={self._throttle:4.2f}")
        from .plots import render_frame

        return render_frame(float(s[0]), float(s[2]), self.sim.pitch,
                            history=np.array(self._history[-500:]))
