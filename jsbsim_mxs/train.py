"""Train a PPO agent for a manoeuvre into a run folder, and resume one.

A run folder holds everything needed to trust, compare and reuse a run:
`model.zip`, `config.toml` (every setting used, resolved), `metadata.json` (seed, versions,
git commit, fits hash, wall time, steps/s), `checkpoints/`, `tb/` (TensorBoard) and, after the
evaluation, `eval/`. With `n_envs = 1` the algorithm is exactly the published one (SB3 PPO,
MlpPolicy, defaults); more environments collect the same number of steps per update from
several copies, which is faster but a different batch.
"""

from __future__ import annotations

import json
import os
import platform
import re
import subprocess
import sys
import time
from collections import deque
from importlib import metadata as importlib_metadata
from pathlib import Path
from typing import Any

from .config import ConfigError, RunConfig, load_config

CHECKPOINT_RE = re.compile(r"ckpt_(\d+)_steps\.zip$")


class RunError(ValueError):
    """A run folder that cannot be used; the message names the file."""


def _git_state() -> dict[str, Any]:
    root = Path(__file__).resolve().parent.parent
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

    from .manoeuvres import manoeuvre_class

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


def make_vec_env(cfg: RunConfig, seed: int):
    import gymnasium as gym
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    import jsbsim_mxs  # noqa: F401 - registers the environment

    kwargs = cfg.env_kwargs()

    def factory(rank: int):
        def make() -> gym.Env:
            env = Monitor(gym.make("jsbsim_mxs:jsbsim_mxs/MXS-v0", **kwargs))
            env.reset(seed=seed + rank)
            return env
        return make

    n = int(cfg.train["n_envs"])
    cls = SubprocVecEnv if cfg.train["vec_env"] == "subproc" and n > 1 else DummyVecEnv
    venv = cls([factory(i) for i in range(n)])
    venv.seed(seed)
    return venv


