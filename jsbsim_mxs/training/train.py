"""Train an agent (SB3 PPO, SAC or TD3) for a manoeuvre into a run folder; resume or extend a run.

The run folder's layout is `jsbsim_mxs.training.runs`'. With PPO and `n_envs = 1` the algorithm is
exactly the published one (SB3 PPO, MlpPolicy, defaults); more environments collect the same number
of steps per update from several copies, which is faster but a different batch.

PPO trains whole rollouts of `n_steps * n_envs` steps (SAC and TD3: `train_freq * n_envs`), so
the total is rounded up to a whole number of rollouts (and the run says so). Checkpoints are taken
right after an update, at the start of the next rollout, and hold the weights, the optimiser, the
step count and the RNG states of torch, numpy, Python and every training env; with `[normalize]`
the VecNormalize statistics too (inside the zip; `jsbsim_mxs.training.normalize`). SAC and TD3 learn
from a replay buffer, which is learning state as much as the weights: the newest checkpoint has it
beside it (`ckpt_N_steps_replay_buffer.pkl`; only the newest, as it holds up to `buffer_size`
transitions), and a resume from that checkpoint restores it (from an older one it says it cannot,
and starts with an empty buffer). Ctrl-C (or SIGTERM) stops at the next step and
saves the state of the last update; a second Ctrl-C does not interrupt that save. What a
checkpoint cannot hold is the episode in flight: SB3 resets the envs when learning starts, so a
resumed run starts fresh episodes where the uninterrupted one flew on (`tools/measure_resume.py`
measures how much that changes).

Every `train.eval_every` steps (and at the end) the policy is evaluated, deterministically, on a
separate env: success rate, terminal reward and end reasons go to TensorBoard (`eval/...`, per
manoeuvre for multi-manoeuvre runs) and to evaluations.csv, and the best so far (success rate,
then terminal reward; means over manoeuvres) is kept as best_model.zip. That evaluation uses no
global random generator, so it leaves training exactly as it would be without it, and sees the
observations normalised with the statistics of that moment, frozen. Each evaluation's row
carries the run's training wall and CPU time when it finished (`wall_time_s`, `cpu_time_s`,
every session counted): `jsbsim_mxs.evaluation.timing` reads the time to the first success.

What runs inside each `learn` call (checkpoints, evaluations, heartbeats, stop requests, RNG
states) is `jsbsim_mxs.training.session`; this module starts new runs and resumes.

Before torch computes anything the trainer chooses its CPU kernels (`jsbsim_mxs.training.kernels`:
with `train.reproducible`, the default, the same float operations on any x86 CPU) and records
them in metadata.json under "kernels".
"""

from __future__ import annotations

import os
import platform
import socket
import subprocess
import sys
from importlib import metadata as importlib_metadata
from pathlib import Path
from typing import Any

from ..files import make_folder, write_atomic
from . import imitate, kernels, normalize, rewardscale, runs, warmstart
from .algorithms import OFF_POLICY, KeywordError, build_model, model_class
from .config import MAX_TIMESTEPS, RunConfig
from .runs import RunError
from .session import (
    Stop,
    check_stop_after_saving,
    check_stop_before_training,
    inner_venv,
    learn,
    now,
    restore_rng,
)

# Checkpoint file names (kept here too for callers written before `jsbsim_mxs.training.runs`).
CHECKPOINT_RE = runs.CHECKPOINT_RE

__all__ = ["RunError", "load_run_config", "make_vec_env", "resume_run", "rollout_steps",
           "train", "whole_rollouts"]


def load_run_config(run: Path) -> RunConfig:
    """The run's config (kept here for callers written before `jsbsim_mxs.training.runs`)."""
    return runs.load_config(Path(run))


def _git_state() -> dict[str, Any]:
    root = Path(__file__).resolve().parents[2]
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True,
                                text=True, timeout=10, check=True).stdout.strip()
        dirty = bool(subprocess.run(["git", "status", "--porcelain"], cwd=root,
                                    capture_output=True, text=True, timeout=10).stdout.strip())
        return {"git_commit": commit, "git_dirty": dirty}
    except (OSError, subprocess.SubprocessError):
        return {"git_commit": None, "git_dirty": None}


