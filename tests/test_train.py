"""Training, evaluation and linking through the real CLI, on a few thousand steps."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from jsbsim_mxs.cli import main
from jsbsim_mxs.flight import trajectory


@pytest.fixture(scope="module")
def climb_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("runs") / "E"
    # Rollouts of 512 steps, so checkpoints fall at 1024 and 2048.
    code = main(["train", "--preset", "E", "--steps", "2048", "--seed", "1",
                 "--checkpoint-every", "1024", "--set", "ppo.n_steps=512", "--out", str(out),
                 "--no-progress"])
    assert code == 0
    return out


def test_train_writes_a_complete_run_folder(climb_run: Path) -> None:
    for name in ("model.zip", "config.toml", "metadata.json", "eval/output.csv",
                 "eval/summary.json", "eval/side.png", "eval/traces.png"):
        assert (climb_run / name).is_file(), name
    assert sorted(p.name for p in (climb_run / "checkpoints").iterdir()) == [
        "ckpt_1024_steps.zip", "ckpt_2048_steps.zip"]
    assert any((climb_run / "tb").rglob("events.out.tfevents.*"))
    meta = json.loads((climb_run / "metadata.json").read_text())
    assert meta["seed"] == 1 and meta["timesteps_done"] == 2048 and meta["status"] == "finished"
    for key in ("jsbsim", "gymnasium", "stable-baselines3", "torch", "numpy"):
        assert meta["versions"][key]
    assert len(meta["fits_sha256"]) == 64 and meta["steps_per_s"] > 0
    assert "git_commit" in meta and "git_dirty" in meta
    config = (climb_run / "config.toml").read_text()
    assert 'manoeuvre = "climb"' in config and "timesteps = 2048" in config


def test_evaluation_output_and_summary_agree(climb_run: Path) -> None:
    summary = json.loads((climb_run / "eval" / "summary.json").read_text())
    first = summary["manoeuvres"]["climb"]["first_episode"]
    traj = trajectory.read_csv(climb_run / "eval" / "output.csv")
    assert len(traj["time"]) == first["steps"]
    assert first["end_reason"] in ("x_lim", "u_below_7", "max_steps", "diverged")
    assert traj["reward"][-1] == pytest.approx(first["terminal_reward"])
    if first["end_reason"] == "x_lim":  # climb pays -z + 10 (w_theta 0)
        assert first["terminal_reward"] == pytest.approx(-traj["z"][-1] + 10.0)
    assert math.isclose(traj["time"][0], 0.01)


def test_evaluate_is_deterministic(climb_run: Path) -> None:
    before = (climb_run / "eval" / "output.csv").read_bytes()
    assert main(["evaluate", str(climb_run)]) == 0
    assert (climb_run / "eval" / "output.csv").read_bytes() == before


def test_resume_continues_to_the_planned_total(climb_run: Path, tmp_path: Path) -> None:
    import shutil

    run = tmp_path / "E"
    shutil.copytree(climb_run, run)
    # As an interruption right after the checkpoint at 1024 steps leaves it.
    (run / "checkpoints" / "ckpt_2048_steps.zip").unlink()
    (run / "model.zip").unlink()
    meta = json.loads((run / "metadata.json").read_text())
    meta.update(status="interrupted", timesteps_done=1024)
    (run / "metadata.json").write_text(json.dumps(meta))
    assert main(["train", "--resume", str(run), "--no-progress", "--no-eval"]) == 0
    meta = json.loads((run / "metadata.json").read_text())
    assert meta["timesteps_done"] == 2048 and meta["status"] == "finished"
    assert meta["sessions"][-1]["resumed_from"] == "ckpt_1024_steps.zip"
    assert len(meta["sessions"]) == 2
    assert (run / "model.zip").is_file()


def test_plot_redraws_evaluates_own_figures(climb_run: Path) -> None:
    eval_dir = climb_run / "eval"
    before = {p.name: p.read_bytes() for p in eval_dir.iterdir()}
    for name in ("side.png", "traces.png"):
        (eval_dir / name).unlink()
    assert main(["plot", str(climb_run)]) == 0
    after = {p.name: p.read_bytes() for p in eval_dir.iterdir()}
    assert sorted(after) == sorted(before)  # no new names beside evaluate's
    assert after["side.png"] == before["side.png"]  # redrawn, byte for byte
    assert after["traces.png"] == before["traces.png"]


def test_missing_and_corrupt_model_are_one_line_errors(climb_run: Path, tmp_path: Path,
                                                       capsys: pytest.CaptureFixture) -> None:
    import shutil

    run = tmp_path / "broken"
    shutil.copytree(climb_run, run)
    (run / "model.zip").write_bytes(b"not a zip")
    assert main(["evaluate", str(run)]) == 2
    err = capsys.readouterr().err
    assert "model.zip" in err and "Traceback" not in err and err.count("\n") == 1
    (run / "model.zip").unlink()
    assert main(["evaluate", str(run)]) == 2
    assert "model.zip" in capsys.readouterr().err


def test_incompatible_config_is_reported(climb_run: Path, tmp_path: Path,
                                         capsys: pytest.CaptureFixture) -> None:
    import shutil

    run = tmp_path / "mixed"
    shutil.copytree(climb_run, run)
    cfg = (run / "config.toml").read_text().replace("reduced_observation = true",
                                                    "reduced_observation = false")
    (run / "config.toml").write_text(cfg)
    assert main(["evaluate", str(run)]) == 2
    err = capsys.readouterr().err
    assert "config.toml" in err and "do not belong together" in err


def test_bad_waypoint_file_is_a_one_line_error(tmp_path: Path,
                                               capsys: pytest.CaptureFixture) -> None:
    bad = tmp_path / "wp.csv"
    bad.write_text("x,z\n10,abc\n")
    out = tmp_path / "B"
    assert main(["train", "--preset", "B", "--waypoints", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "wp.csv" in err and "Traceback" not in err
    assert not out.exists()


def test_train_refuses_to_overwrite_a_run(climb_run: Path, capsys: pytest.CaptureFixture) -> None:
    before = (climb_run / "model.zip").read_bytes()
    assert main(["train", "--preset", "E", "--out", str(climb_run)]) == 2
    assert "already holds a run" in capsys.readouterr().err
    assert (climb_run / "model.zip").read_bytes() == before


def test_link_needs_a_multi_manoeuvre_run(climb_run: Path, capsys: pytest.CaptureFixture) -> None:
    assert main(["link", str(climb_run), "--sequence", "descent,hover"]) == 2
    assert "multi-manoeuvre" in capsys.readouterr().err


def test_link_flies_descent_then_hover(tmp_path: Path) -> None:
    out = tmp_path / "G"
    assert main(["train", "--preset", "G", "--steps", "2048", "--out", str(out),
                 "--no-progress", "--no-eval"]) == 0
    assert main(["link", str(out), "--sequence", "descent,hover"]) == 0
    traj = trajectory.read_csv(out / "eval" / "link_descent_hover.csv")
    seg = traj["segment"]
    assert set(seg) == {0, 1} and list(traj["manoeuvre"][:1]) == ["descent"]
    switch = int((seg == 1).argmax())
    # The second manoeuvre starts where the first ended: no jump in position or time.
    assert abs(traj["x"][switch] - traj["x"][switch - 1]) < 0.5
    assert abs(traj["time"][switch] - traj["time"][switch - 1] - 0.01) < 1e-9


def test_link_flies_the_best_model_with_best(tmp_path: Path,
                                             capsys: pytest.CaptureFixture) -> None:
    import json
    import shutil

    out = tmp_path / "G"
    assert main(["train", "--preset", "G", "--steps", "2048", "--out", str(out),
                 "--no-progress", "--set", "ppo.n_steps=512", "--set", "train.eval_every=1024",
                 "--set", "train.eval_during_episodes=1"]) == 0
    assert main(["link", str(out), "--best"]) == 0
    result = json.loads((out / "eval_best" / "link_descent_hover.json").read_text())
    assert result["model"] == "best_model.zip"
    assert not (out / "eval" / "link_descent_hover.csv").exists()
    # the same flight as that model flown as a run's model.zip
    twin = tmp_path / "twin"
    shutil.copytree(out, twin, ignore=shutil.ignore_patterns("eval_best"))
    shutil.copy(twin / "best_model.zip", twin / "model.zip")
    assert main(["link", str(twin)]) == 0
    assert (twin / "eval" / "link_descent_hover.csv").read_bytes() == \
        (out / "eval_best" / "link_descent_hover.csv").read_bytes()
    (out / "best_model.zip").unlink()
    capsys.readouterr()
    assert main(["link", str(out), "--best"]) == 2
    err = capsys.readouterr().err
    assert "best_model.zip" in err and "Traceback" not in err


def test_init_from_starts_with_the_source_policy(climb_run: Path, tmp_path: Path,
                                                 capsys: pytest.CaptureFixture) -> None:
    import hashlib

    import numpy as np

    from jsbsim_mxs.training import runs, warmstart
    from jsbsim_mxs.training.algorithms import build_model
    from jsbsim_mxs.training.config import load_preset
    from jsbsim_mxs.training.train import make_vec_env, normalized_env

    # The new model, built as `train` builds it, flies the source's weights exactly.
    cfg = load_preset("E").with_overrides({"train.init_from": str(climb_run / "model.zip"),
                                           "ppo.n_steps": 512})
    source = warmstart.check(cfg)
    assert source["sha256"] == hashlib.sha256((climb_run / "model.zip").read_bytes()).hexdigest()
    venv = normalized_env(cfg, make_vec_env(cfg, 3))
    model = build_model(cfg.algo, venv, cfg.algo_kwargs(), seed=3, tensorboard_log=None)
    theirs = runs.load_model(climb_run).policy.state_dict()
    assert any(not np.array_equal(v.numpy(), theirs[k].numpy())
               for k, v in model.policy.state_dict().items())  # a fresh model differs ...
    warmstart.apply(model, venv, source)
    assert all(np.array_equal(v.numpy(), theirs[k].numpy())
               for k, v in model.policy.state_dict().items())  # ... until it starts from it
    # Through the CLI: trains, records the source; a run folder names its model.zip.
    out = tmp_path / "fine"
    assert main(["train", "--preset", "E", "--steps", "512", "--set", "ppo.n_steps=512",
                 "--set", f"train.init_from={climb_run}", "--out", str(out), "--no-progress",
                 "--no-eval"]) == 0
    meta = json.loads((out / "metadata.json").read_text())
    assert meta["init_from"] == source and 'init_from = "' in (out / "config.toml").read_text()
    capsys.readouterr()
    # Another network, or no such file: one line naming what differs, nothing written.
    for setting, words in ((["--width", "32"], "policy"),
                           (["--set", f"train.init_from={tmp_path / 'nope'}"], "no such model")):
        bad = tmp_path / f"bad{len(words)}"
        args = ["train", "--preset", "E", "--steps", "512", "--set",
                f"train.init_from={climb_run}", *setting, "--out", str(bad), "--no-progress"]
        assert main(args) == 2
        err = capsys.readouterr().err
        assert words in err and "Traceback" not in err and err.count("\n") == 1, err
        assert not bad.exists()
