"""The open-loop standard spin recovery, flown through MXS6-v0's spin_recovery manoeuvre.

Starts: the developed moderate spin at random moments and directions
(jsbsim_mxs.flight.spin.spin_starts); actions: jsbsim_mxs.flight.spin.standard_recovery (power
off, ailerons neutral, full opposite rudder and elevator forward, then centred rudder, a timed
pull and the trim). Its timings were chosen on seed 0's starts; measure on others. Prints per
episode: when the rotation stopped (every body rate below 0.5 rad/s) and the height lost then,
how the episode ended, the bank, pitch and height lost at the end. With `--run RUN` (one or
more trained spin_recovery runs; `--best` for best_model.zip) each run's deterministic policy
flies the same starts instead, and its recoveries and median height lost are printed beside
the baseline's, then how many of the run's training episodes recovered (its monitor/ logs).
With `--scan` every checkpoint of each run (and its best and final models) flies the starts
instead, one line each: model selection on starts of your choosing (use a `--seed` other than
the test starts', e.g. 2 for validation, then fly the chosen model on seed 1 with `--model`).
With `--pull-deg`, `--pull-s`, `--forward-deg` or `--opposite-s` (each one or more values) the
standard recovery flies every combination of those timings instead, one line each: how its
timings were chosen, and how much they matter (docs/LATERAL.md, "The standard recovery's
timing"). With `--demonstrator powered_recovery` that demonstrator
(jsbsim_mxs.flight.demonstrators) flies the same starts, its summary beside the baseline's.
Usage: python tools/spin_recovery_baseline.py [--episodes 20] [--seed 1] [--run RUN ...]
           [--best | --model checkpoints/ckpt_N_steps.zip | --scan] [--demonstrator NAME]
       python tools/spin_recovery_baseline.py [--seed 0] [--pull-deg 0 1 2] [--pull-s 1 1.5] ...
"""

from __future__ import annotations

import argparse
import csv
import inspect
import itertools
import math
import sys
from pathlib import Path

import numpy as np

from jsbsim_mxs.envs.env6 import MXS6Env
from jsbsim_mxs.flight.demonstrators import DEMONSTRATORS, standard_recovery_controller
from jsbsim_mxs.flight.spin import spin_starts, standard_recovery
from jsbsim_mxs.usage import run_tool

TIMINGS = ("forward_deg", "opposite_s", "pull_deg", "pull_s")  # standard_recovery's own


def fly(env: MXS6Env, start: dict[str, float], seed: int, policy=None,
        timing: dict[str, float] | None = None, demonstrator: str = "") -> dict[str, object]:
    """One episode from `start`: the standard recovery (with `timing`'s values if given), or
    the named `demonstrator`, or `policy` (obs -> action) if given."""
    obs, info = env.reset(seed=seed, options={"state": start})
    recovery = None
    if demonstrator:
        recovery = DEMONSTRATORS[demonstrator].start(env)
    elif policy is None:
        recovery = standard_recovery_controller(env, **(timing or {}))
    t, done, stopped = 0.0, False, None
    while not done:
        action = recovery(info) if recovery is not None else policy(obs)
        obs, _, terminated, truncated, info = env.step(action)
        t += 0.01
        done = terminated or truncated
        s = env.sim.state()
        if stopped is None and max(abs(s[10]), abs(s[11]), abs(s[12])) < 0.5:
            stopped = (t, s[2])
    s = env.sim.state()
    return {"end": info["end_reason"], "success": info["success"], "t": t,
            "stopped_s": stopped[0] if stopped else math.nan,
            "lost_at_stop_m": stopped[1] if stopped else math.nan, "lost_m": s[2],
            "bank_deg": math.degrees(env.sim.bank),
            "pitch_deg": math.degrees(env.sim.fdm["attitude/theta-rad"])}


def _summary(rows: list[dict[str, object]]) -> str:
    ok = [r["lost_m"] for r in rows if r["success"]]
    return (f"recovered (level test met): {len(ok)} of {len(rows)}"
            + (f", median height lost {np.median(ok):.2f} m" if ok else ""))


def _run_env(run: str):
    """A trained spin_recovery run's env (MXS6-v0), as its policy is flown."""

    from jsbsim_mxs.training import runs

    cfg = runs.load_config(Path(run))
    if cfg.env.get("manoeuvre") != "spin_recovery":
        raise SystemExit(f"{run}: not a spin_recovery run")
    return cfg.make_env()


def _policy(run: str, model: str):
    """The deterministic action of a trained run's `model` (a file in the run folder)."""

    from jsbsim_mxs.evaluation.lockstep import DeterministicPolicy
    from jsbsim_mxs.training import runs

    policy = DeterministicPolicy(runs.load_model(Path(run), model))
    return lambda obs: policy.predict(obs)[0]


