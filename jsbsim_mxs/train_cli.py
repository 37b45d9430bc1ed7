"""The training subcommands of `jsbsim-mxs`: train, status, evaluate, plot, link, robustness."""

from __future__ import annotations

import argparse
import json
import sys
import time
import tomllib
from pathlib import Path
from typing import Any

from . import manoeuvres as api
from .envs.options import BY_NAME, OPTIONS
from .evaluation import robustness
from .evaluation.evaluate import evaluate_run, link_run, redraw
from .training import runs
from .training.config import (
    PRESETS,
    RunConfig,
    describe_changes,
    load_config,
    load_preset,
    load_waypoints,
)
from .training.kernels import apply_for_run
from .training.train import resume_run, train
from .usage import UsageError

# --option -> dotted config key for the run's own settings; --set KEY=VALUE reaches any other.
TRAIN_FLAGS = {
    "steps": "train.timesteps", "seed": "train.seed", "n_envs": "train.n_envs",
    "vec_env": "train.vec_env", "checkpoint_every": "train.checkpoint_every",
    "eval_every": "train.eval_every", "until_success": "train.until_success",
    "depth": "policy.depth", "width": "policy.width",
}
# The published manoeuvres' reward parameters that have a flag (declared by the manoeuvres).
REWARD_FLAGS = ("x_lim", "u_lim", "w_climb", "w_theta", "w_wp")
# Every env option whose value is one number, switch or word has a flag, made from its
# declaration (jsbsim_mxs.envs.options), so a new option has one too; the tables and lists
# (wind, airframe, manoeuvres, ranges) go through --set.
ENV_FLAG_OPTIONS = tuple(o for o in OPTIONS if o.config and o.name not in REWARD_FLAGS
                         and (o.default is None or isinstance(o.default, (bool, int, float, str))))
OVERRIDES = {**TRAIN_FLAGS, **{name: f"env.{name}" for name in REWARD_FLAGS},
             **{o.name: f"env.{o.name}" for o in ENV_FLAG_OPTIONS}}


def _usage(message: str) -> Exception:
    return UsageError(message)


MAX_SEED = 2**32 - 1  # numpy's seeds
MAX_EPISODES = 1_000_000  # per manoeuvre (and level): days of flying


def _check_seeds(seed: int, episodes: int = 1) -> None:
    """Episodes are seeded SEED, SEED+1, ...: all of them must be numpy seeds."""
    if not 1 <= episodes <= MAX_EPISODES:
        raise _usage(f"--episodes must be in 1..{MAX_EPISODES:,}, got {episodes}")
    if not 0 <= seed <= MAX_SEED - (episodes - 1):
        raise _usage(f"--seed must be in 0..{MAX_SEED - (episodes - 1):,} (episodes are seeded "
                     f"SEED, SEED+1, ... up to {MAX_SEED:,}), got {seed}")


def _parse_set(items: list[str]) -> dict[str, Any]:
    out = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key.strip():
            raise _usage(f"--set takes KEY=VALUE (e.g. ppo.learning_rate=1e-4), got {item!r}")
        try:
            out[key.strip()] = tomllib.loads(f"v = {text}")["v"]
        except tomllib.TOMLDecodeError:
            out[key.strip()] = text  # a bare word: a string such as "relu"
    return out


def cmd_train(args: argparse.Namespace) -> int:
    if args.resume:
        return _resume(args)
    cfg = config_from_args(args)
    label = args.preset or ("run" if args.config else "E")
    if args.out == "":
        raise _usage("--out is empty; give a run folder (or leave --out out for runs/<name>)")
    out = Path(args.out) if args.out else Path("runs") / time.strftime(f"{label}-%Y%m%d-%H%M%S")
    train(cfg, out, progress=not args.no_progress, argv=args.argv)  # says what it trains
    _evaluate_after(out, args)
    _say_finished(out, args.json)
    return 0


