"""How closely the JSBSim aircraft flies the reference model: scripted controls and comparisons.

Used by the fidelity tests, `tools/measure_integrators.py` and `jsbsim-mxs validate`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ..aero.fits import Fits
from ..aero.model import ReferenceModel, published_start
from .sim import Simulator, Start

STEPS = 200  # 2 s at 0.01 s
INTEGRATOR_PROPERTIES = tuple(f"simulation/integrator/{a}/{b}" for a in ("rate", "position")
                              for b in ("rotational", "translational"))


def control_sequences(fits: Fits, steps: int = STEPS) -> dict[str, np.ndarray]:
    """Rows of (elevator rad, throttle) per 0.01 s step, from the published 15 m/s trim."""
    trim = fits.published_trim(15.0)
    eta0, tau0 = math.radians(trim.elevator_deg), trim.throttle
    t = np.arange(steps) * 0.01
    doublet = np.full(steps, eta0)
    doublet[(t >= 0.25) & (t < 0.75)] += math.radians(10.0)
    doublet[(t >= 0.75) & (t < 1.25)] -= math.radians(10.0)
    full = math.radians(fits.elevator.limit_deg)
    return {
        "doublet": np.column_stack([doublet, np.full(steps, tau0)]),
        "pullup": np.column_stack([np.full(steps, full), np.ones(steps)]),
        "pushover": np.column_stack([np.full(steps, -full), np.zeros(steps)]),
    }


def reference_trajectory(fits: Fits, controls: np.ndarray, substeps: int = 40) -> np.ndarray:
    """The reference model from the published start, RK4 at 0.01/substeps s: (x, z, u, w, θ, q)."""
    return ReferenceModel(fits).integrate(published_start(fits), controls, substeps=substeps)


def reference_trajectories(fits: Fits, controls: dict[str, np.ndarray],
                           substeps: int = 40) -> dict[str, np.ndarray]:
    """`reference_trajectory` of each of `controls` (of one length), flown side by side."""
    names = list(controls)
    start = np.repeat(published_start(fits)[:, None], len(names), axis=1)
    both = np.stack([controls[n] for n in names], axis=-1)  # (steps, 2, flights)
    out = ReferenceModel(fits).integrate(start, both, substeps=substeps)
    return {n: out[:, :, k] for k, n in enumerate(names)}


def jsbsim_trajectory(sim: Simulator, fits: Fits, controls: np.ndarray) -> np.ndarray:
    s0 = published_start(fits)
    sim.reset(Start(u=s0[2], w=s0[3], theta=s0[4], elevator=controls[0, 0],
                    throttle=controls[0, 1]))
    out = np.empty((len(controls), 6))
    for i, (eta, tau) in enumerate(controls):
        sim.set_controls(eta, tau)
        s = sim.step()
        out[i] = (s[0], s[2], s[3], s[5], sim.pitch_unwrapped, s[11])
    return out


@dataclass(frozen=True)
class Agreement:
    position_m: float
    pitch_deg: float

    def __str__(self) -> str:
        return f"max position error {self.position_m * 100:.2f} cm, pitch {self.pitch_deg:.3f}°"


def compare(a: np.ndarray, b: np.ndarray) -> Agreement:
    pos = float(np.max(np.hypot(a[:, 0] - b[:, 0], a[:, 1] - b[:, 1])))
    dtheta = np.angle(np.exp(1j * (a[:, 4] - b[:, 4])))
    return Agreement(pos, float(np.degrees(np.max(np.abs(dtheta)))))


def step_rate(sim: Simulator, seconds: float = 1.0) -> float:
    """Control steps per second of the bare wrapper (set controls, step, read state)."""
    sim.reset(Start(15.0, 0.5, 0.03, elevator=-0.07, throttle=0.25))
    n, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        for _ in range(200):
            sim.set_controls(-0.07, 0.25)
            sim.step()
        n += 200
        sim.reset(Start(15.0, 0.5, 0.03, elevator=-0.07, throttle=0.25))
    return n / (time.perf_counter() - start)


def force_agreement(sim: Simulator, fits: Fits, n_states: int = 300,
                    seed: int = 0) -> dict[str, float]:
    """Worst force/moment error at random states, as a fraction of the largest reference value."""
    rng = np.random.default_rng(seed)
    model = ReferenceModel(fits)
    got, ref = [], []
    for _ in range(n_states):
        v, a = rng.uniform(3.0, 30.0), rng.uniform(-np.pi, np.pi)
        q, eta = rng.uniform(-6.0, 6.0), rng.uniform(-1.0, 1.0) * math.radians(30.0)
        tau = rng.uniform(0.0, 1.0)
        s = sim.reset(Start(v * math.cos(a), v * math.sin(a), 0.0, q=q, elevator=eta,
                            throttle=tau))
        got.append(sim.forces())
        e = model.effects(s[3], s[5], s[11], eta, tau)
        ref.append((float(e["fx_body_n"]), float(e["fz_body_n"]), float(e["my_cg_nm"])))
    g, r = np.array(got), np.array(ref)
    scale = np.max(np.abs(r), axis=0)
    err = np.max(np.abs(g - r), axis=0) / scale
    return {"fx": float(err[0]), "fz": float(err[1]), "my": float(err[2])}


def report(fits: Fits, n_states: int = 300) -> dict[str, object]:
    sim = Simulator()
    out: dict[str, object] = {"forces_max_error_fraction": force_agreement(sim, fits, n_states)}
    traj = {}
    sequences = control_sequences(fits)
    references = reference_trajectories(fits, sequences)
    for name, controls in sequences.items():
        a = compare(jsbsim_trajectory(sim, fits, controls), references[name])
        traj[name] = {"position_cm": round(a.position_m * 100, 3),
                      "pitch_deg": round(a.pitch_deg, 4)}
    out["trajectories_2s"] = traj
    return out


def format_report(r: dict[str, object]) -> str:
    f = r["forces_max_error_fraction"]
    lines = ["Forces and moment, worst error over random states (fraction of the largest value):",
             "  " + "  ".join(f"{k} {v:.2e}" for k, v in f.items()),  # type: ignore[union-attr]
             "Trajectories over 2 s from the published start, JSBSim vs reference RK4:"]
    for name, a in r["trajectories_2s"].items():  # type: ignore[union-attr]
        lines.append(f"  {name:9} position {a['position_cm']:.2f} cm   pitch {a['pitch_deg']:.3f}°")
    return "\n".join(lines)
