"""One training session of a run: the SB3 `learn` call with its checkpoints, evaluations,
heartbeats, progress bar and stop requests, and the RNG states a checkpoint holds.

`jsbsim_mxs.training.train` starts sessions for new runs and resumes; this module is what runs
inside each (the module docstring there says what a checkpoint holds and when evaluations run).
"""

from __future__ import annotations

import base64
import random
import signal
import sys
import threading
import time
from collections import deque
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from ..envs.episodes import all_succeeded, evaluate_policy, headline
from ..files import make_folder
from . import algorithms, imitate, normalize, rewardscale, runs
from .algorithms import OFF_POLICY, clip_per_network
from .config import RunConfig

HEARTBEAT_S = 30.0
EVAL_SEED = 0  # the evaluation after training starts from the same seeds
BEST_METRIC = "success rate, then terminal reward (means over manoeuvres)"


def now() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%S%z")


def _vecnormalize(model: Any) -> Any:
    """The model's VecNormalize, or None."""
    from stable_baselines3.common.vec_env import VecNormalize  # heavy

    env = model.get_env()
    return env if isinstance(env, VecNormalize) else None


def inner_venv(venv: Any) -> Any:
    """The VecEnv under any wrappers (its seeds are the ones reset queues)."""
    return getattr(venv, "unwrapped", venv)


# --- RNG states -------------------------------------------------------------------------------
def rng_state(model: Any) -> dict[str, Any]:
    """Every generator training draws from: torch, numpy's global, Python's, each env's; and
    the envs' reward-scale statistics with `train.reward_scale = "per_manoeuvre"`."""
    import torch  # heavy

    name, keys, pos, has_gauss, cached = np.random.get_state()
    version, internal, gauss_next = random.getstate()
    envs = [g.bit_generator.state for g in model.get_env().get_attr("np_random")]
    state = {
        "format": 1, "num_timesteps": int(model.num_timesteps),
        "torch": base64.b64encode(torch.get_rng_state().numpy().tobytes()).decode("ascii"),
        "numpy": {"name": name, "keys": keys.tolist(), "pos": int(pos),
                  "has_gauss": int(has_gauss), "cached_gaussian": float(cached)},
        "python": {"version": version, "internal": list(internal), "gauss_next": gauss_next},
        "envs": envs,
    }
    norms = rewardscale.norm_states(model.get_env())
    if norms is not None:
        state["reward_scale"] = norms
    return state


def restore_rng(venv: Any, state: dict[str, Any]) -> list[str]:
    """Put the generators back as `rng_state` saved them; returns notes on what could not be."""
    import torch  # heavy

    notes = []
    torch.set_rng_state(torch.frombuffer(bytearray(base64.b64decode(state["torch"])),
                                         dtype=torch.uint8))
    n = state["numpy"]
    np.random.set_state((n["name"], np.array(n["keys"], dtype=np.uint32), n["pos"],
                         n["has_gauss"], n["cached_gaussian"]))
    p = state["python"]
    random.setstate((p["version"], tuple(p["internal"]), p["gauss_next"]))
    if "reward_scale" in state:
        notes += rewardscale.restore_norm_states(venv, state["reward_scale"])
    envs = state.get("envs", [])
    if len(envs) != venv.num_envs:
        notes.append(f"the checkpoint has {len(envs)} env generator(s) for {venv.num_envs} "
                     "env(s); the envs keep fresh ones")
        return notes
    for i, s in enumerate(envs):
        bit_generator = getattr(np.random, s["bit_generator"])()
        bit_generator.state = s
        venv.set_attr("np_random", np.random.Generator(bit_generator), indices=[i])
    return notes


# --- stopping ---------------------------------------------------------------------------------
class Stop:
    """Ctrl-C and SIGTERM ask training to stop at the next step instead of raising wherever the
    code happens to be; repeats while the checkpoint is saved are acknowledged, not obeyed."""

    def __init__(self) -> None:
        self.requested: str | None = None
        self._old: dict[int, Any] = {}

    def __enter__(self) -> Stop:
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, signum: int, frame: Any) -> None:
        if self.requested is None:
            self.requested = signal.Signals(signum).name
            print(f"\n{self.requested}: stopping; saving the state of the last update "
                  "(a second Ctrl-C does not interrupt the save)", file=sys.stderr, flush=True)
        else:
            print("still saving; please wait", file=sys.stderr, flush=True)

    def __exit__(self, *exc: object) -> None:
        for sig, old in self._old.items():
            signal.signal(sig, old)


