"""The `jsbsim-mxs sweep` subcommand: run, continue or report a sweep declared in a TOML file."""

from __future__ import annotations

import argparse
import importlib.util
from pathlib import Path
from typing import Any

from .sweep import SweepError, check_sweep_folder, load_sweep

EXAMPLE = """a sweep file (see jsbsim_mxs/sweeps/ for more):

  description = "Run E: learning rate and rollout length"
  presets = ["E"]                 # and/or configs = ["my_run.toml"] (paths relative to the file)
  seeds = [0, 1, 2]               # or a count: seeds = 5 means 0..4

  [set]                           # fixed for every trial, any dotted config key
  "train.timesteps" = 200_000

  [search]
  method = "grid"                 # grid | random | optuna
  metric = "terminal_reward"      # or "success"; the evaluation during training
  # samples = 8                   # configurations to draw (random, optuna)
  # max_trials = 40               # the budget: refuse a sweep of more trials

  [search.space]
  "ppo.learning_rate" = [1e-4, 3e-4]               # a list: grid values or a random choice
  # "ppo.ent_coef" = { uniform = [0.0, 0.01] }     # ranges: uniform, loguniform, randint
  # "ppo.target_kl" = [0.01, 0.03]                 # any SB3 keyword of the trainer, policy
  # "normalize.obs" = [false, true]                # VecNormalize; "train.n_envs" = [1, 2]
  # "train.algo" = ["PPO", "SAC"]                  # with no [ppo]/[sac] keys searched

  # [resources]
  # cpus_per_trial = 1
  # [early_stopping]              # ASHA on the metric (grid, random)
  # grace_steps = 100_000
  # reduction_factor = 3

The same command again keeps finished trials, resumes interrupted ones from their checkpoints and
starts the rest; Ctrl-C stops every trial with a checkpoint. Results: SWEEP/trials.csv,
SWEEP/summary.md, SWEEP/figures/*.png, one run folder per trial in SWEEP/trials/.
"""


def cmd_sweep(args: argparse.Namespace) -> int:
    from .sweep_run import RAY_HINT, ray_available, run_sweep

    sweep = load_sweep(args.file)  # every error before Ray starts
    if args.out == "":
        raise SweepError("--out is empty; give a folder")
    out = check_sweep_folder(Path(args.out) if args.out else Path("sweeps") / sweep.name)
    if args.report:
        from .sweep_report import write_report

        if not (out / "trials").is_dir():
            raise SweepError(f"{out}: no sweep folder here (no trials/); run the sweep first")
        for path in write_report(sweep, out):
            print(f"wrote {path}")
        return 0
    if args.address and args.cpus:
        raise SweepError("--cpus is for a Ray started here; a cluster (--address) has its own")
    if args.cpus is not None and args.cpus < 1:
        raise SweepError(f"--cpus must be >= 1, got {args.cpus}")
    if args.cpus is not None and args.cpus < sweep.cpus_per_trial:
        raise SweepError(f"--cpus {args.cpus} is fewer than {args.file}'s resources."
                         f"cpus_per_trial = {sweep.cpus_per_trial}: no trial could start")
    if not ray_available():
        raise SweepError(RAY_HINT)
    if sweep.method == "optuna" and importlib.util.find_spec("optuna") is None:
        raise SweepError(f"{args.file}: search.method = 'optuna' needs Optuna; install it with: "
                         "pip install 'jsbsim-mxs[sweep]' (or pip install optuna)")
    return run_sweep(sweep, out, cpus=args.cpus, address=args.address)


def add_sweep_command(sub: Any) -> None:
    s = sub.add_parser(
        "sweep", help="many trainings on Ray Tune: seeds x a search over config keys",
        formatter_class=argparse.RawDescriptionHelpFormatter, epilog=EXAMPLE,
        description="Run the trials a sweep file declares (presets or configs, seeds, a grid, "
                    "random or Optuna search over any config key, optional ASHA early stopping) "
                    "on Ray Tune, each into an ordinary run folder, and write trials.csv, "
                    "summary.md and figures. Needs the extra: pip install 'jsbsim-mxs[sweep]'.")
    s.add_argument("file", help="the sweep TOML file")
    s.add_argument("--cpus", type=int, help="CPUs of the local Ray (default: all of this machine)")
    s.add_argument("--address", help="join a running Ray cluster (e.g. auto, or HOST:6379) "
                                     "instead of starting Ray here")
    s.add_argument("--out", help="sweep folder (default sweeps/<file name>)")
    s.add_argument("--report", action="store_true",
                   help="only rewrite trials.csv, summary.md and figures from the folders")
    s.set_defaults(func=cmd_sweep)
