"""The training subcommands of `jsbsim-mxs`: train, evaluate, plot, link, robustness."""

from __future__ import annotations

import argparse
import json
import sys
import time
import tomllib
from pathlib import Path
from typing import Any

# --option -> dotted config key, for the common settings; --set KEY=VALUE reaches any other.
OVERRIDES = {
    "steps": "train.timesteps", "seed": "train.seed", "n_envs": "train.n_envs",
    "vec_env": "train.vec_env", "checkpoint_every": "train.checkpoint_every",
    "depth": "policy.depth", "width": "policy.width", "x_lim": "env.x_lim",
    "u_lim": "env.u_lim", "w_climb": "env.w_climb", "w_theta": "env.w_theta",
    "w_wp": "env.w_wp", "airspeed_noise": "env.airspeed_noise",
    "alpha_noise": "env.alpha_noise", "gamma_noise": "env.gamma_noise",
}


def _parse_set(items: list[str]) -> dict[str, Any]:
    out = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key.strip():
            raise argparse.ArgumentTypeError(f"--set takes KEY=VALUE, got {item!r}")
        try:
            out[key.strip()] = tomllib.loads(f"v = {text}")["v"]
        except tomllib.TOMLDecodeError:
            out[key.strip()] = text  # a bare word: a string such as "relu"
    return out


def cmd_train(args: argparse.Namespace) -> int:
    from .config import load_config, load_preset, load_waypoints
    from .train import load_run_config, train

    if args.resume:
        run = Path(args.resume)
        cfg = load_run_config(run)
        train(cfg, run, resume=True, progress=not args.no_progress,
              evaluate_after=not args.no_eval)
        print(f"finished {run}")
        return 0
    cfg = load_config(args.config) if args.config else load_preset(args.preset or "E")
    overrides = {key: getattr(args, opt) for opt, key in OVERRIDES.items()
                 if getattr(args, opt) is not None}
    if args.waypoints:
        overrides["env.waypoints"] = [list(p) for p in load_waypoints(args.waypoints)]
    overrides.update(_parse_set(args.set))
    if overrides:
        cfg = cfg.with_overrides(overrides, source="command line")
    label = args.preset or ("run" if args.config else "E")
    out = Path(args.out) if args.out else Path("runs") / time.strftime(f"{label}-%Y%m%d-%H%M%S")
    if (out / "model.zip").exists() or (out / "config.toml").exists():
        print(f"jsbsim-mxs train: error: {out} already holds a run; choose another --out or "
              f"--resume {out}", file=sys.stderr)
        return 2
    print(f"training {cfg.description} for {cfg.train['timesteps']:,} steps into {out}")
    train(cfg, out, progress=not args.no_progress, evaluate_after=not args.no_eval)
    print(f"finished {out}: model.zip, config.toml, metadata.json, eval/")
    return 0


def cmd_evaluate(args: argparse.Namespace) -> int:
    from .evaluate import evaluate_run

    result = evaluate_run(Path(args.run), episodes=args.episodes,
                          deterministic=not args.stochastic,
                          airspeed_noise=args.noise[0] if args.noise else None,
                          gamma_noise=args.noise[1] if args.noise else None, seed=args.seed)
    for name, r in result["manoeuvres"].items():
        first = r["first_episode"]
        print(f"{name}: terminal reward {r['terminal_reward_mean']:.3f} ± "
              f"{r['terminal_reward_std']:.3f} over {args.episodes} episode(s), success "
              f"{r['success_rate']:.0%}; first episode ended by {first['end_reason']} after "
              f"{first['steps']} steps")
    print(f"wrote {Path(args.run) / 'eval'}")
    return 0


def cmd_plot(args: argparse.Namespace) -> int:
    from . import trajectory
    from .plots import plot_side_view, plot_traces

    run = Path(args.run)
    csvs = sorted((run / "eval").glob("*output.csv")) + sorted((run / "eval").glob("link_*.csv"))
    if not csvs:
        print(f"jsbsim-mxs plot: error: {run / 'eval'} has no output CSV; run "
              f"`jsbsim-mxs evaluate {run}` first", file=sys.stderr)
        return 2
    for csv in csvs:
        traj = trajectory.read_csv(csv)
        stem = csv.with_suffix("")
        print(plot_side_view(traj, f"{stem}_side.png", title=csv.name))
        print(plot_traces(traj, f"{stem}_traces.png", title=csv.name))
    return 0


def cmd_link(args: argparse.Namespace) -> int:
    from .evaluate import link_run

    result = link_run(Path(args.run), [s.strip() for s in args.sequence.split(",") if s.strip()])
    print(json.dumps({k: result[k] for k in ("sequence", "csv", "figures")}))
    return 0


