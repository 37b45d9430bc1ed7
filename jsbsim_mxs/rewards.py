"""Rewards and end conditions for the four published MXS2 manoeuvres.

Each manoeuvre is asked once per 0.01 s agent step for an :class:`Outcome` of the state reached.
Angles are radians; ``x`` and ``z`` are metres from the start with ``z`` positive downwards.

descent
    Every step pays the waypoint term (zero unless waypoints are set): for each waypoint still
    ahead of the aircraft (``x <= x_i``), ``w_wp`` over its distance plus 1 cm. The episode fails
    with -1000 as soon as the aircraft moves behind the start, is faster than ``u_lim`` or has a
    negative forward speed, or pitches above 89 deg (or below -270 deg). Otherwise it ends on
    passing ``x_lim``, paying the depth reached, scaled down by the kinetic energy left
    (``k = speed**2 / v0**2``), by any climb back from the deepest point ``z_max`` and, with
    ``w_theta``, by the pitch angle. The waypoint term is added on the last step too, whichever
    way the episode ends, so the reward of a step is always ``end + waypoint``.
hover
    Ends with ``110 + z`` the first time the aircraft is nearly still and nearly upright (pitch
    within 85..95 deg, ``|q| <= 0.01`` rad/s, ``|u|`` and ``|w|`` at most 0.1 m/s, all bounds
    inclusive). Failing that, it ends after ``hover_steps`` steps with at most 100, shrinking with
    the pitch rate, the pitch error from 90 deg and the two body speeds.
turnaround
    Ends once the aircraft is back behind the start (``x < 0``), paying 1 plus a bonus that is
    larger the sooner that happens and the closer to the start height it is.
climb
    Ends on passing ``x_lim`` with the height gained plus 10 (less a pitch penalty with
    ``w_theta``); ends with -100 if the forward speed drops below 7 m/s first.

In wind, the limits on body velocity (the descent's ``u > u_lim`` and ``u < 0``, the climb's
``u < 7``) read the air-relative ``u_air``: they stand for the model's validity, which is about
the air. Positions, heights and the hover's stillness stay ground-relative: the confined space
is fixed to the ground. The descent's energy ratio ``k`` reads the airspeed: the start is 15 m/s
of airspeed whatever the wind, so ``k`` is 1 at the start and measures the energy the aircraft
gained from its dive, not the wind it happens to fly in.

Every other step pays 0 (plus the descent waypoint term). Cutting the episode at 1000 steps is left
to the environment: a cut episode simply gets the ordinary reward of its last step.

Success (MANOEUVRES.md "Success"; the paper has none) is decided on the step that ends the
episode and carried in ``Outcome.success``:

descent
    ends by ``x > x_lim`` (no limit broken) having dropped ``z >= 10`` m, with ``k <= 2.25``
    (end speed at most 1.5 times the start speed).
hover
    ends in hover (``110 + z``), or at ``hover_steps`` with pitch within 70..110 deg, body speed
    ``sqrt(u**2 + w**2) <= 2`` m/s and ``|q| <= 1`` rad/s.
turnaround
    ends by ``x < 0``.
climb
    ends by ``x > x_lim`` (not by the speed limit) having climbed ``-z >= 15`` m.

An episode cut by the environment (time limit, divergence) never succeeds.
"""

from __future__ import annotations

import abc
import math
from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from typing import ClassVar

MANOEUVRES = ("descent", "hover", "turnaround", "climb")


@dataclass(slots=True)  # not frozen: built every step, and frozen init is slow
class StepState:
    x: float  # m forward from the start (world north)
    z: float  # m down from the start (positive = below the start)
    u: float  # body x velocity, m/s
    w: float  # body z velocity, m/s
    theta: float  # continuous longitudinal pitch, rad, in (-pi, pi]
    q: float  # pitch rate, rad/s
    speed: float  # |v_b|, m/s (ground-relative)
    n: int  # agent steps taken so far in this episode (1 after the first step)
    # Air-relative body velocities and airspeed (m/s); left out, they are the ground-relative
    # ones, as in still air.
    u_air: float | None = None
    w_air: float | None = None
    airspeed: float | None = None

    def __post_init__(self) -> None:
        if self.u_air is None:
            self.u_air = self.u
        if self.w_air is None:
            self.w_air = self.w
        if self.airspeed is None:
            self.airspeed = self.speed