def _models(run: str, args: argparse.Namespace) -> list[str]:
    """The model files of `run` to fly: one, or with --scan its checkpoints by steps, then its
    best and final models."""

    from jsbsim_mxs.training import runs

    if not args.scan:
        return [args.model or (runs.BEST_MODEL if args.best else runs.MODEL)]
    return ([f"{runs.CHECKPOINTS}/{p.name}" for _, p in runs.list_checkpoints(Path(run))]
            + [runs.BEST_MODEL, runs.MODEL])


def _trained(run: str) -> str:
    """How many of the run's training episodes recovered, from SB3's Monitor logs (monitor/:
    one CSV per env, a JSON comment line, then r, l, t, ..., success)."""
    from jsbsim_mxs.training.runs import MONITOR, RunError

    files = sorted((Path(run) / MONITOR).glob("*.monitor.csv"))
    if not files:
        return "no monitor logs"
    ok = n = 0
    for f in files:
        lines = f.read_text(encoding="utf-8").splitlines()[1:]
        try:
            for row in csv.DictReader(lines):
                n += 1
                ok += row["success"] == "True"
        except (KeyError, csv.Error) as exc:
            raise RunError(f"{f}: not an episode log with a success column ({exc})") from None
    return f"{ok:,} of {n:,}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=20)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--run", nargs="+", default=[], help="trained spin_recovery runs to fly")
    which = ap.add_mutually_exclusive_group()
    which.add_argument("--best", action="store_true", help="their best_model.zip")
    which.add_argument("--model", help="a model file in each run, e.g. "
                                        "checkpoints/ckpt_300000_steps.zip")
    which.add_argument("--scan", action="store_true",
                       help="every checkpoint, then the best and final models")
    ap.add_argument("--demonstrator", choices=[n for n, d in DEMONSTRATORS.items()
                                               if d.manoeuvre == "spin_recovery"
                                               and n != "standard_recovery"],
                    help="also fly this demonstrator (jsbsim_mxs.flight.demonstrators)")
    defaults = inspect.signature(standard_recovery).parameters
    for name in TIMINGS:
        ap.add_argument(f"--{name.replace('_', '-')}", type=float, nargs="+",
                        help=f"standard recovery: {name} values to fly (default "
                             f"{defaults[name].default:g})")
    args = ap.parse_args()
    starts = spin_starts(args.episodes, args.seed)
    env = MXS6Env(manoeuvre="spin_recovery")
    if any(getattr(args, name) for name in TIMINGS):
        if args.run or args.demonstrator:
            raise SystemExit("spin_recovery_baseline: timings fly the standard recovery; "
                             "not with --run or --demonstrator")
        values = [getattr(args, n) or [defaults[n].default] for n in TIMINGS]
        for combo in itertools.product(*values):
            timing = dict(zip(TIMINGS, combo, strict=True))
            rows = [fly(env, st, args.seed + k, timing=timing) for k, st in enumerate(starts)]
            print(" ".join(f"{n} {v:g}" for n, v in timing.items()) + f": {_summary(rows)}",
                  flush=True)
        return
    rows = [fly(env, st, args.seed + k) for k, st in enumerate(starts)]
    if args.demonstrator:
        shown = [fly(env, st, args.seed + k, demonstrator=args.demonstrator)
                 for k, st in enumerate(starts)]
        print(f"baseline (standard recovery): {_summary(rows)}")
        print(f"demonstrator {args.demonstrator}: {_summary(shown)}", flush=True)
    if args.run:
        if not args.demonstrator:
            print(f"baseline (standard recovery): {_summary(rows)}")
        from jsbsim_mxs.training.runs import RunError

        for run in args.run:
            try:
                run_env = _run_env(run)
                for model in _models(run, args):
                    policy = _policy(run, model)
                    flown = [fly(run_env, st, args.seed + k, policy)
                             for k, st in enumerate(starts)]
                    print(f"{run} {model}: {_summary(flown)}", flush=True)
                print(f"{run} training episodes recovered: {_trained(run)}", flush=True)
            except RunError as exc:
                raise SystemExit(f"spin_recovery_baseline: {exc}") from None
        return
    if args.demonstrator:
        return
    print(f"{'ep':>3} {'end':>10} {'ok':>3} {'at s':>5} {'stop s':>7} {'lost@stop':>9} "
          f"{'bank':>6} {'pitch':>6} {'lost m':>7}")
    for k, r in enumerate(rows):
        print(f"{k:3d} {r['end']:>10} {'yes' if r['success'] else 'no':>3} {r['t']:5.2f} "
              f"{r['stopped_s']:7.2f} {r['lost_at_stop_m']:9.1f} {r['bank_deg']:6.0f} "
              f"{r['pitch_deg']:6.0f} {r['lost_m']:7.1f}")
    stop = np.array([r["stopped_s"] for r in rows])
    at = np.array([r["lost_at_stop_m"] for r in rows])
    print(f"\n{_summary(rows)}")
    print(f"rotation stopped in {np.sum(np.isfinite(stop))} of {len(rows)}: median "
          f"{np.nanmedian(stop):.2f} s, {np.nanmedian(at):.1f} m lost by then")


if __name__ == "__main__":
    sys.exit(run_tool(main))