def _versions() -> dict[str, str | None]:
    out: dict[str, str | None] = {"python": platform.python_version()}
    for dist in ("jsbsim-mxs", "jsbsim", "gymnasium", "stable-baselines3", "torch", "numpy"):
        try:
            out[dist] = importlib_metadata.version(dist)
        except importlib_metadata.PackageNotFoundError:
            out[dist] = None
    return out


def _manoeuvre_sources(cfg: RunConfig) -> dict[str, dict[str, str | None]]:
    """Each manoeuvre's spec and the sha256 of its source file: a run records which reward it
    was trained on, user manoeuvres included."""
    import hashlib
    import inspect

    from ..manoeuvres import manoeuvre_class

    out: dict[str, dict[str, str | None]] = {}
    for spec in cfg.env["manoeuvres"] or (cfg.env["manoeuvre"],):
        cls = manoeuvre_class(spec)
        try:
            path = inspect.getsourcefile(cls)
            digest = hashlib.sha256(Path(path).read_bytes()).hexdigest() if path else None
        except (TypeError, OSError):
            path = digest = None
        out[cls.name] = {"spec": spec, "source": path, "source_sha256": digest}
    return out


def rollout_steps(cfg: RunConfig) -> int:
    """Steps collected before each update: PPO's n_steps, SAC's and TD3's train_freq (in steps;
    1 when it counts episodes), times the number of envs."""
    if cfg.algo not in OFF_POLICY:
        return int(cfg.algo_table["n_steps"]) * int(cfg.train["n_envs"])
    freq = cfg.algo_table.get("train_freq", 1)
    steps = freq if isinstance(freq, int) else (int(freq[0]) if freq[1] == "step" else 1)
    return steps * int(cfg.train["n_envs"])


