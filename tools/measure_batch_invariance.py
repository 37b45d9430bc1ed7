"""Does flying episodes in lockstep change them? Measured for SB3's predict and for ours.

Flies N seeded episodes of each of RUN's manoeuvres, with the run's own start noise, twice: in
lockstep (one policy call per step on the batch) and one at a time (`evaluate.fly_episode`), once
with SB3's `model.predict` and once with `lockstep.DeterministicPolicy`, and prints per manoeuvre
how many episodes came out identical and the largest terminal-reward difference. Usage:

    python tools/measure_batch_invariance.py RUN [--episodes 20]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from jsbsim_mxs.envs.env import MXSEnv
from jsbsim_mxs.evaluation import robustness
from jsbsim_mxs.evaluation.evaluate import fly_episode, load_model
from jsbsim_mxs.evaluation.lockstep import DeterministicPolicy
from jsbsim_mxs.training.train import load_run_config
from jsbsim_mxs.usage import run_tool


class SB3Batch:
    """SB3's own predict, on the batch, in the interface `fly_lockstep` calls."""

    def __init__(self, model) -> None:
        self.model = model

    def actions(self, obs):
        return self.model.predict(obs, deterministic=True)[0]

    def predict(self, obs, deterministic=True):
        return self.model.predict(obs, deterministic=deterministic)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run")
    ap.add_argument("--episodes", type=int, default=20)
    args = ap.parse_args()
    run = Path(args.run)
    model = load_model(run)
    kwargs = load_run_config(run).env_kwargs()
    envs = [MXSEnv(**kwargs) for _ in range(args.episodes)]
    level = robustness.Level("run's own start")
    seeds = list(range(args.episodes))
    for label, policy in (("SB3 predict", SB3Batch(model)),
                          ("DeterministicPolicy", DeterministicPolicy(model))):
        for m in envs[0].manoeuvre_names:
            options = robustness.reset_options(level, m, envs[0].multi)
            batch = robustness.fly_lockstep(policy, envs, seeds, options)
            alone = []
            for s in seeds:
                _, e = fly_episode(policy, envs[0], seed=s, options=options)
                alone.append((e["success"], e["terminal_reward"], e["end_reason"], e["steps"]))
            same = sum(a == b for a, b in zip(batch, alone, strict=True))
            worst = max(abs(a[1] - b[1]) for a, b in zip(batch, alone, strict=True))
            print(f"{label:20} {m:10} identical {same}/{len(seeds)}, "
                  f"max |terminal reward difference| {worst:.3g}")


if __name__ == "__main__":
    sys.exit(run_tool(main))
