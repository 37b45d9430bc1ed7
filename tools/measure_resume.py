"""How close does an interrupted-and-resumed training come to an uninterrupted one?

Trains the same run (same seed) three ways and compares the final models:

1. uninterrupted, N steps;
2. the same, stopped at the checkpoint at K steps and resumed to N: the run folder is cut back
   to what it held at that checkpoint (as Ctrl-C or kill -9 right after it would leave it) and
   `resume_run` continues it; with --sigint the interruption is a real SIGINT to a `jsbsim-mxs
   train` subprocess once the checkpoint at K exists (it then stops at the next step);
3. uninterrupted again, with the seed + 1: the spread between two seeds, for scale.

It prints the largest absolute difference of any policy/value weight, the mean one, and the
deterministic evaluation's terminal reward of each model; also how far into its episode the
training env was at the checkpoint (that episode is what a resume cannot restore: SB3 resets the
envs when learning starts, so the resumed run starts a new episode there). Usage:

    python tools/measure_resume.py [--preset E] [--steps 8192] [--at 4096] [--n-steps 512]
                                   [--max-steps 64] [--sigint] [--out /tmp/measure_resume]
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from jsbsim_mxs.envs.env import MXSEnv
from jsbsim_mxs.envs.episodes import evaluate_policy, headline
from jsbsim_mxs.training import runs
from jsbsim_mxs.training.config import load_preset
from jsbsim_mxs.training.train import resume_run, train
from jsbsim_mxs.usage import run_tool


def _weights(run: Path) -> dict[str, np.ndarray]:
    model = runs.load_model(run)
    return {k: v.detach().numpy().copy() for k, v in model.policy.state_dict().items()}


def _compare(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> dict[str, float]:
    diffs = np.concatenate([np.abs(a[k] - b[k]).ravel() for k in a])
    scale = np.concatenate([np.abs(a[k]).ravel() for k in a])
    return {"max_abs": float(diffs.max()), "mean_abs": float(diffs.mean()),
            "mean_abs_weight": float(scale.mean())}


def _evaluation(run: Path) -> dict[str, float]:
    cfg = runs.load_config(run)
    model = runs.load_model(run)
    result = evaluate_policy(model, MXSEnv(**cfg.env_kwargs()), episodes=3, seed=0)
    head = headline(result)
    return {"terminal_reward": head["terminal_reward_mean"], "success": head["success_rate"],
            "end_reasons": head["end_reasons"]}


def _cut_back(src: Path, dst: Path, at: int) -> None:
    """Copy run `src` as it stood right after its checkpoint at `at` steps."""
    shutil.copytree(src, dst)
    for steps, path in runs.list_checkpoints(dst):
        if steps > at:
            path.unlink()
    for name in (runs.MODEL, runs.BEST_MODEL):
        (dst / name).unlink(missing_ok=True)
    meta = json.loads((dst / runs.METADATA).read_text())
    meta.update(status="interrupted", timesteps_done=at,
                last_checkpoint=f"{runs.CHECKPOINTS}/ckpt_{at}_steps.zip")
    meta["sessions"][-1].update(status="interrupted", to_steps=at)
    (dst / runs.METADATA).write_text(json.dumps(meta, indent=2))


def _episode_in_flight(run: Path, at: int) -> tuple[int, int | None]:
    """Steps flown in the episode in progress at `at` steps, and that episode's full length."""
    with (run / runs.MONITOR / "0.monitor.csv").open() as fh:
        next(fh)  # the JSON header line
        lengths = [int(row["l"]) for row in csv.DictReader(fh)]
    done = 0
    for n in lengths:
        if done + n > at:
            return at - done, n
        done += n
    return at - done, None


def _sigint_run(cfg_args: list[str], out: Path, at: int) -> int:
    cmd = [sys.executable, "-m", "jsbsim_mxs.cli", "train", *cfg_args, "--out", str(out),
           "--no-progress", "--no-eval"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    target = out / runs.CHECKPOINTS / f"ckpt_{at}_steps.zip"
    while not target.is_file() and proc.poll() is None:
        time.sleep(0.005)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=300)
    if proc.returncode != 130:
        raise SystemExit(f"the interrupted run exited with {proc.returncode}: {err[-500:]}")
    return int(runs.read_metadata(out)["timesteps_done"])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="E")
    ap.add_argument("--steps", type=int, default=8192, help="total steps N")
    ap.add_argument("--at", type=int, default=4096, help="checkpoint K to resume from")
    ap.add_argument("--n-steps", type=int, default=512, help="PPO rollout length")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--max-steps", type=int, default=None,
                    help="env.max_steps; a divisor of --n-steps puts every checkpoint on an "
                         "episode boundary, which isolates what the in-flight episode costs")
    ap.add_argument("--sigint", action="store_true", help="interrupt a subprocess with SIGINT")
    ap.add_argument("--out", default="/tmp/measure_resume")
    args = ap.parse_args()
    out = Path(args.out)
    shutil.rmtree(out, ignore_errors=True)
    out.mkdir(parents=True)
    overrides = {"train.timesteps": args.steps, "train.seed": args.seed,
                 "train.checkpoint_every": args.at, "train.eval_every": 0,
                 "ppo.n_steps": args.n_steps, "ppo.batch_size": 64}
    if args.max_steps:
        overrides["env.max_steps"] = args.max_steps
    cfg = load_preset(args.preset).with_overrides(overrides)
    os.environ.setdefault("JSBSIM_MXS_TORCH_THREADS", "1")

    t0 = time.perf_counter()
    train(cfg, out / "uninterrupted", progress=False, argv=["measure_resume"])
    if args.sigint:
        sets = [f"--set={k}={v}" for k, v in overrides.items()]
        resumed_at = _sigint_run(["--preset", args.preset, *sets], out / "resumed", args.at)
    else:
        _cut_back(out / "uninterrupted", out / "resumed", args.at)
        resumed_at = args.at
    resume_run(out / "resumed", progress=False, argv=["measure_resume", "--resume"])
    train(cfg.with_overrides({"train.seed": args.seed + 1}), out / "other_seed",
          progress=False, argv=["measure_resume"])
    train(cfg, out / "uninterrupted_again", progress=False, argv=["measure_resume"])

    base = _weights(out / "uninterrupted")
    flown, length = _episode_in_flight(out / "uninterrupted", resumed_at)
    report = {
        "preset": args.preset, "steps": args.steps, "resumed_at": resumed_at,
        "interruption": "SIGINT to a subprocess" if args.sigint else "folder cut back",
        "episode_in_flight_at_resume": {"steps_flown": flown, "episode_length": length},
        "weights_vs_uninterrupted": {
            "uninterrupted_again": _compare(base, _weights(out / "uninterrupted_again")),
            "resumed": _compare(base, _weights(out / "resumed")),
            "other_seed": _compare(base, _weights(out / "other_seed")),
        },
        "evaluation": {name: _evaluation(out / name) for name in (
            "uninterrupted", "uninterrupted_again", "resumed", "other_seed")},
        "seconds": round(time.perf_counter() - t0, 1),
    }
    print(json.dumps(report, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(run_tool(main))
