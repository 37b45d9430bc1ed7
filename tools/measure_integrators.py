"""Measure JSBSim's accuracy and speed on the MXS2 for integrators and frames per control step.

Flies the fidelity sequences (doublet, pull-up, push-over) and an agent-like random sequence
(elevator rate up to 60 deg/s, a new random throttle every step) through JSBSim and through the
reference model integrated with RK4 at 0.5 ms, and prints the worst position and pitch error
over 2 s with the wrapper's control steps per second. Usage:

    python tools/measure_integrators.py [--frames 2 4 8] [--integrators 3 4 5]
"""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np

from jsbsim_mxs.aero.fits import load_fits
from jsbsim_mxs.flight import fidelity
from jsbsim_mxs.flight.sim import Simulator
from jsbsim_mxs.usage import run_tool

NAMES = {1: "Euler", 2: "trapezoidal", 3: "AB2", 4: "AB3", 5: "AB4"}


def random_controls(fits, steps: int = fidelity.STEPS, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    trim = fits.published_trim(15.0)
    eta = math.radians(trim.elevator_deg)
    rows = []
    for _ in range(steps):
        eta = float(np.clip(eta + rng.uniform(-1, 1) * math.radians(60) * 0.01,
                            -math.radians(30), math.radians(30)))
        rows.append((eta, rng.uniform(0.0, 1.0)))
    return np.array(rows)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, nargs="+", default=[2, 4, 8])
    ap.add_argument("--integrators", type=int, nargs="+", default=[3, 4, 5])
    args = ap.parse_args()
    fits = load_fits()
    sequences = fidelity.control_sequences(fits)
    sequences["random"] = random_controls(fits)
    print("reference: RK4 at 0.5 ms ...", flush=True)
    refs = {k: fidelity.reference_trajectory(fits, c, substeps=20) for k, c in sequences.items()}
    print(f"{'integrator':>11} {'frames':>6} " + " ".join(f"{k:>19}" for k in sequences)
          + f" {'steps/s':>9}")
    for integ in args.integrators:
        for frames in args.frames:
            sim = Simulator(frames_per_step=frames,
                            integrators={k: integ for k in fidelity.INTEGRATOR_PROPERTIES})
            cells = []
            for name, controls in sequences.items():
                a = fidelity.compare(fidelity.jsbsim_trajectory(sim, fits, controls), refs[name])
                cells.append(f"{a.position_m * 100:7.2f}cm {a.pitch_deg:6.3f}°")
            rate = fidelity.step_rate(sim, 1.0)
            print(f"{NAMES[integ]:>11} {frames:>6} " + " ".join(f"{c:>19}" for c in cells)
                  + f" {rate:9.0f}", flush=True)


if __name__ == "__main__":
    sys.exit(run_tool(main))
