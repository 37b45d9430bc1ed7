"""Run a sweep on Ray Tune: each trial an ordinary `jsbsim-mxs train` into its run folder.

Why a subprocess per trial: the trial is then exactly what a user would have trained (same CLI,
same run folder, same resume), and it can always save a checkpoint when it is stopped. Ray runs
a Tune function in a thread it never interrupts, and stops a trial (ASHA, Ctrl-C, a crash) by
ending the worker process; the trainer child is started with the parent-death signal set to
SIGINT, so whatever ends its worker, it saves a checkpoint and exits, as on Ctrl-C.

Bookkeeping is the sweep folder, not Tune's experiment state: before Ray starts, every trial
folder is looked at (:func:`jsbsim_mxs.sweep.trial_state`); finished and early-stopped trials are
kept, interrupted ones resume from their checkpoints, pending ones start. Tune's own files go to
`<sweep>/_ray/` and are never read back, so they may be deleted.

Ctrl-C: the first one creates `<sweep>/.stop`; every running trial sees it within half a second,
sends SIGINT to its trainer (which checkpoints) and waits for it; trials not yet started return
at once. A second Ctrl-C stops at once.
"""

from __future__ import annotations

import contextlib
import csv
import ctypes
import json
import os
import shutil
import signal
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from .sweep import (
    _CURVE_COLUMNS,
    CURVE_FILE,
    EARLY_STOPPED_FILE,
    FINISHED,
    INTERRUPTED,
    PENDING,
    STOPPED,
    UNEVALUATED,
    Sweep,
    SweepError,
    Trial,
    make_trial,
    read_curve,
    trial_state,
    trial_values,
    trials_folder,
)

RAY_HINT = ("Ray Tune is not installed; install it with: pip install 'jsbsim-mxs[sweep]' "
            "(or pip install 'ray[tune]')")
STOP_FILE = ".stop"
_POLL_S = 0.5


def ray_available() -> bool:
    import importlib.util

    return importlib.util.find_spec("ray") is not None and \
        importlib.util.find_spec("ray.tune") is not None


# --- inside a Ray worker: one trial ---------------------------------------------------------


def _die_with_parent() -> None:  # runs in the child between fork and exec
    with contextlib.suppress(OSError, AttributeError):
        # Ray's worker threads block SIGINT, and the mask survives fork and exec: the trainer
        # would never see its KeyboardInterrupt.
        signal.pthread_sigmask(signal.SIG_UNBLOCK, [signal.SIGINT])
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGINT)  # PR_SET_PDEATHSIG


def evaluate_policy(path: Path, cfg: Any) -> dict[str, float]:
    """The deterministic evaluation of a saved model from the published start: terminal reward
    (mean over the run's manoeuvres) and success (the fraction of them that succeed)."""
    import torch
    from stable_baselines3 import PPO

    from .env import MXSEnv
    from .evaluate import fly_episode

    torch.set_num_threads(1)
    model = PPO.load(path, device="cpu")
    env = MXSEnv(**cfg.env_kwargs())
    rewards, wins = [], []
    for name in env.manoeuvre_names:
        _, s = fly_episode(model, env, seed=0, options={"manoeuvre": name} if env.multi else None)
        rewards.append(s["terminal_reward"])
        wins.append(float(s["success"]))
    env.close()
    return {"terminal_reward": statistics.fmean(rewards), "success": statistics.fmean(wins)}


def _append_curve(folder: Path, row: dict[str, float]) -> None:
    path = folder / CURVE_FILE
    new = not path.is_file()
    with path.open("a", newline="") as fh:
        w = csv.writer(fh)
        if new:
            w.writerow(_CURVE_COLUMNS)
        w.writerow([int(row["timesteps"]), repr(row["terminal_reward"]), repr(row["success"])])


def _drop_curve_rows(folder: Path, steps: int) -> None:
    rows = [r for r in read_curve(folder) if int(r["timesteps"]) != steps]
    (folder / CURVE_FILE).unlink()
    for r in rows:
        _append_curve(folder, r)