def whole_rollouts(steps: int, cfg: RunConfig) -> int:
    """`steps` rounded up to whole rollouts: what the trainer really trains."""
    rollout = rollout_steps(cfg)
    return -(-int(steps) // rollout) * rollout


def make_vec_env(cfg: RunConfig, seed: int | None, monitor_dir: Path | None = None):
    """The training envs, each in an SB3 Monitor (episode CSV in `monitor_dir` if given).

    With `seed` None the envs are left unseeded (a resume restores their generators instead).
    """
    import gymnasium as gym
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import SubprocVecEnv

    from .vecenv import BatchVecEnv

    kwargs, env_id = cfg.env_kwargs(training=True), cfg.env_id()

    def factory(rank: int):
        def make() -> gym.Env:
            # "jsbsim_mxs:" imports the package (which registers the ids) in whichever process
            # builds the env, a SubprocVecEnv worker included.
            env = gym.make(f"jsbsim_mxs:{env_id}", **kwargs)
            if monitor_dir is not None:
                path = monitor_dir / f"{rank}.monitor.csv"
                # Appended to on a resume, so the episode log of the whole run is one file.
                env = Monitor(env, str(path), info_keywords=("manoeuvre", "success",
                                                             "end_reason"),
                              override_existing=not path.is_file())
            else:
                env = Monitor(env)
            if cfg.train["reward_scale"]:  # outside the Monitor: it logs the true rewards
                env = rewardscale.scale_rewards(env, cfg.train["reward_scale"])
            return env
        return make

    n = int(cfg.train["n_envs"])
    cls = SubprocVecEnv if cfg.train["vec_env"] == "subproc" and n > 1 else BatchVecEnv
    venv = cls([factory(i) for i in range(n)])
    if seed is not None:  # env i's first reset (learning's) is seeded with seed + i
        venv.seed(seed)
    return venv


def normalized_env(cfg: RunConfig, venv: Any, saved: bytes | None = None) -> Any:
    """`venv` in the VecNormalize of `[normalize]` (training: statistics update), fresh or the
    one `saved` with a checkpoint; `venv` itself without `[normalize]`."""
    if not cfg.normalized:
        return venv
    from stable_baselines3.common.vec_env import VecNormalize

    if saved is not None:
        vn = normalize.loads(saved, "checkpoint")
        vn.set_venv(venv)
        vn.training = True
        return vn
    n = cfg.normalize
    return VecNormalize(venv, training=True, norm_obs=n["obs"], norm_reward=n["reward"],
                        clip_obs=n["clip_obs"], clip_reward=n["clip_reward"],
                        gamma=float(cfg.algo_table.get("gamma", 0.99)), epsilon=n["epsilon"])


def _session_entry(argv: list[str], start: int, resumed_from: str | None) -> dict[str, Any]:
    return {"started": now(), "argv": list(argv), "pid": os.getpid(),
            "host": socket.gethostname(), "from_steps": start, "to_steps": start,
            "resumed_from": resumed_from, "wall_time_s": 0.0, "status": "running"}


def _check_env(cfg: RunConfig) -> None:
    """Build the env once, so settings it refuses fail before anything is written."""
    try:
        cfg.make_env()
    except (ValueError, TypeError) as exc:
        raise RunError(f"{cfg.source}: the environment refuses these settings: {exc}") from None


def _kernels(reproducible: bool) -> dict[str, Any]:
    """Choose the CPU kernels and threads (`jsbsim_mxs.training.kernels`) before torch computes."""
    try:
        return kernels.apply(reproducible)
    except kernels.KernelError as exc:
        raise RunError(str(exc)) from None


def train(cfg: RunConfig, out: Path, *, resume: bool = False, progress: bool = True,
          argv: list[str] | None = None) -> Path:
    """Train a new run into `out` (absent or an empty folder); returns the model's path.

    The total is rounded up to whole rollouts (config.toml then says what was trained). With
    `resume=True` this is `resume_run(out)`, and `cfg` is not used.
    """
    out = Path(out)
    argv = list(sys.argv if argv is None else argv)
    if resume:
        return resume_run(out, progress=progress, argv=argv)
    requested = int(cfg.train["timesteps"])
    total = whole_rollouts(requested, cfg)
    if total != requested:
        cfg = cfg.with_overrides({"train.timesteps": total}, source="rounded to whole rollouts")
    with Stop() as stop:
        _restart_if_nothing_saved(out, cfg)
        runs.check_new_folder(out)
        _check_env(cfg)
        chosen = _kernels(bool(cfg.train["reproducible"]))
        check_stop_before_training(stop)
        path = _new_run(cfg, out, requested, total, argv, progress, stop, chosen)
    check_stop_after_saving(stop, out)
    return path


def _restart_if_nothing_saved(out: Path, cfg: RunConfig) -> None:
    """The same command again on a run killed before its first checkpoint starts it over."""
    if not runs.killed_before_checkpoint(out):
        return
    saved = (out / runs.CONFIG).read_text(encoding="utf-8")
    if saved != cfg.to_toml():
        raise RunError(f"{out} holds a run killed before its first checkpoint, with another "
                       f"config; rerun its own command (`jsbsim-mxs train --resume {out}` starts "
                       "it over) or choose another --out")
    print(f"note: {out} was killed before its first checkpoint; starting it over",
          file=sys.stderr)
    runs.clear_for_restart(out)


def _new_run(cfg: RunConfig, out: Path, requested: int, total: int, argv: list[str],
             progress: bool, stop: Stop, chosen: dict[str, Any]) -> Path:
    from ..aero.fits import load_fits

    seed = int(cfg.train["seed"])
    imitate.check(cfg)  # before anything is written
    source = warmstart.check(cfg)
    created = not out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise RunError(f"{out}: cannot create the run folder ({exc.strerror or exc})") from None
    note = (f" ({requested:,} asked for, rounded up: {cfg.algo} trains whole rollouts of "
            f"{rollout_steps(cfg):,} steps)" if total != requested else "")
    print(f"training {cfg.description} for {total:,} steps{note} into {out}")
    with runs.RunLock(out):
        meta: dict[str, Any] = {
            "format": runs.FORMAT, "format_version": runs.FORMAT_VERSION,
            "description": cfg.description, "seed": seed, "timesteps_requested": requested,
            "timesteps_planned": total, "rollout_steps": rollout_steps(cfg),
            "n_envs": int(cfg.train["n_envs"]), "algo": cfg.algo,
            "normalize": cfg.normalized, "versions": _versions(), **_git_state(),
            "fits_sha256": load_fits().sha256, "config": runs.CONFIG, "started": now(),
            "manoeuvres": _manoeuvre_sources(cfg), "kernels": chosen,
            "status": "running", "timesteps_done": 0, "wall_time_s": 0.0, "steps_per_s": None,
            "best": None, "last_checkpoint": None, "pid": os.getpid(),
            "host": socket.gethostname(), "heartbeat": now(),
            **({"init_from": source} if source is not None else {}),
            "sessions": [_session_entry(argv, 0, None)]}
        write_atomic(out / runs.CONFIG, cfg.to_toml())
        runs.write_metadata(out, meta)
        runs.append_command(out, argv)
        try:
            make_folder(out / runs.MONITOR)
            venv = normalized_env(cfg, make_vec_env(cfg, seed, out / runs.MONITOR))
            model = build_model(cfg.algo, venv, cfg.algo_kwargs(), seed=seed,
                                tensorboard_log=str(out / runs.TB))
            if source is not None:
                warmstart.apply(model, venv, source)
            if cfg.train["imitate"]:
                meta["imitate"] = imitate.pretrain(model, cfg, seed,
                                                   stop=lambda: stop.requested is not None,
                                                   out=out)
        except KeyboardInterrupt:  # Ctrl-C while imitating: nothing trained, nothing kept
            _undo_new_folder(out, created)
            print("interrupted while imitating, before training; nothing was kept (the same "
                  "command starts it over)", file=sys.stderr)
            raise
        except RunError:
            _undo_new_folder(out, created)
            raise
        except KeywordError as exc:  # a setting only the built model can check (its length)
            _undo_new_folder(out, created)
            raise RunError(f"{cfg.source}: {exc}; nothing was written") from None
        except Exception as exc:
            # Nothing trained: leave the folder as it was (absent or empty), and say which
            # setting the trainer refused (SB3 checks some values only in its constructor).
            _undo_new_folder(out, created)
            first = (str(exc).strip().splitlines() or [""])[0][:200]
            raise RunError(f"{cfg.source}: {cfg.algo} refuses these settings "
                           f"({type(exc).__name__}{': ' + first if first else ''}); nothing "
                           "was written") from None
        except BaseException as exc:
            meta.update(status="failed", error=f"{type(exc).__name__}: {exc}"[:500])
            runs.write_metadata(out, meta)
            raise
        return learn(out, cfg, meta, model, venv, start=0, total=total, progress=progress,
                      new=True, stop=stop)


def _undo_new_folder(out: Path, created: bool) -> None:
    """Remove what a new run wrote into `out` (it was absent or empty before)."""
    import shutil

    for entry in out.iterdir():
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry, ignore_errors=True)
        else:
            entry.unlink(missing_ok=True)
    if created:
        out.rmdir()