def cmd_robustness(args: argparse.Namespace) -> int:
    from . import robustness

    def fail(message: str) -> int:
        print(f"jsbsim-mxs robustness: error: {message}", file=sys.stderr)
        return 2

    if args.episodes < 1:
        return fail(f"--episodes must be >= 1, got {args.episodes}")
    if args.seed < 0:
        return fail(f"--seed must be >= 0, got {args.seed}")
    run = Path(args.run)
    try:
        if args.levels:
            levels, source = robustness.load_levels(args.levels), args.levels
        else:
            levels, source = robustness.DEFAULT_LADDER, "default ladder"
        t0 = time.perf_counter()
        result, episodes = robustness.run_ladder(run, levels, episodes=args.episodes,
                                                 seed=args.seed, source=source,
                                                 progress=not args.no_progress)
    except robustness.LadderError as exc:
        return fail(str(exc))
    wall = time.perf_counter() - t0
    folder = robustness.write_outputs(run, result, episodes)
    if args.json:
        print(json.dumps(result, sort_keys=True))
        return 0
    print(robustness.format_table(result))
    print(f"flew {len(episodes)} episodes in {wall:.1f} s; wrote {folder}/robustness.json, "
          "robustness.csv, robustness.png")
    return 0


def add_training_commands(sub: Any) -> None:
    t = sub.add_parser("train", help="train a PPO agent (presets A..G of the paper)",
                       description="Train SB3 PPO on a manoeuvre. Start from a preset (the "
                                   "paper's runs A..G) or a config file, override any setting, "
                                   "and get a run folder with model, config, metadata, "
                                   "checkpoints, TensorBoard logs and an evaluation.")
    src = t.add_mutually_exclusive_group()
    from .config import PRESETS

    src.add_argument("--preset", choices=PRESETS, metavar="PRESET",
                     help="A descent, B descent+waypoints, C hover, D turnaround, E climb "
                          "(default), F/G hover+descent one network (the paper's runs); "
                          "A-wind, C-wind, E-wind trained in random wind; all: "
                          + ", ".join(PRESETS))
    src.add_argument("--config", help="a run config TOML (copy a preset from jsbsim_mxs/presets)")
    src.add_argument("--resume", metavar="RUN", help="continue RUN from its last checkpoint")
    t.add_argument("--out", help="run folder (default runs/<preset>-<timestamp>)")
    t.add_argument("--steps", type=int, help="total timesteps")
    t.add_argument("--seed", type=int)
    t.add_argument("--n-envs", type=int,
                   help="parallel envs (1 = the published algorithm; more changes the batch)")
    t.add_argument("--vec-env", choices=["dummy", "subproc"])
    t.add_argument("--checkpoint-every", type=int, help="steps between checkpoints")
    t.add_argument("--depth", type=int, help="hidden layers")
    t.add_argument("--width", type=int, help="units per hidden layer")
    for opt in ("x-lim", "u-lim", "w-climb", "w-theta", "w-wp", "airspeed-noise",
                "alpha-noise", "gamma-noise"):
        t.add_argument(f"--{opt}", type=float)
    t.add_argument("--waypoints", help="CSV (x,z), TOML or JSON file of waypoints")
    t.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="any config key, e.g. --set ppo.learning_rate=1e-4 (repeatable)")
    t.add_argument("--no-progress", action="store_true", help="no progress bar")
    t.add_argument("--no-eval", action="store_true", help="skip the evaluation after training")
    t.set_defaults(func=cmd_train)

    e = sub.add_parser("evaluate", help="evaluate a run (deterministic by default)",
                       description="Fly a trained run and write eval/output.csv, "
                                   "eval/summary.json and figures.")
    e.add_argument("run")
    e.add_argument("--episodes", type=int, default=1)
    e.add_argument("--stochastic", action="store_true", help="sample actions")
    e.add_argument("--noise", type=float, nargs=2, metavar=("AIRSPEED", "GAMMA"),
                   help="start noise half-ranges (m/s, rad)")
    e.add_argument("--seed", type=int, default=0)
    e.set_defaults(func=cmd_evaluate)

    p = sub.add_parser("plot", help="redraw a run's figures from its eval CSVs")
    p.add_argument("run")
    p.set_defaults(func=cmd_plot)

    k = sub.add_parser("link", help="fly several manoeuvres one after another",
                       description="With a multi-manoeuvre run, fly the first manoeuvre to its "
                                   "end, then the next from the state reached, position re-based.")
    k.add_argument("run")
    k.add_argument("--sequence", default="descent,hover", help="comma-separated (descent,hover)")
    k.set_defaults(func=cmd_link)

    r = sub.add_parser("robustness", help="fly a run through a ladder of wind and start noise",
                       description="Fly N seeded episodes (seeds SEED, SEED+1, ...) of each "
                                   "manoeuvre of RUN at every level of a disturbance ladder "
                                   "(calm, steady wind, up/downdraft, a 1-cosine gust, "
                                   "turbulence, start noise), deterministic policy, and write "
                                   "RUN/robustness/robustness.json, .csv and .png.")
    r.add_argument("run", help="run folder (model.zip, config.toml)")
    r.add_argument("--episodes", type=int, default=50, metavar="N",
                   help="episodes per level and manoeuvre (50)")
    r.add_argument("--levels", metavar="FILE",
                   help="ladder TOML (default: the built-in ladder, written out in "
                        "jsbsim_mxs/data/ladder.toml to copy)")
    r.add_argument("--seed", type=int, default=0, metavar="S",
                   help="seed of the first episode; the others follow (0)")
    r.add_argument("--json", action="store_true", help="print robustness.json as the last line")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    r.set_defaults(func=cmd_robustness)