class _Watcher:
    """Evaluates each new checkpoint of a running trial, and the final model."""

    def __init__(self, folder: Path, cfg: Any) -> None:
        self.folder, self.cfg = folder, cfg
        self.done = {int(r["timesteps"]) for r in read_curve(folder)}

    def new_rows(self, final: bool = False) -> list[dict[str, float]]:
        from .train import CHECKPOINT_RE

        found = []
        for p in (self.folder / "checkpoints").glob("ckpt_*_steps.zip"):
            m = CHECKPOINT_RE.search(p.name)
            if m and int(m.group(1)) not in self.done:
                found.append((int(m.group(1)), p))
        # Only the newest: an evaluation must not fall behind the training it watches.
        found = sorted(found)[-1:]
        if final and (self.folder / "model.zip").is_file():
            # The last point is the final model, which a checkpoint of the same step count taken
            # before the last update is not.
            meta = json.loads((self.folder / "metadata.json").read_text())
            steps = int(meta["timesteps_done"])
            found = [f for f in found if f[0] != steps]
            found.append((steps, self.folder / "model.zip"))
            if steps in self.done:
                self.done.discard(steps)
                _drop_curve_rows(self.folder, steps)
        rows = []
        for steps, path in sorted(found):
            time.sleep(0.05)  # a checkpoint appearing now may still be being written
            try:
                row = {"timesteps": float(steps), **evaluate_policy(path, self.cfg)}
            except Exception:
                continue
            self.done.add(steps)
            _append_curve(self.folder, row)
            rows.append(row)
        return rows


def run_trial(trial: Trial, folder: Path, fixed: dict[str, Any], out: Path,
              report: Any) -> str:
    """Train (or resume) one trial in a child process, reporting evaluations through
    ``report(dict)``; returns the trial folder's state afterwards."""
    stop = out / STOP_FILE
    if stop.exists():
        return trial_state(folder)
    state = trial_state(folder)
    if state in (FINISHED, STOPPED):
        for row in read_curve(folder)[-1:]:
            report(row)
        return state
    if state == PENDING and folder.exists():
        shutil.rmtree(folder)  # a start that never reached a checkpoint: begin again
    if state == UNEVALUATED:
        argv = ["evaluate", str(folder), "--episodes",
                str(trial.config.train["eval_episodes"] or 1)]
    elif state == INTERRUPTED:
        argv = ["train", "--no-progress", "--resume", str(folder)]
    else:
        argv = trial.argv(folder, fixed)
    logs = out / "logs"
    logs.mkdir(exist_ok=True)
    log_path = logs / f"{trial.name}.log"
    watcher = _Watcher(folder, trial.config)
    env = {**os.environ, "JSBSIM_MXS_TORCH_THREADS": "1"}
    with log_path.open("a") as log:
        log.write(f"$ jsbsim-mxs {' '.join(argv)}\n")
        log.flush()
        proc = subprocess.Popen([sys.executable, "-m", "jsbsim_mxs.cli", *argv], stdout=log,
                                stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=env,
                                cwd=out, preexec_fn=_die_with_parent)
        while True:
            try:
                code = proc.wait(timeout=_POLL_S)
                break
            except subprocess.TimeoutExpired:
                pass
            if stop.exists():
                proc.send_signal(signal.SIGINT)
                proc.wait()
                return trial_state(folder)
            for row in watcher.new_rows():
                report(row)
    if code != 0:
        tail = log_path.read_text().strip().splitlines()[-1:] or ["(no output)"]
        raise RuntimeError(f"{trial.name}: training exited with {code}: {tail[0]} "
                           f"(log: {log_path})")
    for row in watcher.new_rows(final=True):
        report(row)
    return trial_state(folder)


def _trial_name(sweep: Sweep, config: dict[str, Any]) -> str:
    if "trial" in config:
        return str(config["trial"])
    from ray.tune.search.repeater import TRIAL_INDEX

    keys = list(sweep.space)
    values = {k: config[f"p{i}"] for i, k in enumerate(keys)}
    return make_trial(sweep, sweep.bases[0], values, sweep.seeds[config[TRIAL_INDEX]]).name