@dataclass
class Outcome:
    """One step's result; ``reward`` is the sum of the ``end`` and ``waypoint`` terms.

    ``success`` is meaningful on the terminating step only (False on every other step)."""

    reward: float
    terminated: bool
    reason: str | None
    terms: dict[str, float]
    success: bool = False


def _finite(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    return float(value)


def _positive(name: str, value: object) -> float:
    if _finite(name, value) <= 0:
        raise ValueError(f"{name} must be > 0, got {value!r}")
    return float(value)


def _is_seq(value: object) -> bool:
    return isinstance(value, Sequence) and not isinstance(value, (str, bytes))


class Manoeuvre(abc.ABC):
    name: ClassVar[str]

    def reset(self) -> None:  # noqa: B027 - most manoeuvres remember nothing
        """Forget whatever was remembered from the previous episode."""

    @abc.abstractmethod
    def step(self, s: StepState) -> Outcome:
        """Reward and end condition for the state reached by one agent step."""


@dataclass
class _Memory:
    z_max: float = 0.0


_PITCH_89 = math.radians(89.0)
# Success thresholds (MANOEUVRES.md "Success").
DESCENT_MIN_DROP = 10.0  # m
DESCENT_MAX_K = 2.25  # end speed at most 1.5x the start speed
HOVER_PITCH_RANGE = (math.radians(70.0), math.radians(110.0))
HOVER_MAX_SPEED = 2.0  # m/s, sqrt(u^2 + w^2)
HOVER_MAX_RATE = 1.0  # rad/s
CLIMB_MIN_GAIN = 15.0  # m
_PITCH_M270 = math.radians(-270.0)


@dataclass(frozen=True)
class Descent(Manoeuvre):
    """Descent; the waypoint term is paid on every step, the terminating one included."""

    name: ClassVar[str] = "descent"
    x_lim: float = 30.0
    u_lim: float = 25.0
    w_climb: float = 1.0
    w_theta: float = 0.0
    w_wp: float = 0.0
    waypoints: tuple[tuple[float, float], ...] = ()
    v0: float = 15.0
    # Mutable per-episode memory inside the frozen parameters; not part of equality or hashing.
    _mem: _Memory = field(default_factory=_Memory, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        _positive("x_lim", self.x_lim)
        _positive("u_lim", self.u_lim)
        # Negative weights could zero the end-reward denominator.
        if _finite("w_climb", self.w_climb) < 0:
            raise ValueError(f"w_climb must be >= 0, got {self.w_climb!r}")
        _finite("w_theta", self.w_theta)
        _finite("w_wp", self.w_wp)
        _positive("v0", self.v0)
        wps = self.waypoints
        if not _is_seq(wps) or not all(_is_seq(p) and len(p) == 2 for p in wps):
            raise ValueError(f"waypoints must be a sequence of (x, z) pairs, got {wps!r}")
        pairs = tuple((_finite("waypoints x", x), _finite("waypoints z", z)) for x, z in wps)
        object.__setattr__(self, "waypoints", pairs)  # lists from a config become tuples

    def reset(self) -> None:
        self._mem.z_max = 0.0

    def step(self, s: StepState) -> Outcome:
        self._mem.z_max = z_max = max(self._mem.z_max, s.z)
        waypoint = self.w_wp * sum(
            1.0 / (math.hypot(s.x - xi, s.z - zi) + 0.01) for xi, zi in self.waypoints if s.x <= xi
        )
        # Air-relative: the start is v0 of airspeed whatever the wind, so k = 1 at the start.
        k = s.airspeed**2 / self.v0**2
        terms = {"waypoint": waypoint, "end": 0.0, "k": k, "z_max": z_max}
        # Failures are checked before success, in this order. theta < -270 deg can never hold
        # with theta in (-180, 180] deg; it is kept to match the published definition.
        reason = None
        if s.x < 0.0:
            reason = "x_below_0"
        elif s.u_air > self.u_lim:  # the model's validity limits are air-relative
            reason = "u_above_u_lim"
        elif s.u_air < 0.0:
            reason = "u_below_0"
        elif s.theta > _PITCH_89:
            reason = "pitch_above_89"
        elif s.theta < _PITCH_M270:
            reason = "pitch_below_-270"
        success = False
        if reason is not None:
            terms["end"] = -1000.0
        elif s.x > self.x_lim:
            reason = "x_lim"
            terms["end"] = (
                (1.0 - self.w_theta * abs(s.theta))
                * s.z
                / (k * (1.0 + self.w_climb * (z_max - s.z)))
            )
            success = s.z >= DESCENT_MIN_DROP and k <= DESCENT_MAX_K
        return Outcome(terms["end"] + waypoint, reason is not None, reason, terms, success)


_HOVER_THETA_LO = math.radians(85.0)
_HOVER_THETA_HI = math.radians(95.0)


@dataclass(frozen=True)
class Hover(Manoeuvre):
    name: ClassVar[str] = "hover"
    hover_steps: int = 250

    def __post_init__(self) -> None:
        steps = self.hover_steps
        if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
            raise ValueError(f"hover_steps must be an integer >= 1, got {self.hover_steps!r}")

    def step(self, s: StepState) -> Outcome:
        if (
            abs(s.q) <= 0.01
            and _HOVER_THETA_LO <= s.theta <= _HOVER_THETA_HI
            and abs(s.u) <= 0.1
            and abs(s.w) <= 0.1
        ):
            r = 110.0 + s.z
            return Outcome(r, True, "hover_reached", {"end": r}, True)
        if s.n >= self.hover_steps:
            r = (
                100.0
                / (1.0 + abs(s.q))
                / (1.0 + abs(math.pi / 2 - s.theta))
                / (1.0 + abs(s.u))
                / (1.0 + abs(s.w))
            )
            lo, hi = HOVER_PITCH_RANGE
            success = (lo <= s.theta <= hi and math.hypot(s.u, s.w) <= HOVER_MAX_SPEED
                       and abs(s.q) <= HOVER_MAX_RATE)
            return Outcome(r, True, "hover_time", {"end": r}, success)
        return Outcome(0.0, False, None, {"end": 0.0})


@dataclass(frozen=True)
class Turnaround(Manoeuvre):
    name: ClassVar[str] = "turnaround"
    w_climb: float = 1.0

    def __post_init__(self) -> None:
        _positive("w_climb", self.w_climb)

    def step(self, s: StepState) -> Outcome:
        if s.x < 0.0:
            if s.n < 1:
                raise ValueError(f"n must be >= 1 when the episode ends, got {s.n!r}")
            r = 1.0 + (100.0 / s.n) / (self.w_climb * (1.0 + abs(s.z)))
            return Outcome(r, True, "turned_around", {"end": r}, True)
        return Outcome(0.0, False, None, {"end": 0.0})


@dataclass(frozen=True)
class Climb(Manoeuvre):
    name: ClassVar[str] = "climb"
    x_lim: float = 30.0
    w_theta: float = 0.0

    def __post_init__(self) -> None:
        _positive("x_lim", self.x_lim)
        _finite("w_theta", self.w_theta)

    def step(self, s: StepState) -> Outcome:
        # Reaching x_lim wins over a low speed on the same step.
        if s.x > self.x_lim:
            r = -s.z + 10.0 * (1.0 - self.w_theta * abs(s.theta))
            return Outcome(r, True, "x_lim", {"end": r}, -s.z >= CLIMB_MIN_GAIN)
        if s.u_air < 7.0:
            return Outcome(-100.0, True, "u_below_7", {"end": -100.0})
        return Outcome(0.0, False, None, {"end": 0.0})


_CLASSES: dict[str, type[Manoeuvre]] = {
    "descent": Descent,
    "hover": Hover,
    "turnaround": Turnaround,
    "climb": Climb,
}

MANOEUVRE_PARAMS: dict[str, tuple[str, ...]] = {
    name: tuple(f.name for f in fields(cls) if f.init) for name, cls in _CLASSES.items()
}


def make_manoeuvre(name: str, **params: object) -> Manoeuvre:
    """Build the manoeuvre ``name`` with the given parameters (others keep their defaults)."""
    if name not in _CLASSES:
        raise ValueError(f"unknown manoeuvre {name!r}; valid names: {', '.join(MANOEUVRES)}")
    valid = MANOEUVRE_PARAMS[name]
    unknown = sorted(set(params) - set(valid))
    if unknown:
        raise ValueError(
            f"manoeuvre {name!r} does not take parameter(s) {', '.join(unknown)}; "
            f"valid parameters: {', '.join(valid) or '(none)'}"
        )
    return _CLASSES[name](**params)
