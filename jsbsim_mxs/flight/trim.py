"""Level-flight trim of the JSBSim aircraft: alpha, elevator and throttle with no acceleration."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .sim import Simulator, Start


class TrimError(RuntimeError):
    """No trim found (airspeed out of range, or Newton's method did not converge)."""


@dataclass(frozen=True)
class Trim:
    airspeed: float
    alpha: float      # rad; level flight, so pitch = alpha
    elevator: float   # rad, positive trailing edge up
    throttle: float
    residual: float   # largest |u-dot|, |w-dot| (m/s2), |q-dot| (rad/s2) left
    iterations: int

    def start(self) -> Start:
        """The level-flight start state at this trim."""
        return Start(u=self.airspeed * math.cos(self.alpha), w=self.airspeed * math.sin(self.alpha),
                     theta=self.alpha, elevator=self.elevator, throttle=self.throttle)


def _residual(sim: Simulator, airspeed: float, x: np.ndarray) -> np.ndarray:
    alpha, elevator, throttle = x
    sim.reset(Start(airspeed * math.cos(alpha), airspeed * math.sin(alpha), alpha,
                    elevator=elevator, throttle=throttle))
    return np.array(sim.accelerations())


def find_trim(sim: Simulator, airspeed: float, *, tol: float = 1e-9,
              max_iterations: int = 50) -> Trim:
    """Newton's method on the JSBSim model's own accelerations (finite-difference Jacobian)."""
    if not 10.0 <= airspeed <= 25.0:
        raise TrimError(f"trim airspeed must be within 10..25 m/s, got {airspeed:g}")
    # Start near the published trims: alpha and elevator fall and throttle rises with speed.
    x = np.array([math.radians(2.0 - 0.16 * (airspeed - 15.0)),
                  math.radians(-3.9 - 0.13 * (airspeed - 15.0)), 0.24 + 0.045 * (airspeed - 15.0)])
    h = np.array([1e-6, 1e-6, 1e-6])
    iterations = 0
    for iterations in range(1, max_iterations + 1):  # noqa: B007 - reported below
        r = _residual(sim, airspeed, x)
        if np.max(np.abs(r)) < tol:
            break
        jac = np.empty((3, 3))
        for j in range(3):
            dx = np.zeros(3)
            dx[j] = h[j]
            jac[:, j] = (_residual(sim, airspeed, x + dx)
                         - _residual(sim, airspeed, x - dx)) / (2 * h[j])
        step = np.linalg.solve(jac, -r)
        # Damp large steps: the curves are only locally smooth (stall is near).
        scale = min(1.0, 0.05 / max(float(np.max(np.abs(step))), 1e-300))
        x = x + scale * step
    r = _residual(sim, airspeed, x)
    res = float(np.max(np.abs(r)))
    if res > 1e-6:
        raise TrimError(f"no trim at {airspeed:g} m/s: residual {res:.3g} after "
                        f"{iterations} iterations")
    if not 0.0 <= x[2] <= 1.0 or abs(x[1]) > math.radians(30.0):
        raise TrimError(f"trim at {airspeed:g} m/s needs controls out of range "
                        f"(elevator {math.degrees(x[1]):.2f} deg, throttle {x[2]:.3f})")
    return Trim(airspeed, float(x[0]), float(x[1]), float(x[2]), res, iterations)