def config_from_args(args: argparse.Namespace) -> RunConfig:
    """The preset or config file of `train`'s arguments with their flags and --set applied; a
    changed config says what changed in its description unless --set gave one."""
    base = load_config(args.config) if args.config else load_preset(args.preset or "E")
    overrides = {key: getattr(args, opt) for opt, key in OVERRIDES.items()
                 if getattr(args, opt) is not None}
    if args.waypoints:
        overrides["env.waypoints"] = [list(p) for p in load_waypoints(args.waypoints)]
    overrides.update(_parse_set(args.set))
    cfg = base.with_overrides(overrides, source="command line") if overrides else base
    if cfg != base and "description" not in overrides:
        cfg = cfg.with_overrides({"description": describe_changes(base, cfg)},
                                 source="command line")
    return cfg


def _resume(args: argparse.Namespace) -> int:
    """`train --resume RUN`: only --steps (a new total) may change what the run trains."""
    fixed = [opt for opt in (*OVERRIDES, "out", "waypoints")
             if opt != "steps" and getattr(args, opt) is not None] + (
        ["set"] if args.set else [])
    if fixed:
        raise _usage(f"--resume continues a run with its own config.toml; "
                     f"--{fixed[0].replace('_', '-')} cannot be given with it (only "
                     "--steps, to set a new total)")
    run = Path(args.resume)
    resume_run(run, steps=args.steps, progress=not args.no_progress, argv=args.argv)
    _evaluate_after(run, args)
    _say_finished(run, args.json)
    return 0


def _say_finished(run: Path, as_json: bool = False) -> None:
    """What the run folder holds now (--no-eval or eval_every = 0 leave some out)."""
    names = [n for n in ("model.zip", "best_model.zip", "config.toml", "metadata.json")
             if (run / n).is_file()] + (["eval/"] if (run / "eval").is_dir() else [])
    if as_json:
        meta = runs.read_metadata(run)
        print(json.dumps({"run": str(run), "files": names, "status": meta.get("status"),
                          "timesteps_done": meta.get("timesteps_done"), "best": meta.get("best")}))
        return
    print(f"finished {run}: {', '.join(names)}")


def _evaluate_after(run: Path, args: argparse.Namespace) -> None:
    episodes = int(runs.load_config(run).train["eval_episodes"])
    if not args.no_eval and episodes > 0:
        evaluate_run(run, episodes=episodes)


def cmd_status(args: argparse.Namespace) -> int:
    run = Path(args.run)
    runs.require_run(run)
    meta = runs.read_metadata(run)
    if args.json:
        print(json.dumps(meta, indent=2, sort_keys=True))
        return 0
    status = meta.get("status", "?") + (f" ({meta['status_note']})"
                                         if meta.get("status_note") else "")
    sessions = meta.get("sessions") or []
    print(f"{run}: {meta.get('description', '')}")
    print(f"  status     {status}")
    print(f"  steps      {meta.get('timesteps_done', 0):,} of {meta.get('timesteps_planned', 0):,}"
          f" saved (last checkpoint: {meta.get('last_checkpoint') or 'none'})")
    print(f"  wall time  {meta.get('wall_time_s', 0.0):,.1f} s over {len(sessions) or 1} "
          f"session(s), {meta.get('steps_per_s') or 0:,.0f} steps/s")
    best = meta.get("best")
    if best:
        print(f"  best       success {best['success_rate']:.2f}, terminal reward "
              f"{best['terminal_reward_mean']:.3f} at {best['timesteps']:,} steps "
              f"({runs.BEST_MODEL})")
    return 0


def cmd_evaluate(args: argparse.Namespace) -> int:
    if not args.policy:  # the SB3 model flies on the kernels it trained on; an export on numpy
        apply_for_run(Path(args.run))

    _check_seeds(args.seed, args.episodes)
    noise = {"airspeed_noise": args.airspeed_noise, "alpha_noise": args.alpha_noise,
             "gamma_noise": args.gamma_noise}
    if args.noise:
        if args.airspeed_noise is not None or args.alpha_noise is not None:
            raise _usage("give --noise or --airspeed-noise/--alpha-noise, not both")
        noise["airspeed_noise"], noise["alpha_noise"] = args.noise
    result = evaluate_run(Path(args.run), episodes=args.episodes,
                          deterministic=not args.stochastic, seed=args.seed,
                          policy=Path(args.policy) if args.policy else None,
                          backend=args.backend, best=args.best, **noise)
    if args.json:
        print(json.dumps(result, sort_keys=True))
        return 0
    for name, r in result["manoeuvres"].items():
        first = r["first_episode"]
        print(f"{name}: success {r['success_rate']:.2f}, terminal reward "
              f"{r['terminal_reward_mean']:.3f} ± {r['terminal_reward_std']:.3f} over "
              f"{args.episodes} episode(s); first episode ended by {first['end_reason']} after "
              f"{first['steps']} steps")
    folder = "eval_policy" if args.policy else "eval_best" if args.best else "eval"
    print(f"wrote {Path(args.run) / folder}")
    return 0


