"""Manoeuvres that need the lateral axes (the 6-DoF environment `jsbsim_mxs/MXS6-v0`).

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
    3. ends with ``R = 50 min(|Phi| / (2 pi), 1)`` on passing the end of the box, ``x > x_lim``
       (reason ``x_lim``): credit for the part of the roll flown;
    4. otherwise pays 0.

    Defaults: ``y_lim`` 5 m, ``z_lim`` 5 m, ``x_lim`` 60 m, ``u_min`` 5 m/s, ``level_deg`` 15,
    ``level_rate`` 1 rad/s. Success: the episode ends by ``rolled``. A cut episode (time
    limit, divergence) pays its last step's reward (0) and never succeeds.

Positions are ground-relative metres from the start (x north, y east, z down), like the
published manoeuvres' confined space.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from .rewards import Manoeuvre, Outcome, _positive

LATERAL_MANOEUVRES = ("roll",)
TWO_PI = 2.0 * math.pi


@dataclass(slots=True)
class StepState6:
    x: float       # m north of the start
    y: float       # m east of the start
    z: float       # m below the start
    u_air: float   # air-relative body x velocity, m/s
    phi: float     # Euler bank angle, rad, (-pi, pi]
    p: float       # body roll rate, rad/s
    n: int         # agent steps so far (1 after the first)
    dt: float = 0.01


@dataclass
class Roll(Manoeuvre):
    name: ClassVar[str] = "roll"
    y_lim: float = 5.0
    z_lim: float = 5.0
    x_lim: float = 60.0
    u_min: float = 5.0
    level_deg: float = 15.0
    level_rate: float = 1.0

    def __post_init__(self) -> None:
        for k in ("y_lim", "z_lim", "x_lim", "u_min", "level_deg", "level_rate"):
            setattr(self, k, _positive(k, getattr(self, k)))
        self.turned = 0.0

    def reset(self) -> None:
        self.turned = 0.0

    def step(self, s: StepState6) -> Outcome:  # type: ignore[override]
        self.turned += s.p * s.dt
        terms = {"turned": self.turned}
        if abs(s.y) > self.y_lim or abs(s.z) > self.z_lim:
            return Outcome(-100.0, True, "box", {**terms, "end": -100.0})
        if s.u_air < self.u_min:
            return Outcome(-100.0, True, "stall", {**terms, "end": -100.0})
        if (abs(self.turned) >= TWO_PI and abs(s.phi) <= math.radians(self.level_deg)
                and abs(s.p) <= self.level_rate):
            r = 100.0 + 50.0 * (1.0 - abs(s.y) / self.y_lim) * (1.0 - abs(s.z) / self.z_lim)
            return Outcome(r, True, "rolled", {**terms, "end": r}, success=True)
        if s.x > self.x_lim:
            r = 50.0 * min(abs(self.turned) / TWO_PI, 1.0)
            return Outcome(r, True, "x_lim", {**terms, "end": r})
        return Outcome(0.0, False, None, {**terms, "end": 0.0})


LATERAL_PARAMS = {"roll": ("y_lim", "z_lim", "x_lim", "u_min", "level_deg", "level_rate")}


def make_lateral_manoeuvre(name: str, **params: object) -> Roll:
    if name != "roll":
        raise ValueError(f"unknown lateral manoeuvre {name!r}")
    return Roll(**params)  # type: ignore[arg-type]
