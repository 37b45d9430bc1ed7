"""A perched landing for the MXS2: a manoeuvre of your own, written against the public API.

Copy this file, change it, and name it in a run config (``manoeuvre = "perch.py:Perch"``,
relative to the config file) or in Python (``MXSEnv(manoeuvre="path/to/perch.py:Perch")``, or
import it and use the registered name ``"perch"``). docs/MANOEUVRE-API.md writes the reward,
the ends and the success test out as equations; examples/perch.toml trains it.

The aircraft starts in level flight at 15 m/s and must arrive at the perch, ``ahead`` metres
forward and ``below`` metres down, slow and nose-up (as a bird lands on a branch) without
leaving the confined space: the ground ``floor`` metres below the perch, a wall ``overshoot``
metres beyond it, a ceiling ``ceiling`` metres above it, and the way back behind the start.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar

from jsbsim_mxs import Manoeuvre, Outcome, StepState, param, register_manoeuvre


@register_manoeuvre
@dataclass
class Perch(Manoeuvre):
    """Arrive within ``radius`` of the perch at most ``max_speed`` fast, pitched nose-up."""

    name: ClassVar[str] = "perch"
    ahead: float = param(20.0, gt=0, doc="m forward of the start to the perch")
    below: float = param(5.0, doc="m below the start to the perch (negative: above)")
    radius: float = param(1.0, gt=0, doc="m from the perch that counts as arrived")
    max_speed: float = param(3.0, gt=0, doc="m/s, the fastest arrival that counts")
    min_pitch_deg: float = param(45.0, ge=-180, le=180, doc="deg, least pitch on arrival")
    max_pitch_deg: float = param(135.0, ge=-180, le=180, doc="deg, most pitch on arrival")
    floor: float = param(5.0, gt=0, doc="m from the perch down to the ground")
    overshoot: float = param(2.0, gt=0, doc="m from the perch on to the wall beyond it")
    ceiling: float = param(15.0, gt=0, doc="m from the perch up to the ceiling")
    w_near: float = param(1.0, ge=0, doc="weight of the per-step closeness term")
    w_progress: float = param(1.0, ge=0, doc="reward per metre of approach to the perch")
    perch_reward: float = param(300.0, gt=0, doc="end reward for perching")
    fail_reward: float = param(-10.0, le=0, doc="end reward for leaving the space")
    # Not parameters (init=False): the pitch bounds in radians, worked out once in check(), and
    # the per-episode memory of the last step's distance to the perch.
    _pitch: tuple[float, float] = field(default=(0.0, 0.0), init=False, repr=False,
                                        compare=False)
    _last_d: float = field(default=0.0, init=False, repr=False, compare=False)

    def check(self) -> None:
        if self.min_pitch_deg > self.max_pitch_deg:
            raise ValueError(f"min_pitch_deg must be <= max_pitch_deg, got {self.min_pitch_deg} "
                             f"> {self.max_pitch_deg}")
        if self.radius >= min(self.floor, self.overshoot):
            raise ValueError(f"radius must be smaller than floor and overshoot, got {self.radius}")
        # Once here, not every step: the env steps ~30,000 times a second.
        self._pitch = (math.radians(self.min_pitch_deg), math.radians(self.max_pitch_deg))
        self.reset()

    def reset(self) -> None:
        self._last_d = math.hypot(self.ahead, self.below)  # every episode starts at (0, 0)

    def step(self, s: StepState) -> Outcome:
        xp, zp = self.ahead, self.below
        d = math.hypot(s.x - xp, s.z - zp)
        # Paid on every step, the last included: sums to w_progress (d_start - d_end), so it
        # leads toward the perch and cannot be farmed by going back and forth.
        progress = self.w_progress * (self._last_d - d)
        self._last_d = d
        # Leaving the confined space ends it first, in this order.
        if s.x < 0.0:
            reason = "behind_start"
        elif s.x > xp + self.overshoot:
            reason = "hit_wall"
        elif s.z > zp + self.floor:
            reason = "hit_ground"
        elif s.z < zp - self.ceiling:
            reason = "hit_ceiling"
        else:
            reason = None
        if reason is not None:
            return Outcome(self.fail_reward + progress, True, reason, {
                "end": self.fail_reward, "progress": progress, "near": 0.0, "distance": d})
        lo, hi = self._pitch
        if d <= self.radius and s.speed <= self.max_speed and lo <= s.theta <= hi:
            return Outcome(self.perch_reward + progress, True, "perched", {
                "end": self.perch_reward, "progress": progress, "near": 0.0, "distance": d}, True)
        # Dense shaping: more the closer and the slower, so slowing down near the perch pays far
        # more than flying past it (0.5 a step at 0.5 m and 1 m/s, 0.008 at the start). Farther
        # than radius or faster than max_speed it is below w_near / 2: hovering near the perch for
        # a whole 500-step episode earns less than 250, perching earns 300.
        near = self.w_near / ((1.0 + d / self.radius) * (1.0 + s.speed / self.max_speed))
        return Outcome(near + progress, False, None,
                       {"end": 0.0, "progress": progress, "near": near, "distance": d})

    def marks(self) -> dict[str, list[tuple[float, ...]]]:
        xp, zp = self.ahead, self.below
        ground, wall, top = zp + self.floor, xp + self.overshoot, zp - self.ceiling
        return {
            "waypoints": [(xp, zp)],
            # The perch post, the ground, the wall and the ceiling (0.4 m thick for the figure).
            "obstacles": [(xp - 0.1, zp + 0.15, xp + 0.1, ground),
                          (-1.0, ground, wall, ground + 0.4),
                          (wall, top, wall + 0.4, ground + 0.4),
                          (-1.0, top - 0.4, wall, top)],
        }
