"""Time to success from a run's evaluations during training, and `make run`'s standing line."""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import pytest

from jsbsim_mxs.cli import main
from jsbsim_mxs.evaluation import standing, timing
from jsbsim_mxs.training import runs
from jsbsim_mxs.training.config import load_preset

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "RESULTS.md"


@pytest.fixture(scope="module")
def evaluated_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("runs") / "E"
    # Rollouts of 512 steps, an evaluation after each.
    assert main(["train", "--preset", "E", "--steps", "2048", "--eval-every", "512",
                 "--set", "ppo.n_steps=512", "--set", "train.eval_during_episodes=1",
                 "--no-eval", "--no-progress", "--out", str(out)]) == 0
    return out


def _rewrite(run: Path, success_at: int | None, drop_wall: bool = False) -> None:
    rows = runs.read_evaluations(run)
    for row in rows:
        row["success_rate"] = "1.0" if int(row["timesteps"]) == success_at else "0.0"
        if drop_wall:
            row["wall_time_s"] = row["cpu_time_s"] = ""
    with (run / runs.EVALUATIONS).open("w", newline="") as fh:
        writer = csv.DictWriter(fh, runs.EVALUATION_COLUMNS)
        writer.writeheader()
        writer.writerows(rows)


def test_evaluations_carry_the_wall_time(evaluated_run: Path) -> None:
    rows = runs.read_evaluations(evaluated_run)
    assert [int(r["timesteps"]) for r in rows] == [512, 1024, 1536, 2048]
    walls = [float(r["wall_time_s"]) for r in rows]
    cpus = [float(r["cpu_time_s"]) for r in rows]
    meta = json.loads((evaluated_run / "metadata.json").read_text())
    assert 0 < walls[0] < walls[1] < walls[2] < walls[3] <= meta["wall_time_s"] + 0.01
    assert 0 < cpus[0] < cpus[1] < cpus[2] < cpus[3] <= meta["sessions"][0]["cpu_time_s"] + 0.01


def test_first_passing_evaluation(evaluated_run: Path, tmp_path: Path, capsys) -> None:
    import shutil

    run = tmp_path / "E"
    shutil.copytree(evaluated_run, run)
    wall = {int(r["timesteps"]): float(r["wall_time_s"]) for r in runs.read_evaluations(run)}
    _rewrite(run, 1024)
    got = timing.time_to_success(run)
    assert got["steps"] == 1024 and got["wall_time_s"] == wall[1024] and got["cpu_time_s"] > 0
    assert not got["estimated"] and got["evaluations_before"] == 1
    _rewrite(run, 1536, drop_wall=True)  # a run from before the column: interpolated
    got = timing.time_to_success(run)
    meta = json.loads((run / "metadata.json").read_text())
    assert got["estimated"] and got["cpu_time_s"] is None
    assert got["wall_time_s"] == pytest.approx(
        meta["wall_time_s"] * 1536 / 2048)
    _rewrite(run, None)
    assert timing.time_to_success(run)["steps"] is None
    assert timing.main([str(run), str(evaluated_run)]) == 0
    assert "median of 2 (0 reached)" in capsys.readouterr().out


def test_median_counts_runs_that_never_passed() -> None:
    done = [{"steps": 1, "wall_time_s": t, "cpu_time_s": None} for t in (30.0, 10.0)]
    never = {"steps": None, "wall_time_s": None, "cpu_time_s": None}
    assert timing.median_time([*done, never]) == 30.0
    assert timing.median_time([*done, never, never]) is None
    assert timing.median_time(done) == 20.0
    assert timing.median_time(done, "cpu_time_s") is None  # a run without the column