# --- one training session ---------------------------------------------------------------------
class Session:
    """Checkpoints, evaluations, heartbeats and the progress bar of one `learn` call."""

    def __init__(self, run: Path, cfg: RunConfig, meta: dict[str, Any], *, start: int,
                 total: int, progress: bool, stop: Stop) -> None:
        self.run, self.cfg, self.meta, self.stop = run, cfg, meta, stop
        self.start, self.total, self.progress = start, total, progress
        self.every = int(cfg.train["checkpoint_every"])
        self.eval_every = int(cfg.train["eval_every"])
        self.eval_episodes = int(cfg.train["eval_during_episodes"])
        self.next_ckpt = (start // self.every + 1) * self.every
        self.next_eval = (start // self.eval_every + 1) * self.eval_every if self.eval_every else 0
        best = meta.get("best") or {}
        self.best_key = ((best["success_rate"], best["terminal_reward_mean"])
                         if "success_rate" in best else None)
        self.last_eval: int | None = None
        self.eval_env: Any = None
        self.reasons_seen: dict[str, set[str]] = {}
        self.snapshot: tuple[int, dict[str, Any]] | None = None
        self.t0 = time.perf_counter()
        self.c0 = time.process_time()  # CPU time: the steady measure on a shared core
        self.last_beat = 0.0
        self.bar: Any = None
        self.rewards: deque[float] = deque(maxlen=20)
        self.postfix: dict[str, str] = {}
        self.steps_now = start
        self.stopped = False  # True once a step has told SB3 to stop collecting
        self.until_success = bool(cfg.train["until_success"])
        self.succeeded: int | None = None  # steps of the passing evaluation (until_success)

    # metadata ------------------------------------------------------------------------------
    def wall(self) -> float:
        return time.perf_counter() - self.t0

    def update_meta(self, **fields: Any) -> None:
        session = self.meta["sessions"][-1]
        session.update(wall_time_s=round(self.wall(), 2),
                       cpu_time_s=round(time.process_time() - self.c0, 2),
                       to_steps=int(self.steps_now))
        walls = [s.get("wall_time_s", 0.0) for s in self.meta["sessions"]]
        trained = [max(0, s.get("to_steps", 0) - s.get("from_steps", 0))
                   for s in self.meta["sessions"]]
        self.meta.update(wall_time_s=round(sum(walls), 2), heartbeat=now(),
                         steps_per_s=round(sum(trained) / max(sum(walls), 1e-9), 1), **fields)
        runs.write_metadata(self.run, self.meta)
        self.last_beat = time.monotonic()

    # checkpoints and models ----------------------------------------------------------------
    def checkpoint(self, model: Any, steps: int, state: dict[str, Any]) -> Path:
        folder = self.run / runs.CHECKPOINTS
        make_folder(folder)
        path = folder / f"ckpt_{steps}_steps.zip"
        if self.cfg.algo in OFF_POLICY:
            runs.save_replay_buffer(model, path)
        runs.save_model(model, path, state, _norm_bytes(model))
        if self.cfg.algo in OFF_POLICY:
            runs.prune_replay_buffers(path)
        self.update_meta(timesteps_done=steps, last_checkpoint=f"{runs.CHECKPOINTS}/{path.name}")
        return path

    # evaluation ----------------------------------------------------------------------------
    def evaluate(self, model: Any, steps: int) -> None:
        if self.eval_env is None:
            self.eval_env = self.cfg.make_env()
        result = evaluate_policy(normalize.frozen(model, _vecnormalize(model)), self.eval_env,
                                 episodes=self.eval_episodes, seed=EVAL_SEED)
        head = headline(result)
        key = (head["success_rate"], head["terminal_reward_mean"])
        is_best = self.best_key is None or key > self.best_key
        if is_best:
            runs.save_model(model, self.run / runs.BEST_MODEL, vecnormalize=_norm_bytes(model))
            self.best_key = key
            self.meta["best"] = {
                "timesteps": steps, "session": len(self.meta["sessions"]),
                "success_rate": head["success_rate"],
                "terminal_reward_mean": head["terminal_reward_mean"], "metric": BEST_METRIC}
        # Training wall time of the run (every session) when this evaluation was done.
        before = self.meta["sessions"][:-1]
        wall = sum(s.get("wall_time_s", 0.0) for s in before) + self.wall()
        cpu = sum(s.get("cpu_time_s", 0.0) for s in before) + time.process_time() - self.c0
        rows = []
        for name, r in result.items():
            rows.append({"session": len(self.meta["sessions"]), "timesteps": steps,
                         "wall_time_s": f"{wall:.2f}", "cpu_time_s": f"{cpu:.2f}",
                         "manoeuvre": name, "episodes": r["episodes"],
                         **{k: repr(float(r[k])) for k in (
                             "success_rate", "terminal_reward_mean", "terminal_reward_std",
                             "episode_reward_mean", "steps_mean")},
                         "end_reasons": ";".join(f"{k}={v:g}" for k, v in r["end_reasons"].items()),
                         "best": int(is_best)})
        runs.append_evaluations(self.run, rows)
        self._log(model, result, steps)
        self.last_eval = steps
        self.postfix["eval_success"] = f"{head['success_rate']:.2f}"
        self.postfix["eval_terminal"] = f"{head['terminal_reward_mean']:.2f}"
        # The success test of `jsbsim-mxs results time-to-success`.
        if self.until_success and all_succeeded(result):
            self.succeeded = steps

    def _log(self, model: Any, result: dict[str, dict[str, Any]], steps: int) -> None:
        from stable_baselines3.common.logger import TensorBoardOutputFormat  # heavy

        writer = next((f.writer for f in model.logger.output_formats
                       if isinstance(f, TensorBoardOutputFormat)), None)
        if writer is None:
            return
        single = len(result) == 1
        for name, r in result.items():
            prefix = "eval" if single or name == "all" else f"eval/{name}"
            writer.add_scalar(f"{prefix}/success_rate", r["success_rate"], steps)
            writer.add_scalar(f"{prefix}/terminal_reward", r["terminal_reward_mean"], steps)
            writer.add_scalar(f"{prefix}/episode_reward", r["episode_reward_mean"], steps)
            writer.add_scalar(f"{prefix}/episode_steps", r["steps_mean"], steps)
            seen = self.reasons_seen.setdefault(prefix, set())
            seen.update(r["end_reasons"])
            for reason in sorted(seen):  # a reason seen before and not now is a 0, not a gap
                writer.add_scalar(f"{prefix}/end_reason/{reason}",
                                  r["end_reasons"].get(reason, 0.0), steps)
        writer.flush()

    # SB3 callback hooks --------------------------------------------------------------------
    def on_training_start(self, model: Any) -> None:
        self.bar = tqdm(total=self.total, initial=model.num_timesteps, unit="step",
                        dynamic_ncols=True, disable=not self.progress, smoothing=0.05)

    def on_rollout_start(self, model: Any) -> None:
        steps = int(model.num_timesteps)
        self.steps_now = steps
        self.snapshot = (steps, rng_state(model))
        if steps <= self.start:
            return  # no update yet in this session: nothing new to save
        if self.eval_every and steps >= self.next_eval:
            self.evaluate(model, steps)
            self.next_eval = (steps // self.eval_every + 1) * self.eval_every
        if steps >= self.next_ckpt:
            self.checkpoint(model, steps, self.snapshot[1])
            self.next_ckpt = (steps // self.every + 1) * self.every
        elif time.monotonic() - self.last_beat > HEARTBEAT_S:
            self.update_meta()

    def on_rollout_end(self, model: Any) -> None:
        if self.cfg.per_manoeuvre_advantages:  # looked up here: tests spy on it
            algorithms.normalize_advantages_per_manoeuvre(model.rollout_buffer,
                                                          len(self.cfg.env["manoeuvres"]))

    def on_step(self, model: Any, local: dict[str, Any]) -> bool:
        for info in local.get("infos", []):
            if "episode" in info:
                self.rewards.append(float(info["episode"]["r"]))
        self.steps_now = int(model.num_timesteps)
        self.bar.update(self.steps_now - self.bar.n)
        if self.rewards and self.bar.n % 512 < model.n_envs:
            self.bar.set_postfix(reward=f"{sum(self.rewards) / len(self.rewards):.2f}",
                                 **self.postfix, refresh=False)
        if self.stop.requested is not None:
            self.stopped = True
        return not self.stopped and self.succeeded is None

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _norm_bytes(model: Any) -> bytes | None:
    vn = _vecnormalize(model)
    return None if vn is None else normalize.dumps(vn)


def _save_final(run: Path, model: Any) -> None:
    """model.zip, and vecnormalize.pkl beside it (first: model.zip marks the run done)."""
    data = _norm_bytes(model)
    if data is not None:
        runs.save_vecnormalize(run, data)
    runs.save_model(model, run / runs.MODEL, vecnormalize=data)


def _hooks(session: Session):
    from stable_baselines3.common.callbacks import BaseCallback  # heavy

    class Hooks(BaseCallback):
        def _on_training_start(self) -> None:
            session.on_training_start(self.model)

        def _on_rollout_start(self) -> None:
            session.on_rollout_start(self.model)

        def _on_rollout_end(self) -> None:  # called after SB3 computed returns and advantages
            session.on_rollout_end(self.model)

        def _on_step(self) -> bool:
            return session.on_step(self.model, self.locals)

    return Hooks()


def learn(run: Path, cfg: RunConfig, meta: dict[str, Any], model: Any, venv: Any, *,
           start: int, total: int, progress: bool, new: bool, stop: Stop) -> Path:
    """Train from `start` to `total`, then save the outcome; shared by new runs and resumes.

    A stop requested before or during learning ends it at the next step, with a checkpoint of
    the last update; raises KeyboardInterrupt then."""
    if cfg.train["grad_clip"] == "per_network":
        clip_per_network(model, float(cfg.ppo["max_grad_norm"]))
    imitate.keep(model, cfg, run)  # after the clip: its gradient is added unclipped
    session = Session(run, cfg, meta, start=start, total=total, progress=progress, stop=stop)
    try:
        session.update_meta(status="running")
        if total > start:
            model.learn(total_timesteps=total - start, callback=_hooks(session),
                        reset_num_timesteps=new, tb_log_name=cfg.algo.lower(),
                        progress_bar=False)
    except BaseException as exc:
        session.close()
        session.meta["sessions"][-1].update(status="failed", ended=now())
        session.update_meta(status="failed", error=f"{type(exc).__name__}: {exc}"[:500])
        venv.close()
        raise
    session.close()
    if session.stopped:
        steps, state = session.snapshot or (int(model.num_timesteps), rng_state(model))
        # The weights are those of the last update; the steps of the rollout in progress
        # are dropped, so the checkpoint is exactly the state at that rollout's start.
        model.num_timesteps = steps
        session.steps_now = steps
        path = session.checkpoint(model, steps, state)
        session.meta["sessions"][-1].update(status="interrupted", ended=now())
        session.update_meta(status="interrupted")
        venv.close()
        print(f"interrupted at {steps:,} of {total:,} steps: saved {path.relative_to(run)}; "
              f"`jsbsim-mxs train --resume {run}` continues", file=sys.stderr)
        raise KeyboardInterrupt
    state = None
    if session.succeeded is not None and session.snapshot is not None and \
            session.snapshot[0] == session.succeeded < model.num_timesteps:
        # The passing evaluation flew the weights at that rollout's start; the one step
        # collected since is dropped, so the run ends on exactly the model that passed.
        model.num_timesteps, state = session.snapshot
        session.meta["stopped_at_success"] = session.succeeded
        print(f"first success at {session.succeeded:,} steps: stopped there "
              "(train.until_success)", file=sys.stderr)
    steps = int(model.num_timesteps)
    session.steps_now = steps
    if session.eval_every and session.last_eval != steps and steps > start:
        session.evaluate(model, steps)
    if steps > start or not (run / runs.MODEL).is_file():
        session.checkpoint(model, steps, state or rng_state(model))
        _save_final(run, model)
    session.meta["sessions"][-1].update(status="finished", ended=now())
    session.update_meta(status="finished", timesteps_done=steps)
    venv.close()
    return run / runs.MODEL


def check_stop_after_saving(stop: Stop, run: Path) -> None:
    if stop.requested:  # a stop while the final files were written: they are whole
        print(f"training finished and saved ({run / runs.MODEL}); stopped before anything "
              "else", file=sys.stderr)
        raise KeyboardInterrupt


def check_stop_before_training(stop: Stop) -> None:
    if stop.requested:
        print("interrupted before training started; nothing was written", file=sys.stderr)
        raise KeyboardInterrupt
