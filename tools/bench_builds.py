"""The longitudinal build against the 6-DoF file: JSBSim frames/s and MXS-v0 steps/s, both ways.

MXS-v0 loads `aircraft/mxs2/mxs2_longitudinal.xml`; without that file it loads `mxs2.xml` with
the lateral aerodynamics off (the same bits, docs/AIRCRAFT.md). This flies both, interleaved over
--trials trials (CPU time, medians): raw JSBSim frames/s of each file, and env steps/s under
random actions in calm air and in the `outdoor` condition. For scale it also runs JSBSim's own
c172x and `ball` from the jsbsim package's root. Prints JSON. Pin it to one core:

    taskset -c 1 python tools/bench_builds.py [--trials 9] [--steps 3000]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

import jsbsim
import numpy as np

from jsbsim_mxs.usage import run_tool


def _frames_per_s(fdm, frames: int) -> float:
    c0 = time.process_time()
    for _ in range(frames):
        fdm.run()
    return frames / (time.process_time() - c0)


def _stock(model: str):
    # JSBSim prints the stock files' load warnings on stdout (the JSON's stream): to stderr.
    sys.stdout.flush()
    saved = os.dup(1)
    os.dup2(2, 1)
    try:
        fdm = jsbsim.FGFDMExec(None)
        fdm.set_debug_level(0)
        fdm.load_model(model)
        # c172x and ball declare <output> files: JSBSim would write them into the working
        # folder (30 MB for c172x) and time the disk too.
        fdm.disable_output()
    finally:
        os.dup2(saved, 1)
        os.close(saved)
    fdm["ic/h-sl-ft"], fdm["ic/vc-kts"] = 30000.0, 100.0
    fdm.run_ic()
    return fdm


def _env(root: Path | None, condition: dict):
    from jsbsim_mxs.envs.env import MXSEnv
    from jsbsim_mxs.flight.sim import Simulator

    env = MXSEnv("descent", **condition)
    if root is not None:
        env.sim = Simulator(root)
    env.reset(seed=0)
    return env


def _steps_per_s(env, actions: np.ndarray) -> float:
    c0 = time.process_time()
    for a in actions:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    return len(actions) / (time.process_time() - c0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=9)
    ap.add_argument("--steps", type=int, default=3000, help="env steps per trial (frames: 4x)")
    args = ap.parse_args()
    if args.trials < 1 or args.steps < 1:
        ap.error("--trials and --steps must be at least 1")

    from jsbsim_mxs.envs.options import CONDITIONS
    from jsbsim_mxs.flight.sim import Simulator, Start
    from jsbsim_mxs.paths import AIRCRAFT, LONGITUDINAL_BUILD, jsbsim_root

    with tempfile.TemporaryDirectory() as tmp:
        six_root = Path(tmp)  # the aircraft folder without its longitudinal build
        shutil.copytree(jsbsim_root() / "aircraft", six_root / "aircraft")
        (six_root / "aircraft" / AIRCRAFT / f"{AIRCRAFT}{LONGITUDINAL_BUILD}.xml").unlink()
        sims = {"longitudinal build": Simulator(), "6-DoF file": Simulator(six_root)}
        for sim in sims.values():
            sim.reset(Start(15.0, 0.0, 0.0))
            sim.set_controls(0.0, 0.5)
        stock = {name: _stock(name) for name in ("c172x", "ball")}
        envs = {f"{build}, {cond}": _env(root, kw)
                for build, root in (("longitudinal build", None), ("6-DoF file", six_root))
                for cond, kw in (("calm", {}), ("outdoor", CONDITIONS["outdoor"]))}
        actions = np.random.default_rng(0).uniform(-1, 1, (args.steps, 2)).astype(np.float32)
        frames: dict[str, list[float]] = {k: [] for k in (*sims, *stock)}
        steps: dict[str, list[float]] = {k: [] for k in envs}
        for _ in range(args.trials):
            for name, sim in sims.items():
                frames[name].append(_frames_per_s(sim.fdm, 4 * args.steps))
            for name, fdm in stock.items():
                frames[name].append(_frames_per_s(fdm, 4 * args.steps))
            for name, env in envs.items():
                steps[name].append(_steps_per_s(env, actions))

    def ratio(cond: str) -> float:
        return statistics.median(a / b for a, b in zip(
            steps[f"longitudinal build, {cond}"], steps[f"6-DoF file, {cond}"], strict=True))

    out = {"trials": args.trials, "steps": args.steps,
           "raw_frames_per_s": {k: round(statistics.median(v)) for k, v in frames.items()},
           "env_steps_per_s": {k: round(statistics.median(v)) for k, v in steps.items()},
           "longitudinal_over_6dof": {c: round(ratio(c), 3) for c in ("calm", "outdoor")}}
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    sys.exit(run_tool(main))