def cmd_plot(args: argparse.Namespace) -> int:
    for path in redraw(Path(args.run)):
        print(path)
    return 0


def cmd_link(args: argparse.Namespace) -> int:
    names = [s.strip() for s in args.sequence.split(",")]
    if not any(names):
        raise _usage("--sequence needs at least one manoeuvre, e.g. descent,hover")
    if not all(names):
        raise _usage(f"--sequence has an empty name: {args.sequence!r}")
    _check_seeds(args.seed, len(names))
    result = link_run(Path(args.run), names, seed=args.seed, best=args.best)
    print(json.dumps({k: result[k] for k in ("sequence", "csv", "figures")}))
    return 0


def cmd_robustness(args: argparse.Namespace) -> int:
    def fail(message: str) -> int:
        print(f"jsbsim-mxs robustness: error: {message}", file=sys.stderr)
        return 2

    _check_seeds(args.seed, args.episodes)
    run = Path(args.run)
    try:
        if args.levels and args.levels != "default":
            levels = robustness.load_levels(args.levels)
            source = (f"{args.levels} ladder" if args.levels in robustness.LADDER_FILES
                      else args.levels)
        else:
            levels, source = robustness.DEFAULT_LADDER, "default ladder"
        t0 = time.perf_counter()
        result, episodes = robustness.run_ladder(run, levels, episodes=args.episodes,
                                                 seed=args.seed, source=source,
                                                 progress=not args.no_progress, best=args.best)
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


def _env_help(key: str) -> str:
    """The --help line of an env key: its doc and unit, from the option or manoeuvre parameter
    that declares it."""
    if key in BY_NAME:
        o = BY_NAME[key]
        return f"env.{key}: {o.doc}" + (f" ({o.unit})" if o.unit else "")
    taking = {name: params[key] for name, params in _loadable_params().items() if key in params}
    if taking:
        first = next(iter(taking.values()))
        return f"env.{key}: {first.doc}, {first.what} ({', '.join(taking)})"
    return f"env.{key}"


def _loadable_params() -> dict[str, dict[str, Any]]:
    """The registered manoeuvres' parameters, by name; a registration whose class does not
    load (a user's lazy entry gone wrong) is left out, so --help never fails for it."""
    out = {}
    for name in api.registered_manoeuvres():
        try:
            out[name] = api.manoeuvre_params(api.manoeuvre_class(name))
        except api.ManoeuvreError:
            continue
    return out


def add_training_commands(sub: Any) -> None:
    """train, status, evaluate, plot, link, robustness: a run from its config to its flights."""
    _add_train(sub)
    _add_status(sub)
    _add_evaluate(sub)
    _add_plot_and_link(sub)
    _add_robustness(sub)


