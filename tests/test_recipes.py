"""Recipes: the presets that learn in most seeds keep the published rewards and at most twice the
published budget, and `jsbsim-mxs results recipe-table` judges every run in the published
conditions."""

from __future__ import annotations

from pathlib import Path

import pytest

from jsbsim_mxs.cli import main
from jsbsim_mxs.envs.episodes import evaluate_policy
from jsbsim_mxs.training import runs
from jsbsim_mxs.training.config import MANOEUVRE_KEYS, RECIPES, load_preset

ROOT = Path(__file__).resolve().parent.parent
TABLE = ["results", "recipe-table"]
SCAN = ["results", "scan-checkpoints"]
HISTORY = ["results", "eval-history"]


@pytest.mark.parametrize(("published", "recipe"), sorted(RECIPES.items()))
def test_a_recipe_keeps_the_task_and_at_most_twice_the_budget(published: str,
                                                              recipe: tuple[str, str]) -> None:
    pub, rec = load_preset(published), load_preset(recipe[0])
    assert recipe[1] in (runs.MODEL, runs.BEST_MODEL)
    if recipe[1] == runs.BEST_MODEL:  # there must be evaluations to keep the best of
        assert rec.train["eval_every"] > 0
    # The reward is the task: the manoeuvres, their parameters and the observation stay.
    for key in ("manoeuvre", "manoeuvres", "reduced_observation", "max_steps", *MANOEUVRE_KEYS):
        assert rec.env.get(key) == pub.env.get(key), key
    assert rec.train["timesteps"] <= 2 * pub.train["timesteps"]
    assert rec.to_toml() != pub.to_toml()


def test_the_recipe_sweeps_keep_the_task_and_at_most_twice_the_budget() -> None:
    from jsbsim_mxs.tune.sweep import load_sweep

    files = sorted((ROOT / "jsbsim_mxs" / "sweeps" / "recipes").glob("*.toml"))
    assert files
    for f in files:
        for trial in load_sweep(f).trials():
            pub = load_preset(trial.base.label.split("-")[0])
            for key in ("manoeuvre", "manoeuvres", "reduced_observation", "max_steps",
                        *MANOEUVRE_KEYS):
                assert trial.config.env.get(key) == pub.env.get(key), (f.name, key)
            assert trial.config.train["timesteps"] <= 2 * pub.train["timesteps"], f.name


@pytest.mark.parametrize("published", sorted(RECIPES))
def test_a_recipe_preset_is_what_a_recipe_sweep_trained(published: str) -> None:
    """The tables in RESULTS.md are a sweep's trials: the preset must train exactly those."""
    from jsbsim_mxs.tune.sweep import load_sweep

    preset = load_preset(RECIPES[published][0])
    found = []
    for f in sorted((ROOT / "jsbsim_mxs" / "sweeps" / "recipes").glob("*.toml")):
        for trial in load_sweep(f).trials():
            cfg = preset.with_overrides({"train.seed": trial.seed})
            if all(getattr(cfg, t) == getattr(trial.config, t)
                   for t in ("env", "policy", "ppo", "train", "normalize")):
                found.append((f.name, trial.seed))
    assert found, f"no sweep file in sweeps/recipes trains {RECIPES[published][0]}"


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    root = tmp_path_factory.mktemp("recipes")
    out = []
    for preset in ("E", "E-wind"):
        run = root / preset
        assert main(["train", "--preset", preset, "--seed", "1", "--out", str(run),
                     "--no-progress", "--set", "train.timesteps=4096", "--set",
                     "train.eval_every=2048", "--set", "train.eval_during_episodes=1"]) == 0
        out.append(run)
    return out[0], out[1]


def _flight(run: Path, model: str = runs.MODEL, **env: object) -> dict:
    cfg = runs.load_config(run)
    if env:
        cfg = cfg.with_overrides({f"env.{k}": v for k, v in env.items()})
    return evaluate_policy(runs.load_model(run, model), cfg.make_env(), episodes=1,
                           seed=0)["climb"]


def _terminal(run: Path, **env: object) -> float:
    return _flight(run, **env)["terminal_reward_mean"]


def _terminal_of(run: Path, model: str) -> float:
    return _flight(run, model)["terminal_reward_mean"]