def _restore_buffer(model: Any, checkpoint: Path) -> None:
    """Put the replay buffer saved with `checkpoint` back; say so loudly when there is none."""
    path = runs.replay_buffer_path(checkpoint)
    if path.is_file():
        try:
            model.load_replay_buffer(path)
        except Exception as exc:
            raise RunError(f"{path}: unreadable replay buffer ({type(exc).__name__}); move it "
                           "away to resume with an empty one") from None
        return
    print(f"note: {checkpoint.name} has no replay buffer beside it (only the newest checkpoint "
          "keeps one); SAC/TD3 resumes learning from an empty buffer", file=sys.stderr)


def _legacy_sessions(meta: dict[str, Any]) -> list[dict[str, Any]]:
    """Sessions of a run folder written before they were recorded."""
    wall = float(meta.get("wall_time_s", 0.0)) + float(meta.get("wall_time_s_before_resume", 0))
    return [{"started": meta.get("started"), "argv": None, "from_steps": 0,
             "to_steps": int(meta.get("timesteps_done", 0)), "wall_time_s": wall,
             "status": meta.get("status")}]


def resume_run(run: Path, *, steps: int | None = None, progress: bool = True,
               argv: list[str] | None = None) -> Path:
    """Continue `run` from its newest valid checkpoint to its planned total, or to `steps`.

    A finished run is only extended when `steps` (a new total beyond what it has) is given;
    its model.zip is then replaced at the end, and its last checkpoint keeps the old model.
    """
    run = Path(run)
    argv = list(sys.argv if argv is None else argv)
    runs.require_run(run)
    cfg = runs.load_config(run)
    meta = runs.read_metadata(run)
    if runs.killed_before_checkpoint(run):  # nothing to continue from: the same run again
        return _start_over(run, cfg, steps, progress, argv)
    total, start_file, start, notes = _resume_point(run, cfg, meta, steps)
    imitate.require_data(cfg, run)
    # A run from before kernels were recorded trained on the machine's own: resume it on those.
    reproducible = bool(cfg.train["reproducible"]) and "kernels" in meta
    chosen = _kernels(reproducible)
    with Stop() as stop, runs.RunLock(run):
        for note in notes:
            print(f"note: {note}", file=sys.stderr)
        removed = runs.clean_temporaries(run)
        if removed:
            print(f"note: removed {len(removed)} half-written file(s) of a killed process",
                  file=sys.stderr)
        model, venv, state = _load_checkpoint(run, cfg, start_file)
        check_stop_before_training(stop)
        if total != int(cfg.train["timesteps"]):
            cfg = cfg.with_overrides({"train.timesteps": total}, source="--steps")
            write_atomic(run / runs.CONFIG, cfg.to_toml())
        _record_session(run, meta, start_file, start, total, argv, chosen)
        model.tensorboard_log = str(run / runs.TB)  # the folder may have moved
        _restore_generators(venv, state, cfg, start, start_file)
        path = learn(run, cfg, meta, model, venv, start=start, total=total,
                      progress=progress, new=False, stop=stop)
    check_stop_after_saving(stop, run)
    return path


