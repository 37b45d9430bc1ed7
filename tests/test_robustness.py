"""`jsbsim-mxs robustness` through the real CLI on a tiny two-manoeuvre run (preset G)."""

from __future__ import annotations

import csv
import io
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from jsbsim_mxs.cli import main
from jsbsim_mxs.evaluation import robustness
from jsbsim_mxs.training.train import load_run_config

LADDER = """
[[level]]
name = "calm"

[[level]]
name = "start noise"
start_noise = { airspeed_noise = 1.0, alpha_noise = 0.2 }

[[level]]
name = "turbulence and gust"
wind = { turbulence = { severity = "moderate" }, gust = { down = -2.0, start = 0.5 } }
"""
EPISODES, SEED = 3, 5
TABLE = ["results", "robustness-table"]  # jsbsim-mxs results robustness-table


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("runs") / "G"
    # G trains with start noise of its own and here with random wind too: every level must
    # replace both.
    assert main(["train", "--preset", "G", "--steps", "512", "--seed", "2", "--set",
                 "ppo.n_steps=512", "--set", "env.wind_randomisation={steady={north=[-3, 3]}}",
                 "--out", str(out), "--no-progress", "--no-eval"]) == 0
    assert "wind_randomisation" in load_run_config(out).env_kwargs()
    return out


@pytest.fixture(scope="module")
def ladder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("ladder") / "ladder.toml"
    path.write_text(LADDER)
    return path


@pytest.fixture(scope="module")
def flown(run: Path, ladder: Path) -> tuple[dict, str]:
    """The robustness.json printed with --json, and the CSV written."""
    import contextlib

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(["robustness", str(run), "--levels", str(ladder), "--episodes",
                     str(EPISODES), "--seed", str(SEED), "--json", "--no-progress"])
    assert code == 0
    printed = json.loads(out.getvalue().strip().splitlines()[-1])
    return printed, (run / "robustness" / "robustness.csv").read_text()


def _rows(text: str) -> list[dict[str, str]]:
    return list(csv.DictReader(io.StringIO(text)))