def test_bad_evaluations_file_is_one_line(evaluated_run: Path, tmp_path: Path, capsys) -> None:
    import shutil

    run = tmp_path / "E"
    shutil.copytree(evaluated_run, run)
    (run / runs.EVALUATIONS).write_text("timesteps,success_rate\nmany,1\n")
    assert timing.main([str(run)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "evaluations.csv" in err


def _fake_run(tmp_path: Path, reward: float, reproducible: bool, seed: int = 0) -> Path:
    run = tmp_path / f"E-{reward}-{reproducible}-{seed}"
    (run / "eval").mkdir(parents=True)
    cfg = load_preset("E").with_overrides({"train.timesteps": 501_760, "train.seed": seed})
    (run / "config.toml").write_text(cfg.to_toml())
    (run / "metadata.json").write_text(json.dumps(
        {"status": "finished", "kernels": {"reproducible": reproducible}}))
    (run / "eval" / "summary.json").write_text(json.dumps({"manoeuvres": {"climb": {
        "terminal_reward_mean": reward, "success_rate": float(reward >= 25)}}}))
    return run


def test_standing_line(tmp_path: Path) -> None:
    ref = standing.REPRODUCIBLE_E[0]
    assert "the same number as docs/RESULTS.md" in standing.standing(
        _fake_run(tmp_path, ref, True))
    assert "differs" in standing.standing(_fake_run(tmp_path, ref + 0.001, True))
    line = standing.standing(_fake_run(tmp_path, 26.0, False))
    assert "own kernels" in line and "the published seeds' spread" in line
    assert "outside" in standing.standing(_fake_run(tmp_path, 20.0, True, seed=3))


def test_standing_numbers_are_those_of_results() -> None:
    text = RESULTS.read_text()
    table = text.split("### Run E", 1)[1].split("###", 1)[0]
    for seed, reward in standing.PUBLISHED_E.items():
        assert re.search(rf"^\| {seed} \|[^\n]*\| climb \| {reward:.3f} \|", table, re.M), seed
    for seed, reward in standing.REPRODUCIBLE_E.items():
        assert re.search(rf"run E seed {seed}[^\n]*reproducible kernels[^\n]*\*\*{reward:.3f}\*\*",
                         text), seed


def test_until_success_stops_on_the_model_that_passed(tmp_path: Path, monkeypatch) -> None:
    """--until-success: training ends at the first passing evaluation, on exactly its weights.
    The real evaluation is flown; its result is marked a success from the second one on, as a
    trained agent's would be (a 2k-step climb passes no real test)."""
    from jsbsim_mxs.training import session

    real, calls = session.evaluate_policy, []

    def marked(*args, **kwargs):
        result = real(*args, **kwargs)
        calls.append(1)
        if len(calls) >= 2:
            for r in result.values():
                r["success_rate"] = 1.0
        return result

    monkeypatch.setattr(session, "evaluate_policy", marked)
    out = tmp_path / "E"
    assert main(["train", "--preset", "E", "--steps", "4096", "--eval-every", "512",
                 "--until-success", "--set", "ppo.n_steps=512",
                 "--set", "train.eval_during_episodes=1", "--no-eval", "--no-progress",
                 "--out", str(out)]) == 0
    meta = json.loads((out / "metadata.json").read_text())
    assert meta["status"] == "finished"
    assert meta["timesteps_done"] == meta["stopped_at_success"] == 1024
    assert [int(r["timesteps"]) for r in runs.read_evaluations(out)] == [512, 1024]
    assert timing.time_to_success(out)["steps"] == 1024
    assert "until_success = true" in (out / "config.toml").read_text()
    # The final model is the one evaluated at 1024 steps: the best model saved then.
    import torch
    from stable_baselines3 import PPO

    final, best = PPO.load(out / "model.zip"), PPO.load(out / "best_model.zip")
    for a, b in zip(final.policy.state_dict().values(), best.policy.state_dict().values(),
                    strict=True):
        assert torch.equal(a, b)
    assert (out / "checkpoints" / "ckpt_1024_steps.zip").is_file()


def test_until_success_without_evaluations_is_refused(tmp_path: Path, capsys) -> None:
    out = tmp_path / "E"
    assert main(["train", "--preset", "E", "--until-success", "--eval-every", "0",
                 "--out", str(out)]) != 0
    err = capsys.readouterr().err
    assert "train.until_success" in err and "train.eval_every > 0" in err
    assert "Traceback" not in err and not out.exists()


def test_success_test_asks_every_manoeuvre_and_skips_the_summary() -> None:
    from jsbsim_mxs.envs.episodes import all_succeeded

    hover, descent = {"success_rate": 1.0}, {"success_rate": 0.5}
    assert all_succeeded({"hover": hover, "all": {"success_rate": 0.0}})
    # The summary's mean can be high while one manoeuvre fails.
    assert not all_succeeded({"hover": hover, "descent": descent, "all": {"success_rate": 1.0}})
    assert not all_succeeded({"all": {"success_rate": 1.0}})
    assert all_succeeded({0: {"success_rate": "1.0"}, 1: {"success_rate": "1.0"}})  # csv rows
