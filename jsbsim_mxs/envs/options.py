"""Every option of the MXS environment, declared once.

Each `Option` says its name, default, kind, unit, a one-line doc and the rule a value must meet
(`what` in words, `test`, `convert`). Everything else derives from `OPTIONS`: the env's checks of
its newer options (`check`), the run config's `[env]` schema (jsbsim_mxs.training.config), the
names a manoeuvre parameter may not take (jsbsim_mxs.manoeuvres.RESERVED_NAMES), the keys a
robustness ladder level may set (`LADDER_KEYS`), and the table in docs/OPTIONS.md
(`markdown_table`; a test keeps it current).

Kinds: `task` (what is flown), `start` (the episode's start), `observation` (what the agent
sees), `physics` (the aircraft and its controls), `disturbance` (wind, an uncertain airframe,
latency, sensor errors: what the robustness ladder varies).

Uncertainty (all default to the nominal, which flies bit-identically to the model):

- `airframe`: the aircraft's mass, CG, pitch inertia and scale factors on lift, drag, pitching
  moment, elevator, pitch damping and thrust (jsbsim_mxs.aero.airframe: JSBSim carries them).
- `airframe_randomisation`: a [low, high] range per airframe term, drawn uniformly per episode.
- `latency`: control periods between choosing an action and applying it, fixed or a [low, high]
  range of whole periods drawn per episode.
- `sensor_noise`, `sensor_bias`: Gaussian noise per step and a bias per episode on every
  observation element, as multiples of the typical small-UAV level `SENSOR_TYPICAL`.
- `condition = "outdoor"`: the named outdoor condition `CONDITIONS["outdoor"]` (moderate Dryden
  turbulence, steady wind, airframe, latency and sensor errors together).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from ..aero.airframe import CG_RANGE_M, FACTOR_RANGE, Airframe
from ..aero.wind import WindRanges, parse_wind

KINDS = ("task", "start", "observation", "physics", "disturbance")
AIRSPEED_RANGE = (10.0, 25.0)  # m/s, where the trims exist
MAX_ANGLE_NOISE = 0.5  # rad: beyond it a "trim" start means little
MAX_LATENCY = 10  # control periods (0.1 s): far beyond a flight computer's one or two
MAX_SENSOR_MULTIPLE = 10.0


def _is_bool(v: Any) -> bool:
    return isinstance(v, (bool, np.bool_))


def _is_num(v: Any) -> bool:  # bool is an int subclass: True must not pass as 1
    return isinstance(v, numbers.Real) and not _is_bool(v) and math.isfinite(v)


def _is_int(v: Any) -> bool:
    return isinstance(v, numbers.Integral) and not _is_bool(v)


def _seq(v: Any) -> bool:
    return isinstance(v, (list, tuple))


@dataclass(frozen=True)
class Option:
    """One env option. `test` accepts a value, `convert` normalises it (and may raise a
    ValueError with a precise message), `what` explains the rule. `optional`: a run config
    writes the key only when it differs from the default, so older configs stay as they were."""

    name: str
    default: Any
    kind: str
    doc: str
    what: str
    test: Callable[[Any], bool]
    convert: Callable[[Any], Any] = lambda v: v
    unit: str = ""
    optional: bool = False
    config: bool = True  # a key of a run config's [env] table (render_mode, root are not)
    # Shapes only the episodes a run trains on (a curriculum): evaluation and every flight of
    # the trained policy fly the task without it (RunConfig.env_kwargs).
    training_only: bool = False

    def check(self, value: Any, where: str | None = None) -> Any:
        """The value normalised, or a ValueError naming `where` (default: the option)."""
        where = where or self.name
        if not self.test(value):
            raise ValueError(f"{where} must be {self.what}, got {value!r}")
        try:
            return self.convert(value)
        except ValueError as exc:  # the converter's own message, located once
            text = str(exc)
            raise ValueError(text if text.startswith(where) else f"{where}: {text}") from None


# --- uncertainty: the airframe, latency and sensors ------------------------------------------
#: The typical small-UAV sensor errors, 1-sigma: per-step noise and per-episode bias, by
#: observation group (SI units, radians). Sources (datasheet classes; none measured on the MXS2):
#: position: RTK GNSS (u-blox ZED-F9P: 0.01 m + 1 ppm CEP) fused with an IMU, or optical
#: tracking, taken 10x worse for a manoeuvring airframe: 0.1 m; velocity: GNSS velocity
#: (ZED-F9P: 0.05 m/s) doubled: 0.1 m/s; attitude: an EKF's estimate on a small UAV, 0.5 deg
#: (as a quaternion element, half that in radians); body rates: MEMS gyro (TDK ICM-42688-P: 0.0028
#: deg/s/sqrt(Hz), 0.03 deg/s at 100 Hz) dominated by airframe vibration: 0.5 deg/s; airspeed:
#: a pitot on a differential-pressure sensor (TE MS4525DO: +-0.25 % of a 1 psi span, about 0.5
#: m/s at 15 m/s): 0.5 m/s; angle of attack: a vane, 1 deg. Biases: gyro turn-on bias after
#: calibration 0.2 deg/s, attitude 0.5 deg, velocity 0.05 m/s, airspeed 0.3 m/s, alpha 1 deg,
#: position 0.05 m.
SENSOR_TYPICAL: dict[str, tuple[float, float]] = {  # group -> (noise sigma, bias sigma)
    "position": (0.1, 0.05),
    "velocity": (0.1, 0.05),
    "attitude": (0.5 * math.radians(0.5), 0.5 * math.radians(0.5)),
    "rate": (math.radians(0.5), math.radians(0.2)),
    "airspeed": (0.5, 0.3),
    "alpha": (math.radians(1.0), math.radians(1.0)),
}
#: Observation element -> sensor group (the one-hot of the demanded manoeuvre has none).
SENSOR_GROUP = {"x": "position", "y": "position", "z": "position", "u": "velocity",
                "v": "velocity", "w": "velocity", "qi": "attitude", "qj": "attitude",
                "qk": "attitude", "qw": "attitude", "p": "rate", "q": "rate", "r": "rate",
                "airspeed": "airspeed", "alpha": "alpha"}
_AIRFRAME_TERMS = tuple(f.name for f in fields(Airframe))


def _airframe_ranges(v: Mapping[str, Any]) -> dict[str, tuple[float, float]]:
    out = {}
    for term, pair in v.items():
        if term not in _AIRFRAME_TERMS:
            raise ValueError(f"unknown airframe term {term!r}; valid: "
                             f"{', '.join(_AIRFRAME_TERMS)}")
        if not (_seq(pair) and len(pair) == 2 and all(map(_is_num, pair))
                and pair[0] <= pair[1]):
            raise ValueError(f"{term} must be a [low, high] pair of numbers, got {pair!r}")
        lo, hi = CG_RANGE_M if term == "cg_x" else FACTOR_RANGE
        if not lo <= pair[0] <= pair[1] <= hi:
            raise ValueError(f"{term} range {list(pair)} must lie within {lo:g}..{hi:g}")
        out[term] = (float(pair[0]), float(pair[1]))
    return out


def _airframe_spec(v: Mapping[str, Any]) -> dict[str, float]:
    bad = sorted(set(v) - set(_AIRFRAME_TERMS))
    if bad:
        raise ValueError(f"unknown airframe term {bad[0]!r}; valid: {', '.join(_AIRFRAME_TERMS)}")
    try:
        return Airframe(**v).to_spec()
    except ValueError as exc:
        raise ValueError(str(exc).removeprefix("airframe ")) from None


def _latency(v: Any) -> int | tuple[int, int]:
    if _is_int(v):
        return int(v)
    lo, hi = v
    if lo > hi:
        raise ValueError(f"the range must be [low, high] with low <= high, got {list(v)}")
    return (int(lo), int(hi))


def _latency_ok(v: Any) -> bool:
    ok = lambda n: _is_int(n) and 0 <= n <= MAX_LATENCY  # noqa: E731
    return ok(v) or (_seq(v) and len(v) == 2 and all(map(ok, v)))


def draw_airframe(ranges: Mapping[str, tuple[float, float]], rng: Any) -> Airframe:
    """One airframe, each ranged term uniform in its range (in `_AIRFRAME_TERMS` order)."""
    return Airframe(**{t: float(rng.uniform(*ranges[t])) for t in _AIRFRAME_TERMS
                       if t in ranges})


# --- named conditions ------------------------------------------------------------------------
#: Named conditions: option values that stand for one flight environment. `outdoor`: Dryden
#: moderate turbulence at 30 m, a steady wind drawn up to 3 m/s horizontal and 1 m/s vertical,
#: airframe terms and thrust within +-10 %, CG within +-1 cm, latency 0-2 control periods and the
#: typical sensor noise and bias.
CONDITIONS: dict[str, dict[str, Any]] = {
    "outdoor": {
        "wind_randomisation": {
            "steady": {"north": [-3.0, 3.0], "down": [-1.0, 1.0]},
            "turbulence": {"model": "dryden", "severity": ["moderate"], "height": 30.0},
        },
        "airframe_randomisation": {
            "mass": [0.9, 1.1], "cg_x": [-0.01, 0.01], "iyy": [0.9, 1.1], "lift": [0.9, 1.1],
            "drag": [0.9, 1.1], "pitching_moment": [0.9, 1.1], "elevator": [0.9, 1.1],
            "pitch_damping": [0.9, 1.1], "thrust": [0.9, 1.1],
        },
        "latency": [0, 2],
        "sensor_noise": 1.0,
        "sensor_bias": 1.0,
    },
}


# --- the options -----------------------------------------------------------------------------
def _spec(v: Any) -> bool:  # a registered name, "module:Class", "file.py:Class", or a class
    return (isinstance(v, str) and v != "") or isinstance(v, type)


_flag = _is_bool


_NON_NEGATIVE = "a number >= 0"
#: The longest lead of the standard recovery (s): it has levelled the aircraft after 2.3-5.2 s
#: (docs/LATERAL.md); a lead ends early at the first level step.
MAX_SPIN_LEAD = 6.0
#: The longest time constant of the wind estimate's low-pass (s): longer than an episode.
MAX_WIND_TAU = 10.0
_ANGLE_NOISE = f"a number in 0..{MAX_ANGLE_NOISE:g} (rad)"
OPTIONS: tuple[Option, ...] = (
    Option("six_dof", False, "physics", "fly jsbsim_mxs/MXS6-v0 (the 6-DoF aircraft, "
           "docs/LATERAL.md)", "true or false", _flag, bool, optional=True),
    Option("manoeuvre", None, "task", "the manoeuvre flown: a registered name, "
           "'package.module:Class' or 'file.py:Class'",
           "a manoeuvre name, 'package.module:Class' or 'file.py:Class'", _spec),
    Option("manoeuvres", (), "task", "several manoeuvres from one network, alternating; a "
           "one-hot of the demanded one ends the observation",
           "a list of manoeuvres (names, 'package.module:Class' or 'file.py:Class')",
           lambda v: _seq(v) and all(map(_spec, v)), tuple),
    Option("reduced_observation", False, "observation", "the 7-state (x, z, u, w, qj, qw, q) "
           "instead of the 13-state", "true or false", _flag, bool),
    Option("start", "published", "start", "'published': the paper's trim at `airspeed`; "
           "'trim': the JSBSim model's own trim; 'spin': a moment of the developed spin "
           "(MXS6-v0 only)", "one of 'published', 'trim', 'spin'",
           lambda v: v in ("published", "trim", "spin")),
    Option("spin_lead", 0.0, "start", "training only, with start 'spin': the standard "
           "recovery flies the first 0..spin_lead s (uniform; at most until the first level "
           "step) before the policy takes over, so training also starts part-way through a "
           "recovery (a reverse curriculum)",
           f"a number in 0..{MAX_SPIN_LEAD:g} (s)",
           lambda v: _is_num(v) and 0 <= v <= MAX_SPIN_LEAD, float, unit="s", optional=True,
           training_only=True),
    Option("airspeed", 15.0, "start", "start airspeed", "a number within 10..25 (m/s)",
           lambda v: _is_num(v) and AIRSPEED_RANGE[0] <= v <= AIRSPEED_RANGE[1], float,
           unit="m/s"),
    Option("airspeed_noise", 0.0, "start", "half-range of the uniform start-airspeed noise",
           _NON_NEGATIVE, lambda v: _is_num(v) and v >= 0, float, unit="m/s"),
    Option("alpha_noise", 0.0, "start", "half-range of the start angle-of-attack noise (run "
           "G's form: attitude at trim, flight path -n)", _ANGLE_NOISE,
           lambda v: _is_num(v) and 0 <= v <= MAX_ANGLE_NOISE, float, unit="rad"),
    Option("gamma_noise", 0.0, "start", "half-range of the start flight-path noise (alpha at "
           "trim, pitch moved)", _ANGLE_NOISE,
           lambda v: _is_num(v) and 0 <= v <= MAX_ANGLE_NOISE, float, unit="rad"),
    Option("max_steps", 1000, "task", "steps before the episode is cut (truncated)",
           "an integer >= 1", lambda v: _is_int(v) and v >= 1, int, unit="steps of 0.01 s"),
    Option("air_data", False, "observation", "append (airspeed, alpha), air-relative, to the "
           "observation", "true or false", _flag, bool, optional=True),
    Option("wind_estimate", 0.0, "observation", "with air_data, MXS-v0: append the wind "
           "(north, down) the flight computer estimates from the sensed observation, ground "
           "minus air velocity low-passed with this time constant; 0: off",
           f"a number in 0..{MAX_WIND_TAU:g} (s)",
           lambda v: _is_num(v) and 0 <= v <= MAX_WIND_TAU, float, unit="s", optional=True),
    Option("observe_elevator", False, "observation", "append the elevator deflection (rad, "
           "trailing edge up +) as applied now: the integral of the elevator-rate actions, "
           "the one state the action moves that the observation does not otherwise hold",
           "true or false", _flag, bool, optional=True),
    Option("actuator", False, "physics", "route the elevator through the servo model (lag "
           "and rate limit)", "true or false", _flag, bool, optional=True),
    Option("wind", {}, "disturbance", "steady wind, 1-cosine gust and MIL-spec turbulence in "
           "every episode (jsbsim_mxs.aero.wind); MXS-v0 flies turbulence planar (no "
           "sideslip)", "a wind spec table (see jsbsim_mxs.aero.wind)",
           lambda v: isinstance(v, dict), lambda v: parse_wind(v, "env.wind").to_spec(),
           optional=True),
    Option("wind_randomisation", {}, "disturbance", "ranges a new wind is drawn from at "
           "every reset", "a wind randomisation table (see jsbsim_mxs.aero.wind)",
           lambda v: isinstance(v, dict),
           lambda v: (WindRanges(v, "env.wind_randomisation"), v)[1], optional=True),
    Option("airframe", {}, "disturbance", "mass, cg_x, iyy and scale factors lift, drag, "
           "pitching_moment, elevator, pitch_damping, thrust (jsbsim_mxs.aero.airframe)",
           "a table of airframe terms (factors, cg_x in m aft)", lambda v: isinstance(v, dict),
           lambda v: _airframe_spec(v), optional=True),
    Option("airframe_randomisation", {}, "disturbance", "a [low, high] range per airframe "
           "term, drawn uniformly at every reset", "a table of [low, high] airframe ranges",
           lambda v: isinstance(v, dict),
           lambda v: {k: list(p) for k, p in _airframe_ranges(v).items()}, optional=True),
    Option("latency", 0, "disturbance", "control periods between choosing an action and "
           "applying it; [low, high]: drawn per episode",
           f"an integer in 0..{MAX_LATENCY} or a [low, high] pair of them", _latency_ok,
           lambda v: (lambda r: list(r) if isinstance(r, tuple) else r)(_latency(v)),
           unit="periods of 0.01 s", optional=True),
    Option("sensor_noise", 0.0, "disturbance", "Gaussian noise per step on every observation "
           "element, in multiples of the typical small-UAV level (options.SENSOR_TYPICAL)",
           f"a number in 0..{MAX_SENSOR_MULTIPLE:g}",
           lambda v: _is_num(v) and 0 <= v <= MAX_SENSOR_MULTIPLE, float, unit="x typical",
           optional=True),
    Option("sensor_bias", 0.0, "disturbance", "a Gaussian bias per episode on every "
           "observation element, in multiples of the typical level",
           f"a number in 0..{MAX_SENSOR_MULTIPLE:g}",
           lambda v: _is_num(v) and 0 <= v <= MAX_SENSOR_MULTIPLE, float, unit="x typical",
           optional=True),
    Option("condition", "", "disturbance", "a named condition that sets the disturbance "
           "options together: 'outdoor' (options.CONDITIONS); '' for none",
           "one of " + ", ".join(repr(c) for c in ("", *CONDITIONS)),
           lambda v: v in ("", *CONDITIONS), optional=True),
    Option("render_mode", None, "observation", "'ansi' or 'rgb_array'",
           "one of None, 'ansi', 'rgb_array'", lambda v: v in (None, "ansi", "rgb_array"),
           config=False),
    Option("root", None, "physics", "the JSBSim root holding aircraft/mxs2 (default: the "
           "package's)", "a folder path or None", lambda v: v is None or isinstance(v, str),
           config=False),
)
BY_NAME: dict[str, Option] = {o.name: o for o in OPTIONS}
#: What a manoeuvre parameter may not be called: options and parameters share one namespace.
NAMES = frozenset(BY_NAME)
#: The options a robustness ladder level may set (everything of kind "disturbance", and the
#: start noise): a level replaces the run's own values of all of them.
LADDER_KEYS = tuple(o.name for o in OPTIONS
                    if o.kind == "disturbance" or o.name.endswith("_noise"))
DISTURBANCE_KEYS = tuple(o.name for o in OPTIONS if o.kind == "disturbance")
#: The options only training envs fly (a curriculum); flights of a policy leave them out.
TRAINING_ONLY_KEYS = tuple(o.name for o in OPTIONS if o.training_only)


def expand_condition(kwargs: Mapping[str, Any]) -> dict[str, Any]:
    """`kwargs` with a named `condition` replaced by the options it stands for (an option the
    condition sets and `kwargs` also sets to a non-default value is a ValueError)."""
    out = dict(kwargs)
    name = out.pop("condition", "") or ""
    if not name:
        return out
    BY_NAME["condition"].check(name)
    for key, value in CONDITIONS[name].items():
        given = out.get(key, BY_NAME[key].default)
        if given != BY_NAME[key].default and given != value:
            raise ValueError(f"condition {name!r} sets {key}; give one of them")
        out[key] = value
    return out


def start_for(start: str, lateral: bool) -> str:
    """`start` if the env can fly it: 'spin' needs the lateral axes (MXS6-v0)."""
    if start == "spin" and not lateral:
        raise ValueError("start 'spin' needs the lateral axes: fly it in jsbsim_mxs/MXS6-v0")
    return start


def markdown_table() -> str:
    """The options as a Markdown table (docs/OPTIONS.md holds it)."""
    rows = ["| option | kind | default | unit | what |", "| --- | --- | --- | --- | --- |"]
    for o in OPTIONS:
        default = "none" if o.default in (None, "", {}, ()) else f"`{o.default!r}`"
        rows.append(f"| `{o.name}` | {o.kind} | {default} | {o.unit} | {o.doc} |")
    return "\n".join(rows) + "\n"
