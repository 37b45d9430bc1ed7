"""`jsbsim_mxs/MXS-v0`: the MXS2 high-alpha manoeuvres as a Gymnasium environment on JSBSim.

## Description
The FMS MXS2 (1.2 kg aerobatic UAV) flies in the vertical plane from trimmed level flight, and
the agent must fly a manoeuvre in confined space: a constrained `descent` (optionally through
waypoints), a transition to `hover`, a `turnaround` or a `climb`. JSBSim, through
`jsbsim_mxs.flight.sim.Simulator`, is the only physics.

## Action space
`Box([-60°/s, 0], [+60°/s, 1], float32)`: an elevator *rate* (rad/s, positive trailing edge up,
i.e. nose up) and the throttle. Each 0.01 s step the elevator moves by rate × 0.01 s and is held
within ±30°; the throttle is set directly. Finite actions outside the box are clipped to it; NaN
or infinite actions, and anything but two real numbers (shape (2,), no bool/complex/str), raise
`ValueError`; stepping after an episode ended (or before the first reset) raises `RuntimeError`.

## Observation space
`Box(float32)` of the 13-state `(x, y, z, u, v, w, qi, qj, qk, qw, p, q, r)`: world
north-east-down position from the start (m, z down), body velocities (m/s), world-to-body
quaternion (continuous through loops) and body rates (rad/s), bounded by ±1000 m, ±100 m/s,
±1 and ±50 rad/s (a state beyond them counts as diverged). With `reduced_observation=True`
the 7-state `(x, z, u, w, qj, qw, q)`. Body velocities are ground-relative. `air_data=True`
appends `(airspeed, alpha)` (m/s, rad; air-relative, what a pitot and a vane measure), which
wind separates from the body velocities; `wind_estimate=τ` (with air data) then appends
`(wind_north, wind_down)`, the wind a flight computer estimates from those sensed elements
(ground minus air velocity in north-down axes, low-passed with time constant τ s);
`observe_elevator=True` then appends the elevator deflection (rad) as applied, the integral of
the rate actions, which the state does not show (no sensor error: the computer's own sum).
With several `manoeuvres`, a one-hot of the demanded one is appended last (in the order
given). A seeded reset restarts the alternation at the first.
`env.observation_names` lists the elements in order.

## Rewards and ends
As `jsbsim_mxs.envs.rewards` documents, exactly as published: sparse end rewards (descent: depth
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
picks the demanded manoeuvre in multi-manoeuvre mode (otherwise episodes alternate). Starts
are air-relative: the published start is 15 m/s of airspeed at trim α whatever the wind. Any
other option key, or a state outside the envelope (airspeed above 60 m/s, |q| above 50 rad/s,
elevator beyond ±30°, throttle outside 0..1), raises `ValueError`.

## Wind
`wind=SPEC` (every episode) or `reset(options={"wind": SPEC})` (that episode only): steady wind,
JSBSim's 1-cosine gust and JSBSim's MIL-spec turbulence, as `jsbsim_mxs.aero.wind` documents, e.g.
`{"steady": {"north": -3.0}, "turbulence": {"model": "dryden", "severity": "light"}}` (north
−3 is a 3 m/s headwind). `wind_randomisation=RANGES` draws a new wind at every reset from the
env's seeded generator, e.g. `{"steady": {"north": [-3, 3], "down": [-1, 1]}, "gust":
{"probability": 0.5, "down": [-2, 2], "start": [0.5, 4]}, "turbulence": {"severity": ["none",
"light", "moderate"]}}`. The turbulence stream is seeded from the same generator, so a seeded
reset reproduces it bit for bit. The failure limits on body velocity (descent `u > u_lim`,
`u < 0`; climb `u < 7`) and the divergence above 60 m/s read air-relative velocity; positions
and the other reward terms stay in the ground frame (the confined space is fixed to the
ground); the descent's energy ratio `k` reads airspeed (see `jsbsim_mxs.envs.rewards`).
`actuator=True` routes the elevator through the aircraft's servo model (lag and rate limit).

## Uncertainty
The airframe, the controls and the sensors can be imperfect (`jsbsim_mxs.envs.options`
declares each option; all default to the model itself, which flies as before, bit for bit):
`airframe={"mass": 1.1, "cg_x": 0.01, "lift": 0.9, ...}` (factors, CG in m aft; JSBSim's own
mass-balance point masses and scale properties carry them, `jsbsim_mxs.aero.airframe`) or
`airframe_randomisation={"mass": [0.9, 1.1], ...}` drawn per episode; `latency=k` control
periods between choosing an action and applying it (or `[lo, hi]` drawn per episode; the
pending actions at the start hold the elevator and the start throttle); `sensor_noise` and
`sensor_bias`, multiples of the typical small-UAV errors (`options.SENSOR_TYPICAL`), add
Gaussian noise per step and a bias per episode to every observation element (not the one-hot;
the rewards and `info` read the true state); `condition="outdoor"` sets them all with the wind
(`options.CONDITIONS`). The reset's info reports the episode's `airframe` (its terms that
differ from nominal) and `latency`.

## Info
`alpha`, `airspeed`, `pitch`, `elevator`, `throttle`, `manoeuvre`, `steps`, `terms` (the
reward's terms), `end_reason` (None while flying, else why it ended), `diverged` and `success`
(False while flying; at the end, whether the manoeuvre was done, as `jsbsim_mxs.envs.rewards` and
MANOEUVRES.md "Success" define it; a cut or diverged episode never succeeds), `missed` (at an
end that broke no limit yet did not succeed, which part of the success test failed, e.g.
"dropped 6.2 m < 10 m"; else None) and `wind` (the
total wind (north, down) in m/s at the aircraft); the reset's info also has `wind_spec`, the
episode's wind as a spec.

## Pickling
A pickled env is rebuilt from its constructor arguments: a fresh env, without the episode in
flight or the generator's state. `env.dt` is the control period, 0.01 s.

Length: one room, the environment, whose manual above is a sixth of it: construction from the
options, starts, observation and sensors, step; the rewards are the manoeuvres' own modules.
"""