def _trainable(config: dict[str, Any], sweep: Sweep, out: Path,
               planned: dict[str, Trial]) -> None:
    from ray import tune

    name = _trial_name(sweep, config)
    if name in planned:
        trial = planned[name]
    else:  # an Optuna suggestion
        from ray.tune.search.repeater import TRIAL_INDEX

        values = {k: config[f"p{i}"] for i, k in enumerate(sweep.space)}
        trial = make_trial(sweep, sweep.bases[0], values, sweep.seeds[config[TRIAL_INDEX]])
    planned_steps = float(trial.config.train["timesteps"])

    def report(row: dict[str, float]) -> None:
        tune.report({**row, "planned_timesteps": planned_steps, "trial_name": trial.name})

    run_trial(trial, trials_folder(out) / trial.name, sweep.fixed, out, report)


# --- the driver -----------------------------------------------------------------------------


class _Progress:
    """One line per change: trials done / running / pending / failed and the best so far."""

    def __init__(self, total: int, done: int, metric: str, mode: str) -> None:
        self.total, self.done, self.metric, self.mode = total, done, metric, mode
        self.running: set[str] = set()
        self.failed: set[str] = set()
        self.best: tuple[float, str] | None = None
        self.t0, self.last = time.monotonic(), ""  # no stream kept: Tune pickles callbacks

    def consider(self, name: str, value: float) -> None:
        better = self.best is None or (value > self.best[0] if self.mode == "max"
                                       else value < self.best[0])
        if better:
            self.best = (value, name)

    def show(self) -> None:
        pending = self.total - self.done - len(self.running) - len(self.failed)
        best = "" if self.best is None else \
            f"; best {self.metric} {self.best[0]:.3f} ({self.best[1]})"
        failed = f", {len(self.failed)} failed" if self.failed else ""
        line = (f"trials: {self.done} done, {len(self.running)} running, {max(pending, 0)} "
                f"pending{failed}{best}")
        if line != self.last:
            minutes = (time.monotonic() - self.t0) / 60
            print(f"[{minutes:6.1f} min] {line}", flush=True)
            self.last = line


def _callback(progress: _Progress, out: Path, sweep: Sweep):
    from ray.tune import Callback

    class Reporter(Callback):
        def on_trial_start(self, iteration, trials, trial, **info):
            progress.running.add(_trial_name(sweep, trial.config))
            progress.show()

        def on_trial_result(self, iteration, trials, trial, result, **info):
            if sweep.metric in result:
                progress.consider(str(result["trial_name"]), float(result[sweep.metric]))
                progress.show()

        def on_trial_complete(self, iteration, trials, trial, **info):
            name = _trial_name(sweep, trial.config)
            progress.running.discard(name)
            folder = trials_folder(out) / name
            last = trial.last_result or {}
            stopping = (out / STOP_FILE).exists()
            if not stopping and not last.get("done", True) and folder.is_dir():
                # The scheduler stopped it: keep it as it is, never to be run again.
                record = {"by": "asha", "timesteps": last.get("timesteps"),
                          sweep.metric: last.get(sweep.metric)}
                _write_json(folder / EARLY_STOPPED_FILE, record)
            if not stopping:
                progress.done += 1
            progress.show()

        def on_trial_error(self, iteration, trials, trial, **info):
            name = _trial_name(sweep, trial.config)
            progress.running.discard(name)
            progress.failed.add(name)
            progress.show()

    return Reporter()


def _write_json(path: Path, data: dict[str, Any]) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(json.dumps(data, indent=2, sort_keys=True) + "\n")
    os.replace(tmp, path)


def _tune_space(sweep: Sweep) -> dict[str, Any]:
    from ray import tune

    out = {}
    for i, dist in enumerate(sweep.space.values()):
        lo_hi = dist.args
        out[f"p{i}"] = {
            "choice": lambda a: tune.choice(list(a)),
            "uniform": lambda a: tune.uniform(*a),
            "loguniform": lambda a: tune.loguniform(*a),
            "randint": lambda a: tune.randint(a[0], a[1] + 1),  # Tune's high is exclusive
        }[dist.kind](lo_hi)
    return out


