"""Rewards and end conditions for the four published MXS2 manoeuvres.

They are defined and registered through the public manoeuvre API of ``jsbsim_mxs.manoeuvres``,
exactly as a user's own manoeuvre is (see docs/MANOEUVRE-API.md). Each manoeuvre is asked once
per 0.01 s agent step for an :class:`Outcome` of the state reached. Angles are radians; ``x``
and ``z`` are metres from the start with ``z`` positive downwards.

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

Success (docs/MANOEUVRES.md, "Success"; the paper has none) is decided on the step that ends the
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

import math
from dataclasses import dataclass, field, fields
from typing import ClassVar

from ..manoeuvres import (
    Manoeuvre,
    ManoeuvreError,
    Outcome,
    StepState,
    _register_builtin,
    make_manoeuvre,
    param,
)

__all__ = [
    "MANOEUVRES", "MANOEUVRE_PARAMS", "Climb", "Descent", "Hover", "Manoeuvre", "ManoeuvreError",
    "Outcome", "StepState", "Turnaround", "make_manoeuvre",
]


@dataclass
class _Memory:
    z_max: float = 0.0


_PITCH_89 = math.radians(89.0)
# Success thresholds (docs/MANOEUVRES.md, "Success").
DESCENT_MIN_DROP = 10.0  # m
DESCENT_MAX_K = 2.25  # end speed at most 1.5x the start speed
HOVER_PITCH_RANGE = (math.radians(70.0), math.radians(110.0))
HOVER_MAX_SPEED = 2.0  # m/s, sqrt(u^2 + w^2)
HOVER_MAX_RATE = 1.0  # rad/s
CLIMB_MIN_GAIN = 15.0  # m
_PITCH_M270 = math.radians(-270.0)


def _missed(*checks: tuple[bool, str]) -> str | None:
    """The failed parts of a success test, joined; None when every part passed."""
    return "; ".join(text for failed, text in checks if failed) or None


@_register_builtin
@dataclass(frozen=True)
class Descent(Manoeuvre):
    """Descent; the waypoint term is paid on every step, the terminating one included."""

    name: ClassVar[str] = "descent"
    x_lim: float = param(30.0, gt=0, doc="m ahead where the descent ends")
    u_lim: float = param(25.0, gt=0, doc="largest forward speed, m/s")
    # Negative weights could zero the end-reward denominator.
    w_climb: float = param(1.0, ge=0, doc="weight of any climb back from the deepest point")
    w_theta: float = param(0.0, doc="weight of the pitch penalty at the end")
    w_wp: float = param(0.0, doc="weight of the waypoint term")
    waypoints: tuple[tuple[float, float], ...] = param((), doc="(x, z) pairs, m, z down")
    v0: float = param(15.0, gt=0, settable=False, doc="start speed of k = speed^2 / v0^2")
    # Mutable per-episode memory inside the frozen parameters; not part of equality or hashing.
    _mem: _Memory = field(default_factory=_Memory, init=False, repr=False, compare=False)

    def marks(self) -> dict[str, list[tuple[float, ...]]]:
        return {"waypoints": list(self.waypoints)} if self.waypoints else {}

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
        success, missed = False, None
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
            drop = (f"dropped {s.z:.1f} m < {DESCENT_MIN_DROP:g} m" if s.z >= 0 else
                    f"climbed {-s.z:.1f} m, no {DESCENT_MIN_DROP:g} m drop")
            missed = _missed((s.z < DESCENT_MIN_DROP, drop),
                             (k > DESCENT_MAX_K, f"speed {math.sqrt(k):.2f}x start > "
                                                 f"{math.sqrt(DESCENT_MAX_K):g}x"))
        return Outcome(terms["end"] + waypoint, reason is not None, reason, terms, success, missed)


_HOVER_THETA_LO = math.radians(85.0)
_HOVER_THETA_HI = math.radians(95.0)


@_register_builtin
@dataclass(frozen=True)
class Hover(Manoeuvre):
    name: ClassVar[str] = "hover"
    hover_steps: int = param(250, ge=1, doc="steps after which the closeness score ends it")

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
            speed = math.hypot(s.u, s.w)
            missed = _missed(
                (not lo <= s.theta <= hi, f"pitch {math.degrees(s.theta):.0f} deg outside "
                                          f"{math.degrees(lo):.0f}..{math.degrees(hi):.0f}"),
                (speed > HOVER_MAX_SPEED, f"speed {speed:.1f} > {HOVER_MAX_SPEED:g} m/s"),
                (abs(s.q) > HOVER_MAX_RATE,
                 f"pitch rate {abs(s.q):.2f} > {HOVER_MAX_RATE:g} rad/s"))
            return Outcome(r, True, "hover_time", {"end": r}, missed is None, missed)
        return Outcome(0.0, False, None, {"end": 0.0})


@_register_builtin
@dataclass(frozen=True)
class Turnaround(Manoeuvre):
    name: ClassVar[str] = "turnaround"
    w_climb: float = param(1.0, gt=0, doc="weight of the height change")

    def step(self, s: StepState) -> Outcome:
        if s.x < 0.0:
            if s.n < 1:
                raise ValueError(f"n must be >= 1 when the episode ends, got {s.n!r}")
            r = 1.0 + (100.0 / s.n) / (self.w_climb * (1.0 + abs(s.z)))
            return Outcome(r, True, "turned_around", {"end": r}, True)
        return Outcome(0.0, False, None, {"end": 0.0})


@_register_builtin
@dataclass(frozen=True)
class Climb(Manoeuvre):
    name: ClassVar[str] = "climb"
    x_lim: float = param(30.0, gt=0, doc="m ahead where the climb ends")
    w_theta: float = param(0.0, doc="weight of the pitch penalty at the end")

    def step(self, s: StepState) -> Outcome:
        # Reaching x_lim wins over a low speed on the same step.
        if s.x > self.x_lim:
            r = -s.z + 10.0 * (1.0 - self.w_theta * abs(s.theta))
            missed = _missed((-s.z < CLIMB_MIN_GAIN,
                              f"climbed {-s.z:.1f} m < {CLIMB_MIN_GAIN:g} m"))
            return Outcome(r, True, "x_lim", {"end": r}, missed is None, missed)
        if s.u_air < 7.0:
            return Outcome(-100.0, True, "u_below_7", {"end": -100.0})
        return Outcome(0.0, False, None, {"end": 0.0})


# The published four, registered above through the same API as any other manoeuvre.
_PUBLISHED = (Descent, Hover, Turnaround, Climb)
MANOEUVRES = tuple(cls.name for cls in _PUBLISHED)
MANOEUVRE_PARAMS: dict[str, tuple[str, ...]] = {
    cls.name: tuple(f.name for f in fields(cls) if f.init) for cls in _PUBLISHED
}