def _add_train(sub: Any) -> None:
    t = sub.add_parser(
        "train", help="train a PPO agent (presets A..G of the paper)",
        description="Train SB3 PPO on a manoeuvre. Start from a preset (the paper's runs A..G) "
                    "or a config file, override any setting, and get a run folder with model, "
                    "best model, config, metadata, checkpoints, episode logs, TensorBoard logs "
                    "with evaluations during training, and an evaluation. The total is rounded "
                    "up to whole PPO rollouts. Ctrl-C saves a checkpoint; --resume continues.")
    src = t.add_mutually_exclusive_group()
    src.add_argument("--preset", choices=PRESETS, metavar="PRESET",
                     help="A descent, B descent+waypoints, C hover, D turnaround, E climb "
                          "(default), F/G hover+descent one network (the paper's runs); "
                          "A-wind, C-wind, E-wind trained in random wind; all: "
                          + ", ".join(PRESETS))
    src.add_argument("--config", help="a run config TOML (copy a preset from jsbsim_mxs/presets)")
    src.add_argument("--resume", metavar="RUN",
                     help="continue RUN from its newest valid checkpoint to its planned total; "
                          "with --steps N to a new total (a finished run is only extended so)")
    t.add_argument("--out", help="run folder: new or empty (default runs/<preset>-<timestamp>)")
    _add_run_flags(t)
    _add_env_flags(t)
    t.add_argument("--waypoints", help="CSV (x,z), TOML or JSON file of waypoints")
    t.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="any config key, e.g. --set ppo.learning_rate=1e-4 (repeatable)")
    t.add_argument("--no-progress", action="store_true", help="no progress bar")
    t.add_argument("--no-eval", action="store_true", help="skip the evaluation after training")
    t.add_argument("--json", action="store_true",
                   help="end with one JSON line: the run folder, its files, status, best")
    t.set_defaults(func=cmd_train)


def _add_run_flags(t: argparse.ArgumentParser) -> None:
    """The flags of TRAIN_FLAGS: budget, seed, envs, checkpoints, network size."""
    t.add_argument("--steps", type=int, help="total timesteps (rounded up to whole rollouts)")
    t.add_argument("--seed", type=int, help="0..4294967295")
    t.add_argument("--n-envs", type=int,
                   help="parallel envs (1 = the published algorithm; more changes the batch)")
    t.add_argument("--vec-env", choices=["dummy", "subproc"],
                   help="dummy: every env in this process; subproc: one process per env")
    t.add_argument("--checkpoint-every", type=int, help="steps between checkpoints")
    t.add_argument("--eval-every", type=int,
                   help="steps between evaluations during training (0: none; default 20000)")
    t.add_argument("--until-success", action="store_true", default=None,
                   help="stop at the first of those evaluations that passes the success test "
                        "(measures time to success; the model is the one that passed)")
    t.add_argument("--depth", type=int, help="hidden layers")
    t.add_argument("--width", type=int, help="units per hidden layer")


def _add_env_flags(t: argparse.ArgumentParser) -> None:
    """A flag per reward parameter of REWARD_FLAGS and per option of ENV_FLAG_OPTIONS."""
    g = t.add_argument_group("env settings", "the manoeuvres' reward parameters and the env "
                             "options (docs/OPTIONS.md); tables, lists and ranges: --set "
                             "env.KEY=VALUE")
    for name in REWARD_FLAGS:
        g.add_argument(f"--{name.replace('_', '-')}", type=float, metavar="N",
                       help=_env_help(name))
    for o in ENV_FLAG_OPTIONS:
        flag = f"--{o.name.replace('_', '-')}"
        help_ = _env_help(o.name).replace("%", "%%")  # argparse formats help with %
        if isinstance(o.default, bool):  # --air-data / --no-air-data; neither: the config's
            g.add_argument(flag, action=argparse.BooleanOptionalAction, default=None,
                           help=help_)
        else:  # the run config checks the value and names the key when it refuses it
            kind = str if o.default is None else type(o.default)
            g.add_argument(flag, type=kind, metavar="WORD" if kind is str else "N",
                           help=help_)


def _add_status(sub: Any) -> None:
    s = sub.add_parser("status", help="how a run stands: status, steps, wall time, best model",
                       description="Read RUN's metadata. A run whose process died without "
                                   "saying so (kill -9, a crash) shows as interrupted.")
    s.add_argument("run")
    s.add_argument("--json", action="store_true", help="the whole metadata as JSON")
    s.set_defaults(func=cmd_status)