from __future__ import annotations

import math
import operator
from collections import deque
from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from ..aero import physics
from ..aero.airframe import Airframe
from ..aero.fits import FitsError, load_fits
from ..aero.wind import Wind, WindRanges, parse_wind
from ..flight.sim import Simulator, Start
from ..manoeuvres import Manoeuvre, StepState, build_manoeuvres
from . import options as opts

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
STATE_NAMES = ("x", "y", "z", "u", "v", "w", "qi", "qj", "qk", "qw", "p", "q", "r")
_RESET_OPTIONS = ("state", "manoeuvre", "wind")
_START_KEYS = ("u", "w", "theta", "q", "elevator", "throttle")
MAX_ANGLE_NOISE = opts.MAX_ANGLE_NOISE
AIRSPEED_RANGE = opts.AIRSPEED_RANGE
# Sensor noise in blocks of steps, 16 then doubling to 256 (one generator call per block; the
# stream is sequential, so block sizes do not change the values drawn).
_NOISE_BLOCKS = (16, 256)
_REAL_KINDS = "fiu"  # numpy dtype kinds accepted in actions: float, signed and unsigned int


def _real(name: str, value: Any) -> float:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer,
                                                                     np.floating)):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return v


def _checked_start(render_mode: str | None, start: str, airspeed: float, airspeed_noise: float,
                   alpha_noise: float, gamma_noise: float, max_steps: int, lateral: bool
                   ) -> tuple[str | None, str, float, dict[str, float], int]:
    """Every start option's own rule (jsbsim_mxs.envs.options; `lateral`: the 6-DoF env's), then
    the airspeed noise within the range where the trims exist."""
    o = opts.BY_NAME
    render_mode = o["render_mode"].check(render_mode)
    start = opts.start_for(o["start"].check(start), lateral)
    noises = {k: o[k].check(v) for k, v in (("airspeed_noise", airspeed_noise),
                                            ("alpha_noise", alpha_noise),
                                            ("gamma_noise", gamma_noise))}
    max_steps = o["max_steps"].check(max_steps)
    if start == "published":
        airspeed = _real("airspeed", airspeed)  # any published trim point, else a clear no
    else:
        airspeed = o["airspeed"].check(airspeed)
    lo, hi = AIRSPEED_RANGE
    dv = noises["airspeed_noise"]
    if not lo <= airspeed - dv <= airspeed + dv <= hi:
        raise ValueError(f"airspeed {airspeed:g} ± airspeed_noise {dv:g} must stay within "
                         f"{lo:g}..{hi:g} m/s")
    return render_mode, start, airspeed, noises, max_steps


