"""Demonstrators: hand-written controllers a policy can be taught to imitate (`train.imitate`,
jsbsim_mxs.training.imitate). Each is a factory that takes an env just reset and returns the
episode's controller, `info -> action` (the env's action, from the step's `info`), called once a
step in order.

standard_recovery
    The open-loop standard spin recovery (`jsbsim_mxs.flight.spin.standard_recovery`) for the
    `spin_recovery` manoeuvre on MXS6-v0, timed from the episode's start and turned against the
    spin's yaw rate there. It drives the elevator from its present deflection (`info["elevator"]`).
powered_recovery
    A closed-loop recovery for the same manoeuvre that uses what the standard one leaves out, the
    MXS2's thrust (more than its weight) and its angle of attack (`powered_recovery_controller`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

from ..aero import physics
from .spin import FULL_AILERON, FULL_RUDDER, LEVEL_TRIM, RATE_LIMIT, rate_towards, standard_recovery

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


def powered_recovery_controller(env: Any, forward_deg: float = -5.0, stop_rate: float = 1.0,
                                stop_s: tuple[float, float] = (0.2, 1.0),
                                alpha_deg: float = 12.0, alpha_gain: float = 4.0,
                                level_pitch_deg: float = -5.0, bank_gain: float = 1.0,
                                roll_damping: float = 0.1) -> Controller:
    """A closed-loop spin recovery for an MXS6-v0 env just reset into a spin, in three phases:
    1. stop the rotation as the standard recovery does (power off, full opposite rudder, elevator
       to `forward_deg`) until the yaw rate falls below `stop_rate` rad/s, within `stop_s` s;
    2. pull out at full power: the elevator rate `alpha_gain` × (α target − α) holds α near
       `alpha_deg` (near the section's maximum lift, so the tightest pull-out), until the pitch
       rises above `level_pitch_deg`;
    3. the 15 m/s trim's elevator and throttle, the pitch held at 0 by 5 × its error (rad/s).
    Ailerons level the wings from phase 2 on (−`bank_gain` × bank − `roll_damping` × roll rate).
    Its numbers: a small scan on seed 0's starts (docs/LATERAL.md). It reads the true state
    (a demonstrator may: it only labels)."""
    sim = env.sim
    direction = math.copysign(1.0, sim.state()[12])
    memory = {"phase": 0, "steps": 0}

    def act(info: dict[str, Any]) -> np.ndarray:
        t = memory["steps"] * physics.CONTROL_DT
        memory["steps"] += 1
        state = sim.state()
        p, r = state[10], state[12]
        pitch = sim.fdm["attitude/theta-rad"]
        if memory["phase"] == 0 and t >= stop_s[0] and (abs(r) < stop_rate or t >= stop_s[1]):
            memory["phase"] = 1
        if memory["phase"] == 1 and pitch > math.radians(level_pitch_deg):
            memory["phase"] = 2
        elevator = info["elevator"]
        if memory["phase"] == 0:
            return _action(rate_towards(math.radians(forward_deg), elevator), 0.0, 0.0,
                           direction * FULL_RUDDER)
        aileron = min(max(-bank_gain * sim.bank - roll_damping * p, -FULL_AILERON),
                      FULL_AILERON)
        if memory["phase"] == 1:
            return _action(alpha_gain * (math.radians(alpha_deg) - sim.alpha), 1.0, aileron, 0.0)
        rate = (math.radians(LEVEL_TRIM[0]) - elevator) / physics.CONTROL_DT - 5.0 * pitch
        return _action(rate, LEVEL_TRIM[1], aileron, 0.0)

    return act


def _action(rate: float, throttle: float, aileron: float, rudder: float) -> np.ndarray:
    """An MXS6-v0 action, the elevator rate within its bound."""
    rate = min(max(rate, -RATE_LIMIT), RATE_LIMIT)
    return np.array([rate, throttle, aileron, rudder], np.float32)


DEMONSTRATORS: dict[str, Demonstrator] = {
    "standard_recovery": Demonstrator("spin_recovery", True, standard_recovery_controller),
    "powered_recovery": Demonstrator("spin_recovery", True, powered_recovery_controller),
}