def _add_evaluate(sub: Any) -> None:
    e = sub.add_parser("evaluate", help="evaluate a run (deterministic by default)",
                       description="Fly a trained run and write eval/output.csv, "
                                   "eval/summary.json (success rate, terminal reward, end "
                                   "reasons) and the figures side.png, traces.png.")
    e.add_argument("run")
    e.add_argument("--episodes", type=int, default=1, help="episodes per manoeuvre (1)")
    e.add_argument("--stochastic", action="store_true", help="sample actions")
    e.add_argument("--noise", type=float, nargs=2, metavar=("AIRSPEED", "ALPHA"),
                   help="start noise half-ranges in the published run G form (m/s, rad); "
                        "short for --airspeed-noise A --alpha-noise B")
    e.add_argument("--airspeed-noise", type=float, help="start airspeed half-range, m/s")
    e.add_argument("--alpha-noise", type=float,
                   help="angle of attack half-range, rad (body velocity rotated, attitude trim)")
    e.add_argument("--gamma-noise", type=float,
                   help="flight path half-range, rad (pitch moved, alpha at trim)")
    e.add_argument("--seed", type=int, default=0, help="seed of the first episode (0)")
    e.add_argument("--policy", metavar="DIR",
                   help="fly an exported controller (jsbsim-mxs export) instead of model.zip, "
                        "without torch; writes RUN/eval_policy/")
    e.add_argument("--backend", choices=["numpy", "onnxruntime", "c"], default="numpy",
                   help="runtime for --policy (default numpy)")
    e.add_argument("--best", action="store_true",
                   help="fly best_model.zip (the best of the evaluations during training) "
                        "instead of the final model.zip; writes RUN/eval_best/")
    e.add_argument("--json", action="store_true", help="print summary.json as one line")
    e.set_defaults(func=cmd_evaluate)


def _add_plot_and_link(sub: Any) -> None:
    p = sub.add_parser("plot", help="redraw a run's figures from its eval CSVs",
                       description="Draw evaluate's and link's figures (side.png, traces.png, "
                                   "<manoeuvre>_side.png, link_*_side.png, ...) again from "
                                   "the CSVs in RUN/eval.")
    p.add_argument("run")
    p.set_defaults(func=cmd_plot)

    k = sub.add_parser("link", help="fly several manoeuvres one after another",
                       description="With a multi-manoeuvre run, fly the first manoeuvre to its "
                                   "end, then the next from the state reached, position re-based.")
    k.add_argument("run")
    k.add_argument("--sequence", default="descent,hover", help="comma-separated (descent,hover)")
    k.add_argument("--seed", type=int, default=0, help="seed of the first episode (0)")
    k.add_argument("--best", action="store_true",
                   help="fly best_model.zip (the best evaluation during training, a recipe's "
                        "controller) instead of model.zip, into RUN/eval_best/")
    k.add_argument("--json", action="store_true",
                   help="print JSON (what it prints anyway: sequence, csv, figures)")
    k.set_defaults(func=cmd_link)


def _add_robustness(sub: Any) -> None:
    r = sub.add_parser("robustness", help="fly a run through a ladder of wind and start noise",
                       description="Fly N seeded episodes (seeds SEED, SEED+1, ...) of each "
                                   "manoeuvre of RUN at every level of a disturbance ladder "
                                   "(calm, steady wind, up/downdraft, a 1-cosine gust, "
                                   "turbulence, start noise), deterministic policy, and write "
                                   "RUN/robustness/robustness.json, .csv and .png.")
    r.add_argument("run", help="run folder (model.zip, config.toml)")
    r.add_argument("--best", action="store_true",
                   help="fly best_model.zip (the best of the evaluations during training) "
                        "instead of model.zip; writes RUN/robustness_best/")
    r.add_argument("--episodes", type=int, default=50, metavar="N",
                   help="episodes per level and manoeuvre (50)")
    r.add_argument("--ladder", "--levels", dest="levels", metavar="NAME|FILE",
                   help="'default' (every disturbance on its own, then outdoor: "
                        "jsbsim_mxs/data/ladder.toml, to copy), 'outdoor' (calm, light and "
                        "moderate turbulence, outdoor) or a ladder TOML file")
    r.add_argument("--seed", type=int, default=0, metavar="S",
                   help="seed of the first episode; the others follow (0)")
    r.add_argument("--json", action="store_true", help="print robustness.json as the last line")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    r.set_defaults(func=cmd_robustness)