def _start_over(run: Path, cfg: RunConfig, steps: int | None, progress: bool,
                argv: list[str]) -> Path:
    """A run killed before its first checkpoint trains again from nothing, to `steps` if given."""
    if steps is not None:
        cfg = cfg.with_overrides({"train.timesteps": int(steps)}, source="--steps")
    print(f"note: {run} was killed before its first checkpoint; starting it over",
          file=sys.stderr)
    runs.clear_for_restart(run)
    return train(cfg, run, progress=progress, argv=argv)


def _resume_point(run: Path, cfg: RunConfig, meta: dict[str, Any], steps: int | None
                  ) -> tuple[int, Path, int, list[str]]:
    """The total to train to and where to start: the file, its steps and notes on any damaged
    newer checkpoints; a RunError when there is nothing to resume or `steps` is no new total."""
    if runs.is_active(run):
        raise RunError(f"{run}: being trained right now by process {meta.get('pid', '?')} on "
                       f"{meta.get('host', '?')}; wait for it or stop it first")
    status = meta.get("status")
    done = int(meta.get("timesteps_done", 0))
    planned = int(cfg.train["timesteps"])
    if steps is not None and (isinstance(steps, bool) or not 1 <= int(steps) <= MAX_TIMESTEPS):
        raise RunError(f"--steps must be a number of steps in 1..{MAX_TIMESTEPS:_}, got "
                       f"{steps!r}")
    if status == "finished" and steps is None:
        raise RunError(f"{run}: finished ({done:,} of {planned:,} steps), nothing to resume; to "
                       f"train it further give a new total: --resume {run} --steps N "
                       f"(N > {done:,})")
    total = whole_rollouts(steps, cfg) if steps is not None else planned
    notes: list[str] = []
    model_file = run / runs.MODEL
    if status == "finished" and runs.model_problem(model_file) is None and not any(
            s == done for s, _ in runs.list_checkpoints(run)):
        start_file, start = model_file, done  # a run from before final checkpoints existed
    else:
        start_file, start, notes = runs.newest_valid_checkpoint(run)
    runs.check_trained_manoeuvres(run, cfg)
    if total <= start and steps is not None:
        raise RunError(f"--steps {steps:,} ({total:,} in whole rollouts) is not beyond the "
                       f"{start:,} steps {run} already has")
    if total < start:  # config.toml's total edited below what was done: nothing would train
        raise RunError(f"{run / runs.CONFIG}: train.timesteps {total:,} is below the {start:,} "
                       f"steps the checkpoint has; give a new total: --resume {run} --steps N "
                       f"(N > {start:,})")
    return total, start_file, start, notes