def test_the_table_flies_every_run_in_the_published_conditions(
        two_runs: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    nominal, randomised = two_runs
    results = tmp_path / "RESULTS.md"
    results.write_text("# R\n<!-- recipe:E begin (jsbsim-mxs results recipe-table) -->\nold\n"
                       "<!-- recipe:E end -->\ntail\n")
    before = {p: p.stat().st_mtime_ns for p in randomised.rglob("*") if p.is_file()}
    capsys.readouterr()
    assert main([*TABLE, "--name", "E", "--published", str(nominal), "--recipe",
                         str(randomised), "--figures", str(tmp_path / "fig"), "--results",
                         str(results)]) == 0
    md = capsys.readouterr().out
    rows = {line.split(" | ")[1]: line for line in md.splitlines() if line.startswith("| climb")}
    assert set(rows) == {"published", "recipe", "recipe, best evaluated"}
    # The randomised run is judged in still air from the published start, not in its own
    # randomised wind; the nominal run exactly as `evaluate` flies it.
    still = _flight(randomised, wind={}, wind_randomisation={}, airspeed_noise=0.0,
                    alpha_noise=0.0)
    own = _flight(randomised)
    assert (still["steps_mean"], still["episode_reward_mean"]) != (
        own["steps_mean"], own["episode_reward_mean"])
    calm = still["terminal_reward_mean"]
    # a failure says why: what failed in the success test, else how the flight ended
    why = " ✓" if still["success_rate"] == 1.0 else \
        f" ({next(iter(still['missed']), None) or next(iter(still['end_reasons']))})"
    assert f"| 1: {calm:.2f}{why} |" in rows["recipe"]
    best = _flight(randomised, runs.BEST_MODEL, wind={}, wind_randomisation={},
                   airspeed_noise=0.0, alpha_noise=0.0)["terminal_reward_mean"]
    assert f"| 1: {best:.2f}" in rows["recipe, best evaluated"]
    assert f"| 1: {_terminal(nominal):.2f}" in rows["published"]
    assert "| 1 | 4,096 |" in rows["recipe"]
    # Nothing was written into the runs; the curve figure has both evaluations.
    assert {p: p.stat().st_mtime_ns for p in randomised.rglob("*") if p.is_file()} == before
    assert (tmp_path / "fig" / "recipe_E.png").stat().st_size > 10_000
    text = results.read_text()
    assert "old" not in text and text.endswith("tail\n") and rows["recipe"] in text
    # Without published runs, --preset names the conditions: the same recipe rows.
    assert main([*TABLE, "--name", "E", "--preset", "E", "--recipe", str(randomised),
                         "--figures", str(tmp_path / "fig2")]) == 0
    alone = {line.split(" | ")[1]: line for line in capsys.readouterr().out.splitlines()
             if line.startswith("| climb")}
    assert alone == {k: v for k, v in rows.items() if k != "published"}
    # A candidate that is not a recipe is named as such: the same rows under its label.
    assert main([*TABLE, "--name", "E", "--preset", "E", "--recipe", str(randomised),
                         "--label", "tried", "--figures", str(tmp_path / "fig3")]) == 0
    out = capsys.readouterr().out
    tried = {line.split(" | ")[1]: line for line in out.splitlines() if line.startswith("| climb")}
    assert tried == {k.replace("recipe", "tried"): v.replace("| recipe", "| tried")
                     for k, v in alone.items()}
    assert "![Tried E: learning curves]" in out


@pytest.mark.parametrize("case", ["markers", "not a run"])
def test_bad_input_is_one_line_and_changes_nothing(case: str, two_runs: tuple[Path, Path],
                                                   tmp_path: Path,
                                                   capsys: pytest.CaptureFixture) -> None:
    nominal, randomised = two_runs
    results = tmp_path / "RESULTS.md"
    results.write_text("# R\n<!-- recipe:E begin (jsbsim-mxs results recipe-table) -->\nold\n")
    recipe = str(tmp_path / "nowhere") if case == "not a run" else str(randomised)
    needle = "nowhere" if case == "not a run" else "recipe:E end"
    with pytest.raises(SystemExit) as info:
        main([*TABLE, "--name", "E", "--published", str(nominal), "--recipe", recipe,
                      "--figures", str(tmp_path / "fig"), "--results", str(results)])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err, err
    assert results.read_text().endswith("old\n") and not (tmp_path / "fig").exists()


def test_evaluate_best_flies_the_best_model_into_its_own_folder(
        two_runs: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    import json
    import shutil

    run = tmp_path / "E"
    shutil.copytree(two_runs[0], run)
    final = (run / "eval" / "summary.json").read_bytes()
    assert main(["evaluate", str(run), "--best"]) == 0
    summary = json.loads((run / "eval_best" / "summary.json").read_text())
    assert summary["model"] == runs.BEST_MODEL
    assert summary["manoeuvres"]["climb"]["terminal_reward_mean"] == _terminal_of(
        run, runs.BEST_MODEL)
    assert (run / "eval" / "summary.json").read_bytes() == final  # the final's stays
    (run / runs.BEST_MODEL).unlink()
    capsys.readouterr()
    assert main(["evaluate", str(run), "--best"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "best_model.zip" in err and "--no-eval" in err, err


def _run_with_other_best(two_runs: tuple[Path, Path], tmp_path: Path) -> Path:
    """Run E with E-wind's final model as its best_model.zip: the two models surely differ, so a
    command that flies the wrong one is caught."""
    import shutil

    run = tmp_path / "E"
    shutil.copytree(two_runs[0], run)
    shutil.copy(two_runs[1] / runs.MODEL, run / runs.BEST_MODEL)
    assert _terminal_of(run, runs.BEST_MODEL) != _terminal_of(run, runs.MODEL)
    return run


def test_robustness_best_flies_the_best_model_into_its_own_folder(
        two_runs: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    import json

    run = _run_with_other_best(two_runs, tmp_path)
    ladder = tmp_path / "ladder.toml"
    ladder.write_text('[[level]]\nname = "calm"\n')
    args = ["robustness", str(run), "--levels", str(ladder), "--episodes", "1", "--no-progress"]
    assert main(args) == 0
    final = (run / "robustness" / "robustness.json").read_bytes()
    assert main([*args, "--best"]) == 0
    best = json.loads((run / "robustness_best" / "robustness.json").read_text())
    assert best["model"] == runs.BEST_MODEL and json.loads(final)["model"] == runs.MODEL
    calm = best["levels"][0]["manoeuvres"]["climb"]
    assert calm["terminal_reward"]["median"] == _terminal_of(run, runs.BEST_MODEL)
    assert (run / "robustness" / "robustness.json").read_bytes() == final  # the final's stays
    (run / runs.BEST_MODEL).unlink()
    capsys.readouterr()
    assert main([*args, "--best"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "best_model.zip" in err, err


def test_export_best_exports_the_best_model(two_runs: tuple[Path, Path], tmp_path: Path,
                                             capsys: pytest.CaptureFixture) -> None:
    import hashlib
    import json

    import numpy as np

    from jsbsim_mxs.policy import load_policy

    run = _run_with_other_best(two_runs, tmp_path)
    out = tmp_path / "export"
    assert main(["export", str(run), "--best", "--out", str(out), "--format", "npz"]) == 0
    spec = json.loads((out / "policy.json").read_text())
    assert spec["provenance"]["model"] == runs.BEST_MODEL
    assert spec["provenance"]["model_sha256"] == hashlib.sha256(
        (run / runs.BEST_MODEL).read_bytes()).hexdigest()
    env = runs.load_config(run).make_env()
    obs, _ = env.reset(seed=0)
    best = runs.load_model(run, runs.BEST_MODEL).predict(obs, deterministic=True)[0]
    final = runs.load_model(run, runs.MODEL).predict(obs, deterministic=True)[0]
    assert not np.allclose(best, final)
    assert np.allclose(load_policy(out).act(obs[None])[0], best, atol=1e-5)
    (run / runs.BEST_MODEL).unlink()
    capsys.readouterr()
    assert main(["export", str(run), "--best", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "best_model.zip" in err, err
    assert not (tmp_path / "x").exists()


def test_scan_checkpoints_flies_every_checkpoint_as_evaluate_does(
        tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    run = tmp_path / "E"
    assert main(["train", "--preset", "E", "--seed", "2", "--out", str(run), "--no-progress",
                 "--steps", "4096", "--checkpoint-every", "2048", "--no-eval"]) == 0
    capsys.readouterr()
    out_csv = tmp_path / "scan.csv"
    assert main([*SCAN, str(run), "--csv", str(out_csv)]) == 0
    lines = capsys.readouterr().out.splitlines()
    steps = [s for s, _ in runs.list_checkpoints(run)]
    extra = ["best_model"] if (run / runs.BEST_MODEL).is_file() else []
    assert [line.split()[1] for line in lines[:-1]] == [*map(str, steps), "model", *extra]
    assert lines[-1].startswith("E: ") and f"of {len(steps)} checkpoints" in lines[-1]
    import csv

    with out_csv.open() as fh:
        final = next(r for r in csv.DictReader(fh) if r["model"] == "model")
    assert float(final["terminal_reward"]) == _terminal(run)
    with pytest.raises(SystemExit) as exc:
        main([*SCAN, str(run), "--csv", str(out_csv)])  # an existing CSV is not overwritten
    assert exc.value.code == 2 and "already exists" in capsys.readouterr().err


def test_eval_history_counts_each_manoeuvre_and_both_at_once(
        tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    run = tmp_path / "F-x-s0"
    run.mkdir()
    head = ("session,timesteps,manoeuvre,episodes,success_rate,terminal_reward_mean,"
            "terminal_reward_std,episode_reward_mean,steps_mean,end_reasons,best\n")
    rows = [(1, 100, "hover", 0.0, 1.5), (1, 100, "descent", 1.0, 9.0), (1, 100, "all", 0.5, 5.2),
            (1, 200, "hover", 1.0, 80.0), (1, 200, "descent", 0.0, -1000.0),
            (1, 300, "hover", 0.0, 2.0), (1, 300, "descent", 1.0, 7.0),
            # the 300-step evaluation again, after a resume: counted once, as its latest row
            (2, 300, "hover", 1.0, 60.0), (2, 300, "descent", 1.0, 7.5)]
    (run / "evaluations.csv").write_text(head + "".join(
        f"{s},{t},{m},1,{r},{v},0,{v},100,x=1,0\n" for s, t, m, r, v in rows))
    assert main([*HISTORY, str(run)]) == 0
    got = [line.split(" | ") for line in capsys.readouterr().out.splitlines()[2:]]
    assert [g[1:8] for g in got] == [
        ["descent", "3", "2", "100", "300", "9.0", "1"],
        ["hover", "3", "2", "200", "300", "80.0", "1"]]
    assert main([*HISTORY, str(tmp_path / "none")]) == 2
    assert "no evaluations.csv" in capsys.readouterr().err