def test_outputs_exist_and_agree(run: Path, ladder: Path, flown: tuple[dict, str]) -> None:
    printed, text = flown
    folder = run / "robustness"
    saved = json.loads((folder / "robustness.json").read_text())
    assert printed == saved
    png = (folder / "robustness.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 20_000
    assert saved["manoeuvres"] == ["hover", "descent"] and saved["episodes"] == EPISODES
    levels = robustness.load_levels(ladder)
    assert [lv["name"] for lv in saved["levels"]] == [lv.name for lv in levels]
    assert saved["levels"][1]["start_noise"] == {"airspeed_noise": 1.0, "alpha_noise": 0.2,
                                                 "gamma_noise": 0.0}
    rows = _rows(text)
    assert len(rows) == len(levels) * 2 * EPISODES
    for lv in saved["levels"]:
        for m, s in lv["manoeuvres"].items():
            mine = [r for r in rows if r["level"] == lv["name"] and r["manoeuvre"] == m]
            # The same seeds at every level.
            assert [int(r["seed"]) for r in mine] == list(range(SEED, SEED + EPISODES))
            rewards = np.array([float(r["terminal_reward"]) for r in mine])
            assert s["episodes"] == EPISODES
            assert s["successes"] == sum(int(r["success"]) for r in mine)
            assert s["success_rate"] == pytest.approx(s["successes"] / EPISODES)
            assert s["terminal_reward"]["median"] == pytest.approx(float(np.median(rewards)))
            assert s["terminal_reward"]["min"] <= s["terminal_reward"]["q1"] \
                <= s["terminal_reward"]["median"] <= s["terminal_reward"]["q3"] \
                <= s["terminal_reward"]["max"]
            assert s["end_reasons"] == {k: sum(r["end_reason"] == k for r in mine)
                                        for k in {r["end_reason"] for r in mine}}
            for r in mine:  # a success is the manoeuvre's own end, never a cut
                if r["success"] == "1":
                    assert r["end_reason"] not in ("max_steps", "diverged")
    # Calm is calm whatever the run trained with, and the noise level really changes the starts
    # (G's hover runs its full 250 steps).
    hover = {lv: [float(r["terminal_reward"]) for r in rows
                  if r["level"] == lv and r["manoeuvre"] == "hover"] for lv in
             ("calm", "start noise")}
    assert len(set(hover["calm"])) == 1 and len(set(hover["start noise"])) == EPISODES


def test_lockstep_equals_episodes_flown_one_at_a_time(run: Path, ladder: Path,
                                                       flown: tuple[dict, str]) -> None:
    from jsbsim_mxs.envs.env import MXSEnv
    from jsbsim_mxs.evaluation.evaluate import fly_episode, load_model
    from jsbsim_mxs.evaluation.lockstep import DeterministicPolicy

    model = load_model(run)
    policy = DeterministicPolicy(model)
    kwargs = load_run_config(run).env_kwargs()
    rows = _rows(flown[1])
    observations = []
    for level in robustness.load_levels(ladder):
        env = MXSEnv(**robustness.level_env_kwargs(kwargs, level))
        for m in ("hover", "descent"):
            for seed in range(SEED, SEED + EPISODES):
                _, s = fly_episode(policy, env, seed=seed,
                                      options=robustness.reset_options(level, m, True))
                row = next(r for r in rows if (r["level"], r["manoeuvre"], int(r["seed"]))
                           == (level.name, m, seed))
                assert (int(row["success"]), float(row["terminal_reward"]), row["end_reason"],
                        int(row["steps"])) == (int(s["success"]), s["terminal_reward"],
                                               s["end_reason"], s["steps"])
                env.reset(seed=seed, options=robustness.reset_options(level, m, True))
                observations.append(env.step(np.zeros(2))[0])
    # The same network as SB3 evaluates, to float32 rounding, and batch-independent row by row.
    obs = np.array(observations, dtype=np.float32)
    ours = policy.actions(obs)
    theirs, _ = model.predict(obs, deterministic=True)
    assert np.allclose(ours, theirs, rtol=1e-5, atol=1e-6)
    for n in (1, 2, 7, len(obs)):
        assert np.array_equal(policy.actions(obs[:n]), ours[:n])


def test_default_ladder_is_its_file() -> None:
    levels = robustness.load_levels(robustness.LADDER_FILE)
    assert levels == robustness.DEFAULT_LADDER == robustness.load_levels("default")
    names = [lv.name for lv in levels]
    # Ten wind and start-noise levels, ten uncertainty levels, then outdoor.
    assert names[0] == "calm" and len(names) == 21 and names[10] == "mass +10%"


BAD_LADDERS = {
    "unknown key": ('[[level]]\nname = "a"\nwnd = {}\n', "'wnd'"),
    "unknown wind key": ('[[level]]\nname = "a"\nwind = { steady = { up = 1.0 } }\n', "'up'"),
    "non-finite": ('[[level]]\nname = "a"\nwind = { steady = { north = nan } }\n',
                   "wind.steady.north"),
    "out of range": ('[[level]]\nname = "a"\nwind = { steady = { down = 50.0 } }\n',
                     "wind.steady.down"),
    "negative noise": ('[[level]]\nname = "a"\nstart_noise = { alpha_noise = -0.1 }\n',
                       "start_noise.alpha_noise"),
    "gust time": ('[[level]]\nname = "a"\nwind = { gust = { down = -2.0, start = 0.5, '
                  'rise = 0.0, hold = 0.5, fall = 0.5 } }\n', "wind.gust.rise"),
    "unknown model": ('[[level]]\nname = "a"\nwind = { turbulence = { model = "karman", '
                      'severity = "light" } }\n', "wind.turbulence.model"),
    "unknown severity": ('[[level]]\nname = "a"\nwind = { turbulence = { model = "dryden", '
                         'severity = "extreme" } }\n', "wind.turbulence.severity"),
    "noise beyond the env's range": ('[[level]]\nname = "a"\nstart_noise = { airspeed_noise = 12.0 '
                                     '}\n', "airspeed_noise 12"),
    "duplicate name": ('[[level]]\nname = "a"\n[[level]]\nname = "a"\n', "twice"),
    "no levels": ("title = 'x'\n", "'title'"),
    "not toml": ("[[level]\nname = \n", "not valid TOML"),
}


@pytest.mark.parametrize("case", sorted(BAD_LADDERS))
def test_bad_ladder_file_is_a_one_line_error(case: str, run: Path, tmp_path: Path,
                                             capsys: pytest.CaptureFixture) -> None:
    text, needle = BAD_LADDERS[case]
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    copy = tmp_path / "G"
    shutil.copytree(run, copy, ignore=shutil.ignore_patterns("robustness", "tb"))
    assert main(["robustness", str(copy), "--levels", str(bad), "--episodes", "2"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert "bad.toml" in err and needle in err, err
    assert not (copy / "robustness").exists()


@pytest.mark.parametrize("case", ["episodes", "seed", "missing run", "corrupt model",
                                  "no model", "missing levels file"])
def test_bad_request_is_a_one_line_error(case: str, run: Path, tmp_path: Path,
                                         capsys: pytest.CaptureFixture) -> None:
    copy = tmp_path / "G"
    shutil.copytree(run, copy, ignore=shutil.ignore_patterns("robustness", "tb"))
    args = ["robustness", str(copy), "--episodes", "2"]
    needle = {"episodes": "--episodes", "seed": "--seed", "missing run": "config.toml",
              "corrupt model": "model.zip", "no model": "model.zip",
              "missing levels file": "nowhere.toml"}[case]
    if case == "episodes":
        args[-1] = "0"
    elif case == "seed":
        args += ["--seed", "-1"]
    elif case == "missing run":
        args[1] = str(tmp_path / "nothing")
    elif case == "corrupt model":
        (copy / "model.zip").write_bytes(b"not a zip")
    elif case == "no model":
        (copy / "model.zip").unlink()
    else:
        args += ["--levels", str(tmp_path / "nowhere.toml")]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err and needle in err, err
    assert not (copy / "robustness").exists() and not (tmp_path / "nothing").exists()


def test_same_seed_same_outputs_and_the_comparison_table(
        run: Path, ladder: Path, flown: tuple[dict, str], tmp_path: Path,
        capsys: pytest.CaptureFixture) -> None:
    other = tmp_path / "copy" / "G"  # the same folder name: the name is in the outputs
    shutil.copytree(run, other, ignore=shutil.ignore_patterns("robustness", "tb"))
    kept = (run / "robustness" / "robustness.json").stat().st_mtime_ns
    results = tmp_path / "RESULTS.md"
    results.write_text("# R\n<!-- robustness:t begin (jsbsim-mxs results robustness-table) -->"
                       "\nold\n<!-- robustness:t end -->\ntail\n")
    capsys.readouterr()
    assert main([*TABLE, "--name", "t", "--group", "nominal", str(run), "--group", "other",
                      str(other), "--episodes", str(EPISODES), "--seed", str(SEED), "--levels",
                      str(ladder), "--figures", str(tmp_path / "fig"),
                      "--results", str(results)]) == 0
    md = capsys.readouterr().out
    # The first run's ladder is reused as it is; the copy's is flown (through the CLI), and
    # with the same model and seeds every output is byte for byte the same.
    assert (run / "robustness" / "robustness.json").stat().st_mtime_ns == kept
    before = {p.name: p.read_bytes() for p in (run / "robustness").iterdir()}
    after = {p.name: p.read_bytes() for p in (other / "robustness").iterdir()}
    assert sorted(after) == ["robustness.csv", "robustness.json", "robustness.png"]
    assert after == before
    assert "| level | nominal: success | nominal: median reward | other: success |" in md
    calm = flown[0]["levels"][0]["manoeuvres"]["hover"]
    line = next(s for s in md.splitlines() if s.startswith("| calm |"))
    assert f"{100 * calm['success_rate']:.0f}%" in line
    assert f"{calm['terminal_reward']['median']:.2f}" in line
    assert (tmp_path / "fig" / "robustness_t.png").stat().st_size > 20_000
    text = results.read_text()
    assert "old" not in text and text.endswith("tail\n") and "fig/robustness_t.png" in text
    # --best reads (or flies) robustness_best/, from best_model.zip; robustness/ is left alone.
    shutil.copyfile(other / "model.zip", other / "best_model.zip")
    kept = {p.name: p.read_bytes() for p in (other / "robustness").iterdir()}
    assert main([*TABLE, "--name", "b", "--group", "other", str(other), "--episodes",
                      str(EPISODES), "--seed", str(SEED), "--levels", str(ladder), "--best",
                      "--figures", str(tmp_path / "fig")]) == 0
    best_md = capsys.readouterr().out
    assert {p.name: p.read_bytes() for p in (other / "robustness").iterdir()} == kept
    flown_best = json.loads((other / "robustness_best" / "robustness.json").read_text())
    assert flown_best["model"] == "best_model.zip"
    assert next(s for s in best_md.splitlines() if s.startswith("| calm |")) == \
        "| calm | " + " | ".join(line.split(" | ")[1:3]) + " |"


def test_the_table_flies_best_per_run_and_judges_the_bar(
        run: Path, ladder: Path, flown: tuple[dict, str], tmp_path: Path,
        capsys: pytest.CaptureFixture) -> None:
    other = tmp_path / "G"
    shutil.copytree(run, other, ignore=shutil.ignore_patterns("robustness", "tb"))
    shutil.copyfile(other / "model.zip", other / "best_model.zip")
    common = ["--episodes", str(EPISODES), "--seed", str(SEED), "--levels", str(ladder),
              "--figures", str(tmp_path / "fig")]
    # RUN@best flies that run's best_model.zip into robustness_best/, beside a model.zip run.
    assert main([*TABLE, "--name", "m", "--group", "g", str(run), f"{other}@best",
                 *common]) == 0
    capsys.readouterr()
    assert (other / "robustness_best" / "robustness.json").is_file()
    assert not (other / "robustness").exists()
    # The bar needs its levels: a ladder without them is a one-line error.
    assert main([*TABLE, "--name", "m", "--group", "g", str(run), "--bar", *common]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no level 'turbulence light'" in err


def test_a_ladder_flown_by_an_earlier_simulator_revision_is_flown_again(
        run: Path, ladder: Path, flown: tuple[dict, str], tmp_path: Path) -> None:
    from jsbsim_mxs.evaluation import robustness
    from jsbsim_mxs.flight.sim import FLIGHTS_REVISION
    from jsbsim_mxs.reports import robustness_table

    other = tmp_path / "G"
    shutil.copytree(run, other, ignore=shutil.ignore_patterns("tb"))
    path = other / "robustness" / "robustness.json"
    stale = json.loads(path.read_text())
    assert stale["flights_revision"] == FLIGHTS_REVISION
    stale["flights_revision"] = FLIGHTS_REVISION - 1
    stale["levels"][0]["manoeuvres"]["hover"]["success_rate"] = -1.0  # a marker a re-fly removes
    path.write_text(json.dumps(stale))
    levels = robustness.load_levels(str(ladder))
    calls: list[list[str]] = []
    got = robustness_table.load_or_fly(other, levels, EPISODES, SEED, str(ladder),
                                       cli=lambda a: calls.append(a) or main(a))
    assert len(calls) == 1 and got["flights_revision"] == FLIGHTS_REVISION
    assert got["levels"] == flown[0]["levels"]


def test_the_ladders_in_docs_load_and_fly_what_they_say() -> None:
    # docs/RESULTS.md flies docs/ladders/*.toml: each must load, and its steady winds must be
    # the ones its level names state (north > 0 a tailwind).
    files = sorted((Path(__file__).resolve().parent.parent / "docs" / "ladders").glob("*.toml"))
    assert files
    for f in files:
        levels = robustness.load_levels(f)
        assert len(levels) >= 2, f.name
        for lv in levels:
            if lv.name.startswith(("headwind", "tailwind")):
                speed = float(lv.name.split()[1])
                sign = -1.0 if lv.name.startswith("headwind") else 1.0
                assert lv.wind["steady"]["north"] == sign * speed, (f.name, lv.name)


def test_table_names_an_unknown_model_suffix(run: Path, tmp_path: Path,
                                             capsys: pytest.CaptureFixture) -> None:
    capsys.readouterr()
    assert main([*TABLE, "--name", "t", "--group", "g", f"{run}@last", "--figures",
                 str(tmp_path / "fig")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{run}@last" in err and "RUN@best" in err, err
    assert not (tmp_path / "fig").exists()


def test_run_spec_is_the_folder_and_which_model() -> None:
    from jsbsim_mxs.training import runs

    assert runs.parse_run_spec("runs/a@best") == (Path("runs/a"), True)
    assert runs.parse_run_spec("runs/a") == (Path("runs/a"), False)
    with pytest.raises(runs.RunError, match="x@final"):
        runs.parse_run_spec("x@final")
