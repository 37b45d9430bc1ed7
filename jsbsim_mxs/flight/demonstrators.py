"""Demonstrators: hand-written controllers a policy can be taught to imitate (`train.imitate`,
jsbsim_mxs.training.imitate). Each is a factory that takes an env just reset and returns the
episode's controller, `info -> action` (the env's action, from the step's `info`), called once a
step in order.

standard_recovery
    The open-loop standard spin recovery (`jsbsim_mxs.flight.spin.standard_recovery`) for the
    `spin_recovery` manoeuvre on MXS6-v0, timed from the episode's start and turned against the
    spin's yaw rate there. It drives the elevator from its present deflection (`info["elevator"]`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

from ..aero import physics
from .spin import standard_recovery

Controller = Callable[[dict[str, Any]], np.ndarray]


class Demonstrator(NamedTuple):
    manoeuvre: str  # the manoeuvre it flies
    six_dof: bool  # on MXS6-v0 (else MXS-v0)
    start: Callable[[Any], Controller]  # env just reset -> the episode's controller


def standard_recovery_controller(env: Any, **timing: float) -> Controller:
    """The standard recovery for an MXS6-v0 env just reset into a spin, with `timing` any of
    `standard_recovery`'s forward_deg, opposite_s, pull_deg and pull_s (else its own)."""
    direction = math.copysign(1.0, env.sim.state()[12])  # the spin's yaw rate at the start
    steps = [0]

    def act(info: dict[str, Any]) -> np.ndarray:
        t = steps[0] * physics.CONTROL_DT
        steps[0] += 1
        return standard_recovery(t, direction, info["elevator"], **timing)

    return act


DEMONSTRATORS: dict[str, Demonstrator] = {
    "standard_recovery": Demonstrator("spin_recovery", True, standard_recovery_controller),
}
