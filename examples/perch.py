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

_PITCH_SCALE = math.radians(45.0)  # a pitch this far outside the window counts as radius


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
    w_best: float = param(100.0, ge=0, doc="weight of the closest-approach term")
    perch_reward: float = param(300.0, gt=0, doc="end reward for perching")
    fail_reward: float = param(-10.0, le=0, doc="end reward for leaving the space")
    # Not parameters (init=False): the pitch window in radians, worked out once in check(),
    # and per-episode memory: the closeness to perching at the best moment so far.
    _pitch: tuple[float, float] = field(default=(0.0, 0.0), init=False, repr=False,
                                        compare=False)
    _best: float = field(default=0.0, init=False, repr=False, compare=False)

    def check(self) -> None:
        if self.min_pitch_deg > self.max_pitch_deg:
            raise ValueError(f"min_pitch_deg must be <= max_pitch_deg, got {self.min_pitch_deg} "
                             f"> {self.max_pitch_deg}")
        if self.radius >= min(self.floor, self.overshoot):
            raise ValueError(f"radius must be smaller than floor and overshoot, got {self.radius}")
        # Once here, not every step: the env steps ~30,000 times a second.
        self._pitch = (math.radians(self.min_pitch_deg), math.radians(self.max_pitch_deg))

    def step(self, s: StepState) -> Outcome:
        xp, zp = self.ahead, self.below
        d = math.hypot(s.x - xp, s.z - zp)
        # How far from perching, in units of the success test: m <= 1 is exactly success.
        lo, hi = self._pitch
        excess = lo - s.theta if s.theta < lo else (s.theta - hi if s.theta > hi else 0.0)
        m = max(d / self.radius, s.speed / self.max_speed,
                1.0 + excess / _PITCH_SCALE if excess > 0.0 else 0.0)
        # Closest approach so far, as closeness c = 1 / max(m, 1) in (0, 1]: paying each new
        # best's gain sums to w_best (c_best - c_first), so it leads toward perching (in place,
        # speed and pitch together) and cannot be farmed; the first step sets the mark.
        c = 1.0 / max(m, 1.0)
        gain = 0.0 if s.n <= 1 else self.w_best * max(c - self._best, 0.0)
        if s.n <= 1 or c > self._best:
            self._best = c
        terms = {"end": 0.0, "best": gain, "margin": m, "distance": d}
        # Leaving the confined space ends it first, in this order.
        if s.x < 0.0:
            reason = "behind_start"
        elif s.x > xp + self.overshoot:
            reason = "hit_wall"
        elif s.z > zp + self.floor:
            reason = "hit_ground"
        elif s.z < zp - self.ceiling:
            reason = "hit_ceiling"
        elif m <= 1.0:
            terms["end"] = self.perch_reward
            return Outcome(self.perch_reward + gain, True, "perched", terms, True)
        else:
            return Outcome(gain, False, None, terms)
        terms["end"] = self.fail_reward
        return Outcome(self.fail_reward + gain, True, reason, terms)

    def marks(self) -> dict[str, list[tuple[float, ...]]]:
        xp, zp = self.ahead, self.below
        ground, wall, top = zp + self.floor, xp + self.overshoot, zp - self.ceiling
        return {
            "waypoints": [(xp, zp)],
            # The bounds of the space that end the episode: ground, wall, ceiling (drawn 0.4 m
            # thick). The perch itself is a point: nothing holds it up that could be hit.
            "obstacles": [(-1.0, ground, wall, ground + 0.4),
                          (wall, top, wall + 0.4, ground + 0.4),
                          (-1.0, top - 0.4, wall, top)],
        }