def _final_metric(folder: Path, metric: str) -> float | None:
    rows = read_curve(folder)
    return rows[-1][metric] if rows else None


def _known_configurations(sweep: Sweep, out: Path) -> dict[str, list[Trial]]:
    """Configurations an Optuna sweep already tried, read back from its trial folders."""
    from .train import RunError, load_run_config

    groups: dict[str, list[Trial]] = {}
    base = sweep.bases[0]
    folder = trials_folder(out)
    for path in sorted(folder.glob(f"{base.label}-*-s*")) if folder.is_dir() else []:
        try:
            cfg = load_run_config(path)
        except RunError:
            continue
        values = trial_values(cfg, list(sweep.space))
        probe = make_trial(sweep, base, values, sweep.seeds[0])
        if path.name.split("-")[-2] != probe.config_id:
            continue  # made by another version of this sweep file
        groups[probe.config_id] = [make_trial(sweep, base, values, s) for s in sweep.seeds]
    return groups


def _fit(sweep: Sweep, out: Path, progress: _Progress, *, names: list[str] | None,
         planned: dict[str, Trial], optuna: dict[str, Any] | None) -> None:
    from ray import tune

    trainable = tune.with_resources(
        tune.with_parameters(_trainable, sweep=sweep, out=out, planned=planned),
        {"cpu": sweep.cpus_per_trial})
    scheduler, search_alg = None, None
    if sweep.early_stopping and optuna is None:
        from ray.tune.schedulers import ASHAScheduler

        scheduler = ASHAScheduler(
            time_attr="timesteps",
            max_t=max(int(t.config.train["timesteps"]) for t in planned.values()),
            grace_period=sweep.early_stopping["grace_steps"],
            reduction_factor=sweep.early_stopping["reduction_factor"])
    if optuna is not None:
        from ray.tune.search.optuna import OptunaSearch
        from ray.tune.search.repeater import Repeater

        search_alg = Repeater(OptunaSearch(
            metric=sweep.metric, mode=sweep.mode, seed=sweep.search_seed,
            points_to_evaluate=optuna["points"] or None,
            evaluated_rewards=optuna["rewards"] or None), repeat=len(sweep.seeds))
        param_space = _tune_space(sweep)
        samples = optuna["samples"]
    else:
        param_space = {"trial": tune.grid_search(names)}
        samples = 1

    def trial_name(t: Any) -> str:
        return _trial_name(sweep, t.config)

    tuner = tune.Tuner(
        trainable, param_space=param_space,
        tune_config=tune.TuneConfig(
            metric=sweep.metric, mode=sweep.mode, num_samples=samples, scheduler=scheduler,
            search_alg=search_alg, reuse_actors=False, trial_name_creator=trial_name,
            trial_dirname_creator=trial_name),
        run_config=tune.RunConfig(
            name=time.strftime("tune-%Y%m%d-%H%M%S"), storage_path=str(out / "_ray"),
            verbose=0, callbacks=[_callback(progress, out, sweep)],
            failure_config=tune.FailureConfig(max_failures=0)))
    tuner.fit()