def real_action(action: Any, names: tuple[str, ...]) -> tuple[float, ...]:
    """The action as floats, one per name; anything but that many real numbers is a ValueError
    (non-finite values are the caller's to refuse)."""
    n = len(names)
    if type(action) is np.ndarray and action.shape == (n,) and action.dtype.kind in _REAL_KINDS:
        return tuple(map(float, action.tolist()))  # what SB3 and Gymnasium pass
    if isinstance(action, np.ndarray):
        ok = action.shape == (n,) and action.dtype.kind in _REAL_KINDS
    else:
        ok = (isinstance(action, (list, tuple)) and len(action) == n
              and all(isinstance(v, (int, float, np.integer, np.floating))
                      and not isinstance(v, (bool, np.bool_)) for v in action))
    if not ok:
        raise ValueError(f"action must be {n} real numbers ({', '.join(names)}), got {action!r}")
    return tuple(float(v) for v in action)


class MXSEnv(gym.Env):
    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["ansi", "rgb_array"], "render_fps": 100}
    # What a subclass (the 6-DoF env) may extend: the keys a start state takes.
    start_keys: ClassVar[tuple[str, ...]] = _START_KEYS
    # Whether the aircraft flies the lateral axes (MXS6-v0), which manoeuvres like `roll` need.
    lateral: ClassVar[bool] = False

    def __init__(self, manoeuvre: str | None = "descent", *,
                 manoeuvres: Sequence[str] | None = None, reduced_observation: bool = False,
                 start: str = "published", airspeed: float = 15.0, airspeed_noise: float = 0.0,
                 alpha_noise: float = 0.0, gamma_noise: float = 0.0, max_steps: int = 1000,
                 wind: Mapping[str, Any] | None = None,
                 wind_randomisation: Mapping[str, Any] | None = None, air_data: bool = False,
                 actuator: bool = False, airframe: Mapping[str, Any] | None = None,
                 airframe_randomisation: Mapping[str, Any] | None = None,
                 latency: int | Sequence[int] = 0, sensor_noise: float = 0.0,
                 sensor_bias: float = 0.0, condition: str = "", spin_lead: float = 0.0,
                 wind_estimate: float = 0.0, observe_elevator: bool = False,
                 render_mode: str | None = None,
                 root: str | None = None, **reward_params: Any) -> None:
        # Everything needed to rebuild this env (pickling, subprocess workers).
        self._kwargs: dict[str, Any] = {
            "manoeuvre": manoeuvre, "manoeuvres": manoeuvres,
            "reduced_observation": reduced_observation, "start": start, "airspeed": airspeed,
            "airspeed_noise": airspeed_noise, "alpha_noise": alpha_noise,
            "gamma_noise": gamma_noise, "max_steps": max_steps, "wind": wind,
            "wind_randomisation": wind_randomisation, "air_data": air_data,
            "actuator": actuator, "render_mode": render_mode, "root": root, **reward_params}
        # The uncertainty options enter _kwargs only when set, so older pickles and the
        # kwargs reported for nominal envs stay as they were.
        for key, value in (("airframe", airframe),
                           ("airframe_randomisation", airframe_randomisation),
                           ("latency", latency), ("sensor_noise", sensor_noise),
                           ("sensor_bias", sensor_bias), ("condition", condition),
                           ("spin_lead", spin_lead), ("wind_estimate", wind_estimate),
                           ("observe_elevator", observe_elevator)):
            if value not in (None, 0, 0.0, "", {}):
                self._kwargs[key] = value
        named = opts.expand_condition({
            "condition": opts.BY_NAME["condition"].check(condition),
            "wind_randomisation": wind_randomisation or {},
            "airframe_randomisation": airframe_randomisation or {}, "latency": latency,
            "sensor_noise": sensor_noise, "sensor_bias": sensor_bias})
        wind_randomisation = named["wind_randomisation"] or None
        names = self._build_manoeuvres(manoeuvre, manoeuvres, reward_params)
        render_mode, start, airspeed, noises, max_steps = _checked_start(
            render_mode, start, airspeed, airspeed_noise, alpha_noise, gamma_noise, max_steps,
            self.lateral)
        o = opts.BY_NAME
        self.manoeuvre_names = names
        self.multi = manoeuvres is not None
        self.reduced = o["reduced_observation"].check(reduced_observation)
        self.air_data = o["air_data"].check(air_data)
        self.wind_tau = o["wind_estimate"].check(wind_estimate)
        if self.wind_tau and not (self.air_data and not self.lateral):
            raise ValueError("wind_estimate needs air_data = true and MXS-v0 (it estimates the "
                             "wind in the vertical plane from the sensed air data)")
        self.observe_elevator = o["observe_elevator"].check(observe_elevator)
        self.actuator = o["actuator"].check(actuator)
        self.max_steps = int(max_steps)
        self.dt = physics.CONTROL_DT
        self.render_mode = render_mode
        self.airspeed_noise = noises["airspeed_noise"]
        self.alpha_noise, self.gamma_noise = noises["alpha_noise"], noises["gamma_noise"]
        self.wind: Wind = parse_wind(wind, "wind")
        self.wind_ranges = (None if wind_randomisation is None
                            else WindRanges(wind_randomisation, "wind_randomisation"))
        self._init_uncertainty(airframe, named)
        self.sim = self._make_simulator(root)
        self._trim = self._start_trim(start, airspeed)
        self.airspeed = airspeed
        self.start_kind = start
        self.spin_lead = o["spin_lead"].check(spin_lead)
        if self.spin_lead and start != "spin":
            raise ValueError(f"spin_lead {self.spin_lead:g} needs start 'spin' (the lead is the "
                             f"standard spin recovery)")
        self._init_spaces(names)
        self._episodes = 0
        self._current = names[0]
        self._elevator = self._throttle = 0.0
        self._steps = 0
        self._ended = True  # step() needs a reset() first
        self._obs = np.zeros(self.observation_space.shape[0], np.float32)
        self._history: list[tuple[float, float]] = []

    def _build_manoeuvres(self, manoeuvre: str | None, manoeuvres: Sequence[str] | None,
                          reward_params: dict[str, Any]) -> tuple[str, ...]:
        """The manoeuvres flown (self.rewards), each with its parameters; their names."""
        if manoeuvres is not None:
            if isinstance(manoeuvres, (str, bytes)) or not isinstance(manoeuvres, Sequence):
                raise ValueError(f"manoeuvres must be a list of manoeuvre names, got "
                                 f"{manoeuvres!r}")
            if not manoeuvres or len(set(manoeuvres)) != len(manoeuvres):
                raise ValueError(f"manoeuvres must be a non-empty list of distinct names, got "
                                 f"{list(manoeuvres)!r}")
        # Names, "module:Class" or "file.py:Class" specs, or classes (jsbsim_mxs.manoeuvres).
        self.rewards: dict[str, Manoeuvre] = build_manoeuvres(
            tuple(manoeuvres) if manoeuvres is not None else (manoeuvre,), reward_params)
        for name, m in self.rewards.items():
            if m.needs_lateral and not self.lateral:
                raise ValueError(f"manoeuvre {name!r} needs the lateral axes: fly it in "
                                 f"jsbsim_mxs/MXS6-v0 (in a run config, env.six_dof = true)")
        return tuple(self.rewards)

    def _start_trim(self, start: str, airspeed: float) -> tuple[float, float, float]:
        """(alpha, elevator, throttle) of the start: JSBSim's own trim, or the published one."""
        if start == "trim":
            from ..flight.trim import find_trim

            t = find_trim(self.sim, airspeed)
            return (t.alpha, t.elevator, t.throttle)
        try:
            p = load_fits().published_trim(airspeed)
        except FitsError as exc:
            raise ValueError(f"{exc}; use start='trim' for other airspeeds") from None
        return (math.radians(p.alpha_deg), math.radians(p.elevator_deg), p.throttle)

    def _init_spaces(self, names: tuple[str, ...]) -> None:
        """The observation (state, air data, one-hot) and action spaces, and the sensor errors'
        per-element sigmas."""
        low, high, obs_names = self._core_spaces()
        low, high = self._tail_spaces(low, high, obs_names, names)
        #: The observation vector's element names, in order.
        self.observation_names = tuple(obs_names)
        if self.wind_tau:
            at = obs_names.index
            self._wind_from = tuple(map(at, ("u", "w", "qj", "qw", "airspeed", "alpha")))
            self._wind_at = at("wind_north")
            # The low-pass's gain per control period: exact for a first-order lag.
            self._wind_gain = 1.0 - math.exp(-physics.CONTROL_DT / self.wind_tau)
        self._wind_est = (0.0, 0.0)
        self._sensor_sigma = self._sensor_vector(0, self.sensor_noise)
        self._bias_sigma = self._sensor_vector(1, self.sensor_bias)
        self._bias = np.zeros(len(obs_names))
        self._noise_rng: np.random.Generator | None = None
        self._noise_rows, self._noise_at = np.zeros((0, len(obs_names)), np.float32), 0
        self.observation_space = gym.spaces.Box(low.astype(np.float32), high.astype(np.float32),
                                                dtype=np.float32)
        self.action_space = gym.spaces.Box(np.array([-MAX_RATE, 0.0], np.float32),
                                           np.array([MAX_RATE, 1.0], np.float32), dtype=np.float32)

    def _core_spaces(self) -> tuple[np.ndarray, np.ndarray, list[str]]:
        """Bounds and names of the state and the air data (MXS6-v0 has its own)."""
        high = _HIGH[list(REDUCED)] if self.reduced else _HIGH
        obs_names = [STATE_NAMES[i] for i in REDUCED] if self.reduced else list(STATE_NAMES)
        if self.air_data:
            high = np.concatenate([high, [MAX_AIRSPEED * 2, math.pi]])
            obs_names += ["airspeed", "alpha"]
        low = -high
        if self.air_data:
            low[-2] = 0.0
        return low, high, obs_names

    def _tail_spaces(self, low: np.ndarray, high: np.ndarray, obs_names: list[str],
                     manoeuvres: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
        """Bounds and names (appended to `obs_names`) of what follows the state and air data,
        in both aircraft: the wind estimate, the elevator, the one-hot (as `_observe_tail`)."""
        extra: list[tuple[str, float, float]] = []
        if self.wind_tau:
            extra += [(n, -MAX_VELOCITY, MAX_VELOCITY) for n in ("wind_north", "wind_down")]
        if self.observe_elevator:
            extra.append(("elevator", -MAX_ELEVATOR, MAX_ELEVATOR))
        if self.multi:
            extra += [(f"is_{n}", 0.0, 1.0) for n in manoeuvres]
        obs_names += [n for n, _, _ in extra]
        return (np.concatenate([low, [lo for _, lo, _ in extra]]),
                np.concatenate([high, [hi for _, _, hi in extra]]))

    def _observe_tail(self, core: list[float]) -> np.ndarray:
        """`core` (state and air data) with the elements of `_tail_spaces` appended."""
        if self.wind_tau:
            core += [0.0, 0.0]  # filled from the sensed values (_estimate_wind)
        if self.observe_elevator:  # the flight computer's own integrator: no sensor error
            core.append(self._elevator)
        if self.multi:
            core += [1.0 if n == self._current else 0.0 for n in self.manoeuvre_names]
        return self._float32(core)

    def __getstate__(self) -> dict[str, Any]:
        # JSBSim cannot be pickled: a copy is rebuilt from the constructor arguments (a fresh
        # env: the episode in flight and the random generator's state are not carried over).
        return {"kwargs": self._kwargs}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(**state["kwargs"])

    # --- uncertainty (jsbsim_mxs.envs.options) ------------------------------------------------
    def _init_uncertainty(self, airframe: Mapping[str, Any] | None,
                          named: Mapping[str, Any]) -> None:
        o = opts.BY_NAME
        # The option's check validates the terms once; its spec builds the airframe.
        self.airframe = Airframe(**o["airframe"].check({} if airframe is None else airframe))
        ranges = o["airframe_randomisation"].check(named["airframe_randomisation"])
        self.airframe_ranges = {k: tuple(v) for k, v in ranges.items()} or None
        lat = o["latency"].check(named["latency"])
        self.latency_range: tuple[int, int] = tuple(lat) if isinstance(lat, list) else (lat, lat)
        self.sensor_noise = o["sensor_noise"].check(named["sensor_noise"])
        self.sensor_bias = o["sensor_bias"].check(named["sensor_bias"])
        self._latency = self.latency_range[0]
        self._queue: deque[tuple[float, float]] = deque()

    def _sensor_vector(self, which: int, multiple: float) -> np.ndarray | None:
        """Per-element sigma of the noise (which=0) or bias (1) at `multiple` x typical."""
        if multiple == 0.0:
            return None
        return np.array([multiple * opts.SENSOR_TYPICAL[opts.SENSOR_GROUP[n]][which]
                         if n in opts.SENSOR_GROUP else 0.0 for n in self.observation_names])

    def _float32(self, values: list[float]) -> np.ndarray:
        """The observation of `values`: what the sensors report, the truth plus bias and noise
        (one row a step of `_noise_rows`) inside the observation space, as float32, added and
        clipped in place (np.add with a list argument converts it more slowly than np.array)."""
        if self._noise_rng is None:
            return np.array(values, dtype=np.float32)
        if self._noise_at == len(self._noise_rows):
            n = min(max(2 * len(self._noise_rows), _NOISE_BLOCKS[0]), _NOISE_BLOCKS[1])
            rows = (np.tile(self._bias, (n, 1)) if self._sensor_sigma is None else self._bias
                    + self._sensor_sigma * self._noise_rng.standard_normal((n, len(self._bias))))
            self._noise_rows, self._noise_at = rows.astype(np.float32), 0
        obs = np.array(values, dtype=np.float32)
        np.add(obs, self._noise_rows[self._noise_at], out=obs)
        self._noise_at += 1
        space = self.observation_space
        return np.minimum(np.maximum(obs, space.low, out=obs), space.high, out=obs)

    def _estimate_wind(self, obs: np.ndarray, first: bool = False) -> None:
        """Fill obs's (wind_north, wind_down): what a flight computer estimates from what its
        sensors report. The ground-relative body velocity (u, w) minus the air-relative one from
        the pitot and vane, (V cos alpha, V sin alpha), rotated to north-down by the pitch
        2 atan2(qj, qw), is the wind at this step; a first-order low-pass of time constant
        `wind_estimate` (started at the first step's value) smooths the sensor noise."""
        u, w, qj, qw, v, alpha = (float(obs[i]) for i in self._wind_from)
        bu, bw = u - v * math.cos(alpha), w - v * math.sin(alpha)
        theta = 2.0 * math.atan2(qj, qw)
        c, s_ = math.cos(theta), math.sin(theta)
        north, down = bu * c + bw * s_, bw * c - bu * s_
        if not first:
            k, (n0, d0) = self._wind_gain, self._wind_est
            north, down = n0 + k * (north - n0), d0 + k * (down - d0)
        self._wind_est = (north, down)
        hi = MAX_VELOCITY
        obs[self._wind_at] = min(max(north, -hi), hi)
        obs[self._wind_at + 1] = min(max(down, -hi), hi)

    def _draw_uncertainty(self) -> None:
        # Drawn after the start and the wind, and only for the options set, so the nominal
        # draws (and so the nominal flights) are exactly as before.
        rng = self.np_random
        airframe = self.airframe
        if self.airframe_ranges is not None:
            airframe = opts.draw_airframe(self.airframe_ranges, rng)
        self.sim.set_airframe(airframe)
        lo, hi = self.latency_range
        self._latency = int(rng.integers(lo, hi + 1)) if hi > lo else lo
        self._noise_rng = None
        if self._sensor_sigma is not None or self._bias_sigma is not None:
            self._noise_rng = np.random.default_rng(int(rng.integers(2**63 - 1)))
            self._bias = (self._bias_sigma * self._noise_rng.standard_normal(len(self._bias))
                          if self._bias_sigma is not None else np.zeros(len(self._bias)))
            self._noise_rows, self._noise_at = np.zeros((0, len(self._bias)), np.float32), 0

    # --- helpers -----------------------------------------------------------------------------
    def _make_simulator(self, root: str | None) -> Simulator:
        return Simulator(root)

    def _observe(self, s: list[float], air: tuple[float, float] | None = None) -> np.ndarray:
        if not (self.reduced or self.multi or self.air_data or self.observe_elevator):
            return self._float32(s)
        core = [s[i] for i in REDUCED] if self.reduced else list(s)
        if self.air_data:
            ua, wa = air if air is not None else self.sim.air_velocity(s)
            core += [math.sqrt(ua * ua + s[4] * s[4] + wa * wa), math.atan2(wa, ua)]
        return self._observe_tail(core)

    def _info(self, s: list[float], terms: dict[str, float], reason: str | None,
              diverged: bool, airspeed: float | None = None,
              pitch: float | None = None, success: bool = False,
              missed: str | None = None) -> dict[str, Any]:
        sim = self.sim
        return {"alpha": sim.alpha, "airspeed": sim.airspeed if airspeed is None else airspeed,
                "pitch": sim.pitch if pitch is None else pitch,
                "elevator": self._elevator, "throttle": self._throttle,
                "manoeuvre": self._current, "steps": self._steps, "terms": terms,
                "end_reason": reason, "diverged": diverged, "success": success,
                "missed": missed, "wind": sim.wind_now()}

    def _start(self, options: dict[str, Any]) -> Start:
        if "state" in options:
            st = options["state"]
            if not isinstance(st, Mapping):
                raise ValueError(f"options['state'] must be a mapping, got {st!r}")
            bad = sorted(set(st) - set(self.start_keys))
            if bad or not {"u", "w", "theta"} <= set(st):
                raise ValueError(f"options['state'] needs u, w, theta (and optionally q, "
                                 f"elevator, throttle); got {sorted(st)}")
            values = {k: _real(f"options['state']['{k}']", v) for k, v in st.items()}
            values.setdefault("elevator", self._trim[1])
            values.setdefault("throttle", self._trim[2])
            # The start must lie inside the envelope the observation space describes.
            speed = math.hypot(values["u"], values["w"])
            checks = ((speed <= MAX_AIRSPEED, f"airspeed {speed:g} m/s above {MAX_AIRSPEED:g}"),
                      (abs(values.get("q", 0.0)) <= MAX_RATE_BODY,
                       f"q {values.get('q', 0.0):g} rad/s beyond ±{MAX_RATE_BODY:g}"),
                      (abs(values["elevator"]) <= MAX_ELEVATOR + 1e-12,
                       f"elevator {values['elevator']:g} rad beyond ±{MAX_ELEVATOR:.6g}"),
                      (0.0 <= values["throttle"] <= 1.0,
                       f"throttle {values['throttle']:g} outside 0..1"))
            for ok, what in checks:
                if not ok:
                    raise ValueError(f"options['state'] is outside the envelope: {what}")
            values["elevator"] = min(max(values["elevator"], -MAX_ELEVATOR), MAX_ELEVATOR)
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

    def _episode_wind(self, options: dict[str, Any]) -> Wind:
        # Drawn after the start noise, so adding wind leaves the start sequence unchanged.
        if "wind" in options:
            return parse_wind(options["wind"], "options['wind']")
        if self.wind_ranges is not None:
            return self.wind_ranges.draw(self.np_random)
        return self.wind

    # --- Gymnasium API -----------------------------------------------------------------------
    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        if options is None:
            options = {}
        elif not isinstance(options, Mapping):
            raise ValueError(f"reset options must be a dict, got {options!r}")
        unknown = sorted(set(options) - set(_RESET_OPTIONS))
        if unknown:
            raise ValueError(f"unknown reset option {unknown[0]!r}; valid: "
                             f"{', '.join(_RESET_OPTIONS)}")
        if "manoeuvre" in options and options["manoeuvre"] not in self.manoeuvre_names:
            raise ValueError(f"manoeuvre {options['manoeuvre']!r} is not one of "
                             f"{self.manoeuvre_names}")
        super().reset(seed=seed)
        if seed is not None:
            # A seeded reset restarts the alternation and JSBSim itself, so it reproduces the
            # same trajectory bit for bit whatever was flown before.
            self._episodes = 0
            self.sim.reload()
        if "manoeuvre" in options:
            self._current = options["manoeuvre"]
        else:
            self._current = self.manoeuvre_names[self._episodes % len(self.manoeuvre_names)]
        self._episodes += 1
        start = self._start(options)
        wind = self._episode_wind(options)
        seed_turb = (int(self.np_random.integers(2**31 - 1)) if wind.turbulence is not None
                     else 0)
        self._draw_uncertainty()
        s = self.sim.reset(start, wind, seed_turb)
        self.sim.set_actuator(self.actuator)
        self._elevator, self._throttle = start.elevator, start.throttle
        # The actions still in flight at the start: hold the elevator, keep the start throttle.
        self._queue = deque([(0.0, start.throttle)] * self._latency)
        self._steps = 0
        self._ended = False
        self.rewards[self._current].reset()
        self._obs = self._observe(s)
        if self.wind_tau:
            self._estimate_wind(self._obs, first=True)
        self._history = [(0.0, 0.0)]
        info = self._info(s, {}, None, False)
        info["wind_spec"] = wind.to_spec()
        info["airframe"] = self.sim.airframe.to_spec()
        info["latency"] = self._latency
        return self._obs.copy(), info

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._ended:
            raise RuntimeError("the episode has ended (or never started): call reset() first")
        rate, throttle = real_action(action, ("elevator rate", "throttle"))
        if not (math.isfinite(rate) and math.isfinite(throttle)):
            raise ValueError(f"action must be finite, got {action!r}")
        rate = min(max(rate, -MAX_RATE), MAX_RATE)
        if self._latency:  # the action chosen `latency` steps ago acts now
            self._queue.append((rate, throttle))
            rate, throttle = self._queue.popleft()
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
            self._ended = True
            info = self._info(s, {}, "diverged", True)
            info["alpha"] = info["airspeed"] = info["pitch"] = float("nan")
            return self._obs.copy(), 0.0, False, True, info
        x, _, z, u, v, w = s[:6]
        pitch = sim.pitch
        ua, wa = sim.air_velocity(s)
        out = self.rewards[self._current].step(
            StepState(x, z, u, w, pitch, s[11], math.sqrt(u * u + v * v + w * w), self._steps,
                      ua, wa, math.sqrt(ua * ua + v * v + wa * wa)))
        truncated = not out.terminated and self._steps >= self.max_steps
        self._ended = out.terminated or truncated
        reason = out.reason if out.terminated else ("max_steps" if truncated else None)
        self._obs = self._observe(s, (ua, wa))
        if self.wind_tau:
            self._estimate_wind(self._obs)
        if self.render_mode == "rgb_array":
            self._history.append((float(s[0]), float(s[2])))
        # _observe builds a new array each step, so no copy is needed.
        return (self._obs, float(out.reward), bool(out.terminated), truncated,
                self._info(s, out.terms, reason, False, airspeed, pitch,
                           out.success and out.terminated,
                           out.missed if out.terminated else None))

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
        from ..plots.plots import render_frame

        return render_frame(float(s[0]), float(s[2]), self.sim.pitch,
                            history=np.array(self._history[-500:]))