def _load_checkpoint(run: Path, cfg: RunConfig, start_file: Path) -> tuple[Any, Any, Any]:
    """The model of `start_file` on fresh envs (its VecNormalize statistics and replay buffer
    restored), and the RNG states saved with it."""
    state = runs.read_state(start_file)
    saved_norm = normalize.read_member(start_file)
    if cfg.normalized and saved_norm is None:
        raise RunError(f"{start_file}: holds no VecNormalize statistics, but "
                       f"{run / runs.CONFIG} normalises; cannot resume it")
    make_folder(run / runs.MONITOR)
    venv = make_vec_env(cfg, None, run / runs.MONITOR)
    try:
        venv = normalized_env(cfg, venv, saved_norm)
        model = model_class(cfg.algo).load(start_file, env=venv, device="cpu")
    except Exception as exc:
        venv.close()
        raise RunError(f"{start_file}: cannot be loaded with this config "
                       f"({type(exc).__name__}: {str(exc)[:160]})") from None
    if cfg.algo in OFF_POLICY:
        _restore_buffer(model, start_file)
    return model, venv, state


def _record_session(run: Path, meta: dict[str, Any], start_file: Path, start: int, total: int,
                    argv: list[str], chosen: dict[str, Any]) -> None:
    """Say what resumes, and enter this session in the metadata and command.txt."""
    what = "extending" if meta.get("status") == "finished" else "resuming"
    print(f"{what} {run} from {start_file.name} ({start:,} steps) to {total:,} steps"
          + (f" ({meta['status_note']})" if meta.get("status_note") else ""))
    if "sessions" not in meta:
        meta["sessions"] = _legacy_sessions(meta)
    meta.pop("status_note", None)
    meta.pop("error", None)
    meta.update(format=runs.FORMAT, format_version=runs.FORMAT_VERSION,
                timesteps_planned=total, timesteps_done=start, pid=os.getpid(),
                host=socket.gethostname(), resumed_from=start_file.name)
    meta["sessions"].append({**_session_entry(argv, start, start_file.name),
                             "kernels": chosen})
    runs.append_command(run, argv)


def _restore_generators(venv: Any, state: Any, cfg: RunConfig, start: int,
                        start_file: Path) -> None:
    # PPO.load re-seeds every generator with the run's seed and queues that seed for the
    # envs' next reset; the saved states replace all of it.
    inner_venv(venv)._reset_seeds()
    if state:
        for note in restore_rng(venv, state):
            print(f"note: {note}", file=sys.stderr)
    else:
        venv.seed(int(cfg.train["seed"]) + start)
        print(f"note: {start_file.name} holds no RNG states (written by an older version); "
              "the generators are seeded afresh", file=sys.stderr)