def _callbacks(out: Path, cfg: RunConfig, total: int, progress: bool):
    from stable_baselines3.common.callbacks import BaseCallback

    class Progress(BaseCallback):
        """A progress bar with steps/s and the mean reward of the last 20 episodes."""

        def __init__(self) -> None:
            super().__init__()
            self.rewards: deque[float] = deque(maxlen=20)
            self.bar = None

        def _on_training_start(self) -> None:
            from tqdm import tqdm

            # PPO collects whole rollouts, so it stops at the first multiple past the total.
            batch = self.model.n_steps * self.model.n_envs
            self.bar = tqdm(total=-(-total // batch) * batch, initial=self.model.num_timesteps,
                            unit="step",
                            dynamic_ncols=True, disable=not progress, smoothing=0.05)

        def _on_step(self) -> bool:
            for info in self.locals.get("infos", []):
                if "episode" in info:
                    self.rewards.append(float(info["episode"]["r"]))
            self.bar.update(self.model.num_timesteps - self.bar.n)
            if self.rewards and self.n_calls % 500 == 0:
                self.bar.set_postfix(reward=f"{sum(self.rewards) / len(self.rewards):.2f}")
            return True

        def _on_training_end(self) -> None:
            self.bar.close()

    class Checkpoint(BaseCallback):
        """Save at the end of the first rollout past each interval: a resumed run then starts
        a fresh rollout exactly where the saved one ended."""

        def __init__(self, every: int) -> None:
            super().__init__()
            self.every = every
            self.next = 0

        def _on_training_start(self) -> None:
            self.next = (self.model.num_timesteps // self.every + 1) * self.every

        def _on_step(self) -> bool:
            return True

        def _on_rollout_end(self) -> None:
            if self.model.num_timesteps >= self.next:
                folder = out / "checkpoints"
                folder.mkdir(exist_ok=True)
                self.model.save(folder / f"ckpt_{self.model.num_timesteps}_steps.zip")
                self.next = (self.model.num_timesteps // self.every + 1) * self.every

    return [Checkpoint(int(cfg.train["checkpoint_every"])), Progress()]


def latest_checkpoint(run: Path) -> tuple[Path, int] | None:
    found = []
    for p in (run / "checkpoints").glob("ckpt_*_steps.zip"):
        m = CHECKPOINT_RE.search(p.name)
        if m:
            found.append((int(m.group(1)), p))
    if not found:
        return None
    steps, path = max(found)
    return path, steps


def _write_json(path: Path, data: dict[str, Any]) -> None:
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(data, indent=2, sort_keys=True) + "\n")
    os.replace(tmp, path)


def train(cfg: RunConfig, out: Path, *, resume: bool = False, progress: bool = True,
          evaluate_after: bool = True) -> Path:
    """Train (or resume) into `out`; returns the path of the saved model."""
    import torch
    from stable_baselines3 import PPO

    from .fits import load_fits

    # One thread per process: these networks are tiny, and two runs share two cores.
    torch.set_num_threads(int(os.environ.get("JSBSIM_MXS_TORCH_THREADS", "1")))
    out.mkdir(parents=True, exist_ok=True)
    total = int(cfg.train["timesteps"])
    seed = int(cfg.train["seed"])
    meta_path = out / "metadata.json"
    meta: dict[str, Any] = {
        "seed": seed, "timesteps_planned": total, "n_envs": int(cfg.train["n_envs"]),
        "versions": _versions(), **_git_state(),
        "fits_sha256": load_fits().sha256, "config": "config.toml",
        "manoeuvres": _manoeuvre_sources(cfg),
        "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
    if not resume:
        (out / "config.toml").write_text(cfg.to_toml())
    venv = make_vec_env(cfg, seed)
    start = None
    if resume:
        found = latest_checkpoint(out)
        if found is None:
            raise RunError(f"{out}: no checkpoint to resume from in {out / 'checkpoints'}")
        start = found[0]
        model = PPO.load(start, env=venv, device="cpu")
        old = json.loads(meta_path.read_text()) if meta_path.is_file() else {}
        meta["resumed_from"] = start.name
        meta["wall_time_s_before_resume"] = old.get("wall_time_s", 0.0)
    else:
        model = PPO("MlpPolicy", venv, seed=seed, device="cpu", verbose=0,
                    tensorboard_log=str(out / "tb"), **cfg.ppo_kwargs())
    _write_json(meta_path, {**meta, "status": "running"})
    steps0 = model.num_timesteps
    t0 = time.perf_counter()
    status = "finished"
    try:
        model.learn(total_timesteps=total - steps0, callback=_callbacks(out, cfg, total, progress),
                    reset_num_timesteps=not resume, tb_log_name="ppo", progress_bar=False)
    except KeyboardInterrupt:
        status = "interrupted"
        (out / "checkpoints").mkdir(exist_ok=True)
        model.save(out / "checkpoints" / f"ckpt_{model.num_timesteps}_steps.zip")
        print(f"interrupted: saved a checkpoint; `jsbsim-mxs train --resume {out}` continues",
              file=sys.stderr)
    wall = time.perf_counter() - t0
    meta.update(status=status, timesteps_done=int(model.num_timesteps), wall_time_s=round(wall, 2),
                steps_per_s=round((model.num_timesteps - steps0) / max(wall, 1e-9), 1))
    if status == "finished":
        model.save(out / "model.zip")
    _write_json(meta_path, meta)
    venv.close()
    if status == "interrupted":
        raise KeyboardInterrupt
    if evaluate_after:
        from .evaluate import evaluate_run

        evaluate_run(out, episodes=int(cfg.train["eval_episodes"]) or 1)
    return out / "model.zip"


def load_run_config(run: Path) -> RunConfig:
    path = run / "config.toml"
    if not path.is_file():
        raise RunError(f"{run}: not a run folder (no config.toml)")
    try:
        return load_config(path)
    except ConfigError as exc:
        raise RunError(str(exc)) from None