def run_sweep(sweep: Sweep, out: Path, *, cpus: int | None = None,
              address: str | None = None) -> int:
    """Run (or continue) ``sweep`` into ``out``; returns the exit code (0, 1 if a trial failed,
    130 after Ctrl-C)."""
    from .sweep_report import write_report

    if not ray_available():
        raise SweepError(RAY_HINT)
    out = out.resolve()
    trials_folder(out).mkdir(parents=True, exist_ok=True)
    (out / STOP_FILE).unlink(missing_ok=True)
    (out / "sweep.toml").write_text(sweep.text)  # the file this folder was made from

    optuna = sweep.method == "optuna"
    known: dict[str, list[Trial]] = {}
    if optuna:
        known = _known_configurations(sweep, out)
        planned = {t.name: t for group in known.values() for t in group}
        total = sweep.planned_trials()
    else:
        planned = {t.name: t for t in sweep.trials()}
        total = len(planned)
    states = {name: trial_state(trials_folder(out) / name) for name in planned}
    done = sum(s in (FINISHED, STOPPED) for s in states.values())
    todo = [n for n, s in states.items() if s not in (FINISHED, STOPPED)]
    resumed = sum(states[n] == INTERRUPTED for n in todo)
    remaining_configs = sweep.samples - len(known) if optuna else 0
    print(f"sweep {sweep.name}: {total} trials; {done} done, {resumed} to resume, "
          f"{total - done - resumed} to start; folder {out}", flush=True)
    if not todo and remaining_configs <= 0:
        write_report(sweep, out)
        print(f"nothing to do; wrote {out / 'summary.md'}")
        return 0

    import ray

    progress = _Progress(total, done, sweep.metric, sweep.mode)
    for name in planned:
        value = _final_metric(trials_folder(out) / name, sweep.metric)
        if value is not None and states[name] in (FINISHED, STOPPED):
            progress.consider(name, value)
    interrupted = False

    def on_sigint(signum: int, frame: Any) -> None:
        nonlocal interrupted
        interrupted = True
        (out / STOP_FILE).touch()
        print("stopping: every running trial saves a checkpoint (Ctrl-C again to stop at "
              "once)", file=sys.stderr, flush=True)
        signal.signal(signal.SIGINT, signal.default_int_handler)

    previous = signal.signal(signal.SIGINT, on_sigint)
    started_here = not ray.is_initialized()
    try:
        if started_here:
            start_ray(cpus=cpus, address=address)
        if todo and not interrupted:
            _fit(sweep, out, progress, names=todo, planned=planned, optuna=None)
        if optuna and not interrupted:
            known = _known_configurations(sweep, out)
            left = sweep.samples - len(known)
            if left > 0:
                points, rewards = [], []
                for group in known.values():
                    finals = [_final_metric(trials_folder(out) / t.name, sweep.metric)
                              for t in group]
                    if all(v is not None for v in finals):
                        points.append({f"p{i}": group[0].values[k]
                                       for i, k in enumerate(sweep.space)})
                        rewards.append(statistics.fmean(finals))  # type: ignore[arg-type]
                _fit(sweep, out, progress, names=None, planned=planned,
                     optuna={"points": points, "rewards": rewards,
                             "samples": left * len(sweep.seeds)})
    finally:
        signal.signal(signal.SIGINT, previous)
        if started_here and ray.is_initialized():
            ray.shutdown()
        (out / STOP_FILE).unlink(missing_ok=True)
    write_report(sweep, out)
    print(f"wrote {out / 'trials.csv'}, {out / 'summary.md'} and {out / 'figures'}")
    if interrupted:
        print("interrupted: the running trials saved checkpoints; run the same command again "
              "to continue", file=sys.stderr)
        return 130
    if progress.failed:
        print(f"{len(progress.failed)} trial(s) failed; their logs are in {out / 'logs'}",
              file=sys.stderr)
        return 1
    return 0


def start_ray(*, cpus: int | None = None, address: str | None = None) -> float:
    """Start Ray here on ``cpus`` CPUs, or join the cluster at ``address``; returns the seconds
    it took."""
    import logging

    import ray

    logging.getLogger("ray").setLevel(logging.WARNING)
    os.environ["TUNE_DISABLE_SIGINT_HANDLER"] = "1"  # ours lets every trial checkpoint first
    t0 = time.perf_counter()
    if address:
        ray.init(address=address, log_to_driver=False)
    else:
        ray.init(num_cpus=cpus or os.cpu_count(), include_dashboard=False, log_to_driver=False)
    took = time.perf_counter() - t0
    where = f"joined the cluster at {address}" if address else "started Ray here"
    print(f"{where} in {took:.1f} s: {ray.cluster_resources().get('CPU', 0):g} CPUs", flush=True)
    return took
