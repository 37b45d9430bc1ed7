"""Sweeps: bad files fail before Ray starts; a real sweep on local Ray, re-run, Ctrl-C, resume."""

from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import signal
import threading
import time
from pathlib import Path

import pytest

from jsbsim_mxs.cli import main
from jsbsim_mxs.tune import sweep_run
from jsbsim_mxs.tune.sweep import FINISHED, INTERRUPTED, UNEVALUATED, load_sweep, trial_state

HAVE_RAY = sweep_run.ray_available()
needs_ray = pytest.mark.skipif(not HAVE_RAY, reason="ray[tune] is not installed")

# Two configurations x two seeds, a few thousand steps each; rollouts of 256 steps.
TINY = """
description = "test sweep"
presets = ["E"]
seeds = [0, 1]

[set]
"train.timesteps" = {steps}
"train.checkpoint_every" = {every}
"train.eval_every" = {every}
"ppo.n_steps" = 256
"ppo.batch_size" = 64
"ppo.n_epochs" = 2
"train.eval_during_episodes" = 1

[search]
method = "grid"

[search.space]
"ppo.learning_rate" = [3e-4, 1e-3]
"""


def _write(tmp_path: Path, text: str, name: str = "sweep.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


BAD = {
    "unknown top key": ('presets = ["E"]\nseed = 3\n', "unknown key seed"),
    "unknown preset": ('presets = ["Z"]\n', "unknown preset 'Z'"),
    "unknown config key": ('presets = ["E"]\n[search.space]\n"ppo.lerning_rate" = [1e-3]\n',
                           "unknown key ppo.lerning_rate"),
    "bad config value": ('presets = ["E"]\n[search.space]\n"ppo.n_steps" = [512, 1.5]\n',
                         "ppo.n_steps must be an integer >= 2, got 1.5"),
    "unknown fixed key": ('presets = ["E"]\n[set]\n"train.stepz" = 5\n', "unknown key train.stepz"),
    "bad range": ('presets = ["E"]\n[search]\nmethod = "random"\nsamples = 2\n[search.space]\n'
                  '"ppo.ent_coef" = { uniform = [0.1, 0.01] }\n', "low must be below high"),
    "range out of bounds": ('presets = ["E"]\n[search]\nmethod = "random"\nsamples = 2\n'
                            '[search.space]\n"ppo.gae_lambda" = { uniform = [0.9, 1.5] }\n',
                            "ppo.gae_lambda must be a number in [0, 1], got 1.5"),
    "log range from zero": ('presets = ["E"]\n[search]\nmethod = "random"\nsamples = 2\n'
                            '[search.space]\n"ppo.learning_rate" = { loguniform = [0, 1e-3] }\n',
                            "low must be > 0"),
    "grid with a range": ('presets = ["E"]\n[search.space]\n'
                          '"ppo.ent_coef" = { uniform = [0.0, 0.01] }\n', "a grid takes a list"),
    "unknown distribution": ('presets = ["E"]\n[search]\nmethod = "random"\nsamples = 2\n'
                             '[search.space]\n"ppo.ent_coef" = { normal = [0.0, 0.01] }\n',
                             "unknown distribution 'normal'"),
    "seed searched": ('presets = ["E"]\n[search.space]\n"train.seed" = [1, 2]\n',
                      "train.seed is set by the sweep's seeds"),
    "budget exceeded": ('presets = ["E", "A"]\nseeds = 5\n[search]\nmax_trials = 10\n'
                        '[search.space]\n"ppo.n_epochs" = [5, 10]\n', "over search.max_trials"),
    "optuna on two runs": ('presets = ["E", "A"]\n[search]\nmethod = "optuna"\nsamples = 4\n'
                           '[search.space]\n"ppo.n_epochs" = { randint = [5, 10] }\n',
                           "exactly one preset"),
    "random without samples": ('presets = ["E"]\n[search]\nmethod = "random"\n[search.space]\n'
                               '"ppo.n_epochs" = [5, 10]\n', "search.samples"),
    "grace beyond budget": ('presets = ["E"]\n[early_stopping]\ngrace_steps = 600_000\n'
                            '[search.space]\n"ppo.n_epochs" = [5, 10]\n', "grace_steps"),
    "invalid toml": ('presets = ["E"\n', "invalid TOML"),
    "unknown SB3 keyword": ('presets = ["E"]\n[search.space]\n"ppo.target_kll" = [0.01]\n',
                            "unknown key ppo.target_kll (not a keyword of PPO)"),
    "other trainer's key": ('presets = ["E"]\n[search.space]\n"sac.tau" = [0.01, 0.02]\n',
                            "[sac] holds SAC settings but train.algo is 'PPO'"),
    "unknown trainer": ('presets = ["E"]\n[search.space]\n"train.algo" = ["PPO", "DQN"]\n',
                        "train.algo must be one of 'PPO', 'SAC', 'TD3', got 'DQN'"),
    "bad normalize value": ('presets = ["E"]\n[search.space]\n"normalize.obs" = [true, 1]\n',
                            "normalize.obs must be true or false, got 1"),
    "missing config file": ('configs = ["nowhere.toml"]\n', "cannot read file"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_sweep_file_is_one_line_error_before_ray(case: str, tmp_path: Path,
                                                     monkeypatch: pytest.MonkeyPatch,
                                                     capsys: pytest.CaptureFixture) -> None:
    def no_ray(*args: object, **kwargs: object) -> int:
        raise AssertionError("Ray would have started")

    monkeypatch.setattr(sweep_run, "run_sweep", no_ray)
    text, expected = BAD[case]
    path = _write(tmp_path, text)
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert expected in err, err
    assert str(path) in err and err.count("\n") == 1 and "Traceback" not in err
    assert not out.exists()


def test_without_ray_says_how_to_get_it(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                        capsys: pytest.CaptureFixture) -> None:
    monkeypatch.setattr(sweep_run, "ray_available", lambda: False)
    path = _write(tmp_path, TINY.format(steps=1024, every=512))
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "pip install 'jsbsim-mxs[sweep]'" in err and err.count("\n") == 1
    assert not (tmp_path / "out").exists()


def test_grid_and_random_trials_are_stable(tmp_path: Path) -> None:
    grid = load_sweep(_write(tmp_path, TINY.format(steps=1024, every=512)))
    names = [t.name for t in grid.trials()]
    assert len(names) == 4 and len(set(names)) == 4
    assert names == [t.name for t in load_sweep(grid.path).trials()]
    # The same settings written another way are the same trial.
    text = TINY.format(steps=1024, every=512).replace("3e-4", "0.0003")
    other = _write(tmp_path, text, "other.toml")
    assert [t.name for t in load_sweep(other).trials()] == names
    rnd = _write(tmp_path, 'presets = ["E"]\nseeds = 2\n[search]\nmethod = "random"\n'
                           'samples = 3\nseed = 7\n[search.space]\n'
                           '"ppo.learning_rate" = { loguniform = [1e-4, 1e-3] }\n'
                           '"ppo.n_epochs" = { randint = [5, 20] }\n', "random.toml")
    trials = load_sweep(rnd).trials()
    assert len(trials) == 6 and [t.name for t in trials] == [t.name for t in
                                                            load_sweep(rnd).trials()]
    for t in trials:
        assert 1e-4 <= t.values["ppo.learning_rate"] <= 1e-3
        assert 5 <= t.values["ppo.n_epochs"] <= 20
        assert t.config.ppo["learning_rate"] == t.values["ppo.learning_rate"]


def test_trainer_normalisation_and_envs_are_searchable(tmp_path: Path) -> None:
    sweep = load_sweep(_write(tmp_path, 'presets = ["E"]\n[set]\n"ppo.target_kl" = 0.03\n'
                                        '"policy.log_std_init" = -1.0\n[search.space]\n'
                                        '"ppo.use_sde" = [false, true]\n'
                                        '"normalize.obs" = [false, true]\n'
                                        '"train.n_envs" = [1, 2]\n'))
    trials = sweep.trials()
    assert len({t.config_id for t in trials}) == 8
    for t in trials:
        assert t.config.ppo["target_kl"] == 0.03 and t.config.policy["log_std_init"] == -1.0
        assert t.config.ppo["use_sde"] == t.values["ppo.use_sde"]
        assert t.config.normalized == t.values["normalize.obs"]
        assert t.config.train["n_envs"] == t.values["train.n_envs"]
    algos = load_sweep(_write(tmp_path, 'presets = ["E"]\n[search.space]\n'
                                        '"train.algo" = ["PPO", "SAC", "TD3"]\n', "algo.toml"))
    assert [t.config.algo for t in algos.trials()] == ["PPO", "SAC", "TD3"]


def _mtimes(folder: Path) -> dict[str, float]:
    return {p.name: (p / "model.zip").stat().st_mtime for p in (folder / "trials").iterdir()}


STEPS = 4096  # a few thousand: long enough that Ctrl-C lands while the first trials train


@pytest.fixture(scope="module")
def ray_here():
    """One local Ray for the module's sweeps (each `run_sweep` joins a running Ray rather than
    starting its own): Ray's start-up is most of a tiny sweep's cost."""
    if not HAVE_RAY:
        pytest.skip("ray[tune] is not installed")
    import ray

    sweep_run.start_ray(cpus=2)
    yield
    ray.shutdown()


@pytest.fixture(scope="module")
def swept(ray_here: None, tmp_path_factory: pytest.TempPathFactory
          ) -> tuple[Path, Path, dict[str, str]]:
    """The sweep of two configurations x two seeds, on 2 CPUs: Ctrl-C once two trials train,
    then the same command again, which resumes those and starts the rest. Returns the sweep
    file, its folder and the state after the Ctrl-C of each trial that was training at it (on
    a loaded machine a trial may already have finished before the second one started)."""
    tmp = tmp_path_factory.mktemp("sweep")
    path = _write(tmp, TINY.format(steps=STEPS, every=1024))
    out = tmp / "out"
    at_ctrl_c: list[str] = []

    def ctrl_c_once_two_trials_train() -> None:
        deadline = time.monotonic() + 900  # a loaded machine starts workers slowly
        while time.monotonic() < deadline:
            running = [m.parent.name for m in (out / "trials").glob("*/metadata.json")
                       if '"running"' in m.read_text()]
            if len(running) == 2:
                at_ctrl_c.extend(running)
                break
            time.sleep(0.1)
        os.kill(os.getpid(), signal.SIGINT)  # as Ctrl-C in the terminal: the driver only

    threading.Thread(target=ctrl_c_once_two_trials_train, daemon=True).start()
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        assert main(["sweep", str(path), "--out", str(out), "--cpus", "2"]) == 130
    assert "run the same command again" in err.getvalue()
    states = {t.name: trial_state(t) for t in (out / "trials").iterdir()}
    assert len(at_ctrl_c) == 2 and len(states) < 4, (at_ctrl_c, states)  # some never started
    for name in set(states) - set(at_ctrl_c):  # ended before the Ctrl-C
        assert states[name] == FINISHED, (name, states)
    assert main(["sweep", str(path), "--out", str(out), "--cpus", "2"]) == 0
    return path, out, {name: states[name] for name in at_ctrl_c}


@needs_ray
def test_ctrl_c_checkpoints_the_running_trials(swept: tuple[Path, Path, dict[str, str]]
                                               ) -> None:
    _, out, states = swept
    assert len(states) == 2 and FINISHED not in states.values(), states
    for name, state in states.items():
        # stopped by the sweep, not killed: the metadata says so, and the resume used it
        meta = json.loads((out / "trials" / name / "metadata.json").read_text())
        assert state in (INTERRUPTED, UNEVALUATED), (name, state)
        if state == INTERRUPTED:
            sessions = meta["sessions"]
            assert sessions[0]["status"] == "interrupted", meta
            assert any("ckpt_" in (s.get("resumed_from") or "") for s in sessions[1:]), meta


@needs_ray
def test_sweep_writes_run_folders_and_results(swept: tuple[Path, Path, dict[str, str]]
                                              ) -> None:
    _, out, _ = swept
    trials = sorted((out / "trials").iterdir())
    assert len(trials) == 4
    for t in trials:
        assert trial_state(t) == FINISHED
        meta = json.loads((t / "metadata.json").read_text())
        assert meta["timesteps_done"] == STEPS
    rows = list(csv.DictReader((out / "trials.csv").open()))
    assert len(rows) == 4
    assert sorted({r["ppo.learning_rate"] for r in rows}) == ["0.0003", "0.001"]
    assert sorted(r["seed"] for r in rows) == ["0", "0", "1", "1"]
    for r in rows:
        assert r["state"] == "finished" and r["end_reason"] and float(r["steps_per_s"]) > 0
        assert r["success"] in ("0.0", "1.0")
    summary = (out / "summary.md").read_text()
    assert summary.count("| E |") == 2 and "ppo.learning_rate = 0.001" in summary
    for fig in ("learning_curves.png", "final_rewards.png"):
        assert (out / "figures" / fig).stat().st_size > 5_000


@needs_ray
def test_rerun_keeps_finished_trials_and_report_is_regenerable(
        swept: tuple[Path, Path, dict[str, str]], capsys: pytest.CaptureFixture) -> None:
    path, out, _ = swept
    before = _mtimes(out)
    files = {n: (out / n).read_bytes() for n in ("trials.csv", "summary.md",
                                                 "figures/learning_curves.png",
                                                 "figures/final_rewards.png")}
    capsys.readouterr()
    assert main(["sweep", str(path), "--out", str(out)]) == 0
    assert "nothing to do" in capsys.readouterr().out
    assert _mtimes(out) == before
    assert main(["sweep", str(path), "--out", str(out), "--report"]) == 0
    assert {n: (out / n).read_bytes() for n in files} == files


def test_shipped_recipe_sweeps_keep_the_task_and_the_budget() -> None:
    from jsbsim_mxs.training.config import load_preset

    files = sorted((Path(__file__).parents[1] / "jsbsim_mxs" / "sweeps").glob("*.toml"))
    assert [f.stem for f in files] == list("ABCDEFG")
    for f in files:
        sweep = load_sweep(f)
        published = load_preset(f.stem)
        assert sweep.seeds == (0, 1, 2, 3, 4) and [b.label for b in sweep.bases] == [f.stem]
        for trial in sweep.trials():
            assert trial.config.env == published.env  # the rewards are the task
            assert trial.config.train["timesteps"] <= 2 * published.train["timesteps"]


def test_learning_curves_leave_out_a_run_that_has_not_evaluated(tmp_path: Path) -> None:
    """A sweep over F and G stopped before G's first evaluation draws F's panel alone, with no
    warning (an empty G panel once asked matplotlib for a legend of nothing)."""
    import warnings

    import matplotlib.image

    from jsbsim_mxs.tune.sweep_report import Group, TrialResult, plot_curves

    sweep = load_sweep(_write(tmp_path, 'presets = ["F", "G"]\nseeds = 2\n'))
    curve = [{"timesteps": 25_000 * i, "terminal_reward": float(i), "success": 0.5}
             for i in (1, 2, 3)]
    gs = [Group("F", "c1", {}, [TrialResult(f"F-c1-s{s}", "F", "c1", s, {}, FINISHED,
                                            curve=curve) for s in (0, 1)]),
          Group("G", "c2", {}, [TrialResult("G-c2-s0", "G", "c2", 0, {}, INTERRUPTED)])]
    path = tmp_path / "curves.png"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert plot_curves(sweep, gs, path)
    one_panel = matplotlib.image.imread(path).shape[0]
    assert plot_curves(sweep, [gs[0], Group("G", "c2", {}, gs[0].trials)], path)
    assert matplotlib.image.imread(path).shape[0] > 1.8 * one_panel  # two panels when both have
    assert not plot_curves(sweep, gs[1:], path)  # nothing evaluated: no figure
