"""Manoeuvres that need the lateral axes, for the 6-DoF environment `jsbsim_mxs/MXS6-v0`.

Defined and registered through the manoeuvre API (`jsbsim_mxs.manoeuvres`), like the published
four. They read the lateral fields of `StepState` (`y`, `phi`, `p`), which only MXS6-v0 fills in.

roll
    An aileron roll through a full turn inside a box. The roll angle turned is the integral of
    the body roll rate, ``Phi <- Phi + p dt`` each 0.01 s step (rectangle rule, ``p`` at the end
    of the step). Checked in this order every step:

    1. ends with ``R = -100`` if the aircraft leaves the box sideways or vertically,
       ``|y| > y_lim`` or ``|z| > z_lim`` (reason ``box``), or if its air-relative forward speed
       ``u_air`` drops below ``u_min`` (reason ``stall``);
    2. ends with ``R = 100 + 50 (1 - |y| / y_lim) (1 - |z| / z_lim)`` once the roll is complete
       and the wings are level again: ``|Phi| >= 2 pi``, ``|phi| <= level_deg`` (the Euler bank
       angle) and ``|p| <= level_rate`` (reason ``rolled``);
    3. ends with ``R = 0`` on passing the end of the box, ``x > x_lim`` (reason ``x_lim``);
    4. otherwise pays the roll turned on this step, ``R = w_roll (T_n - T_{n-1})`` with
       ``T_n = min(|Phi_n| / (2 pi), 1)``: over a whole roll these add up to ``w_roll``, and
       rolling back takes them back, so they are a potential-based shaping (they cannot be
       farmed, and they change which roll is best only through the episode's end).

    Defaults: ``y_lim`` 5 m, ``z_lim`` 5 m, ``x_lim`` 60 m, ``u_min`` 5 m/s, ``level_deg`` 15,
    ``level_rate`` 1 rad/s, ``w_roll`` 50. Success: the episode ends by ``rolled``. A cut
    episode (time limit, divergence) pays its last step's reward and never succeeds.

    Why the per-step term: with the credit for the part of the roll paid only at ``x_lim``
    (this reward's first form, ``R = 50 T`` there and 0 per step), PPO with the published
    settings learned in 500k steps to reach ``x_lim`` with part of a roll and never rolled
    (seed 0: 1 of its 2,092 training episodes ended ``rolled``); paying the turn as it happens
    tells the agent at once that the aileron is what pays.

spin_recovery
    From a developed spin (MXS6-v0 started with ``options["state"]`` a state of the spin, e.g.
    ``jsbsim_mxs.flight.spin.spin_starts``), back to wings-level flight above a floor, losing as
    little height as possible. Each step:

    1. ends with ``R = -100`` below the floor, ``z > z_floor`` (reason ``floor``);
    2. counts the step as level when the bank and the Euler pitch are within ``level_deg``, every
       body rate within ``rate_max`` and the airspeed within ``airspeed_range``; after
       ``hold_steps`` level steps in a row (``terms["held"]`` counts them) it ends with
       ``R = 100 + 100 (1 - max(z, 0) / z_floor)`` (reason ``recovered``, the success: less
       height lost pays more);
    3. otherwise pays the step's progress towards level flight, ``R = w_level (D_{n-1} - D_n)``,
       with ``D`` the distance from level flight in 0..1: the mean of the rotation
       ``min(|omega| / pi, 1)`` (body rates, rad/s), the attitude ``min(max(|phi|,
       |theta_euler|) / (pi/2), 1)`` and the airspeed outside ``airspeed_range``
       ``min(excess / 5 m/s, 1)`` (0 on the first step). Over an episode these add up to
       ``w_level (D_1 - D_end)``: a potential-based shaping like the roll's, which cannot be
       farmed and changes which recovery is best only through where the episode ends.

    Defaults: ``z_floor`` 60 m, ``level_deg`` 20, ``rate_max`` 0.5 rad/s, ``airspeed_range``
    9..25 m/s, ``hold_steps`` 20 (0.2 s), ``w_level`` 50. Episodes are cut at the env's 1000
    steps (10 s).

    Why the per-step term: with ``R = 0`` until the end, PPO (the roll's settings, 300k steps)
    never once recovered in training (513 episodes: 449 ``floor``, the other 64 cut at 10 s): from a
    spin, random surfaces never hold level flight for 0.2 s, so nothing tells the agent which
    way is level.

Positions are ground-relative metres from the start (x north, y east, z down), like the
published manoeuvres' confined space.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar

from ..aero import physics
from ..manoeuvres import Manoeuvre, Outcome, StepState, _register_builtin, param

LATERAL_MANOEUVRES = ("roll", "spin_recovery")
TWO_PI = 2.0 * math.pi


@dataclass
class _Turned:
    angle: float = 0.0


@_register_builtin
@dataclass(frozen=True)
class Roll(Manoeuvre):
    """A full aileron roll inside a box (needs MXS6-v0: it reads the roll rate and bank)."""

    name: ClassVar[str] = "roll"
    needs_lateral: ClassVar[bool] = True
    y_lim: float = param(5.0, gt=0, doc="half-width of the box, m")
    z_lim: float = param(5.0, gt=0, doc="half-height of the box, m")
    x_lim: float = param(60.0, gt=0, doc="m ahead where the box ends")
    u_min: float = param(5.0, gt=0, doc="smallest air-relative forward speed, m/s")
    level_deg: float = param(15.0, gt=0, le=90, doc="wings level within this bank, deg")
    level_rate: float = param(1.0, gt=0, doc="and this roll rate, rad/s")
    w_roll: float = param(50.0, ge=0, doc="reward for the roll turned, per full turn")
    _mem: _Turned = field(default_factory=_Turned, init=False, repr=False, compare=False)

    @property
    def turned(self) -> float:
        """The roll angle turned so far in this episode (rad)."""
        return self._mem.angle

    def reset(self) -> None:
        self._mem.angle = 0.0

    def step(self, s: StepState) -> Outcome:
        before = min(abs(self._mem.angle) / TWO_PI, 1.0)
        self._mem.angle = turned = self._mem.angle + s.p * physics.CONTROL_DT
        progress = self.w_roll * (min(abs(turned) / TWO_PI, 1.0) - before)
        terms = {"turned": turned, "roll": 0.0, "end": 0.0}
        if abs(s.y) > self.y_lim or abs(s.z) > self.z_lim:
            return Outcome(-100.0, True, "box", {**terms, "end": -100.0})
        if s.u_air < self.u_min:
            return Outcome(-100.0, True, "stall", {**terms, "end": -100.0})
        if (abs(turned) >= TWO_PI and abs(s.phi) <= math.radians(self.level_deg)
                and abs(s.p) <= self.level_rate):
            r = 100.0 + 50.0 * (1.0 - abs(s.y) / self.y_lim) * (1.0 - abs(s.z) / self.z_lim)
            return Outcome(r, True, "rolled", {**terms, "end": r}, success=True)
        if s.x > self.x_lim:
            return Outcome(0.0, True, "x_lim", terms)
        return Outcome(progress, False, None, {**terms, "roll": progress})


@dataclass
class _Held:
    steps: int = 0
    distance: float | None = None


@_register_builtin
@dataclass(frozen=True)
class SpinRecovery(Manoeuvre):
    """From a developed spin back to level flight above a floor (needs MXS6-v0)."""

    name: ClassVar[str] = "spin_recovery"
    needs_lateral: ClassVar[bool] = True
    z_floor: float = param(60.0, gt=0, doc="m below the start where the recovery has failed")
    level_deg: float = param(20.0, gt=0, le=90, doc="bank and pitch within this, deg")
    rate_max: float = param(0.5, gt=0, doc="every body rate within this, rad/s")
    airspeed_range: tuple[float, float] = param((9.0, 25.0), doc="airspeed within, m/s")
    hold_steps: int = param(20, gt=0, doc="level for this many steps in a row")
    w_level: float = param(50.0, ge=0, doc="weight of the progress towards level flight")
    _mem: _Held = field(default_factory=_Held, init=False, repr=False, compare=False)

    def check(self) -> None:
        lo, hi = self.airspeed_range
        if not 0 <= lo < hi:
            raise ValueError(f"airspeed_range must be (low, high) with 0 <= low < high, got "
                             f"{self.airspeed_range!r}")

    def reset(self) -> None:
        self._mem.steps = 0
        self._mem.distance = None

    def distance(self, s: StepState) -> float:
        """How far `s` is from level flight, 0..1 (the shaping's potential, see the module)."""
        rate = min(math.sqrt(s.p * s.p + s.q * s.q + s.r * s.r) / math.pi, 1.0)
        attitude = min(max(abs(s.phi), abs(s.pitch_euler)) / (math.pi / 2), 1.0)
        lo, hi = self.airspeed_range
        speed = min(max(lo - s.airspeed, s.airspeed - hi, 0.0) / 5.0, 1.0)
        return (rate + attitude + speed) / 3.0

    def step(self, s: StepState) -> Outcome:
        before, now = self._mem.distance, self.distance(s)
        self._mem.distance = now
        progress = 0.0 if before is None else self.w_level * (before - now)
        if s.z > self.z_floor:
            return Outcome(-100.0, True, "floor", {"end": -100.0, "lost": s.z})
        limit = math.radians(self.level_deg)
        lo, hi = self.airspeed_range
        level = (abs(s.phi) <= limit and abs(s.pitch_euler) <= limit
                 and max(abs(s.p), abs(s.q), abs(s.r)) <= self.rate_max
                 and lo <= s.airspeed <= hi)
        self._mem.steps = self._mem.steps + 1 if level else 0
        held = float(self._mem.steps)
        if self._mem.steps >= self.hold_steps:
            r = 100.0 + 100.0 * (1.0 - max(s.z, 0.0) / self.z_floor)
            return Outcome(r, True, "recovered", {"end": r, "lost": s.z, "held": held},
                           success=True)
        return Outcome(progress, False, None, {"end": 0.0, "lost": s.z, "progress": progress,
                                               "held": held})
