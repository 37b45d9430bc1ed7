"""Trainer choices: PPO, SAC and TD3 with SB3's keywords checked against SB3's signatures, and
VecNormalize saved with the model and used, frozen, wherever the policy flies. The trainings are
a few hundred steps (SAC, TD3) and a couple of PPO rollouts."""

from __future__ import annotations

import csv
import inspect
import json
import pickle
import shutil
from pathlib import Path

import numpy as np
import pytest

from jsbsim_mxs.cli import main
from jsbsim_mxs.training import algorithms, runs, session
from jsbsim_mxs.training import train as train_mod
from jsbsim_mxs.training.config import PUBLISHED_PRESETS, ConfigError, load_config, load_preset
from jsbsim_mxs.training.normalize import VECNORMALIZE, NormalizedModel, read_member

CLIMB = '[env]\nmanoeuvre = "climb"\n'


def _write(tmp_path: Path, text: str, name: str = "run.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


# --- the config ---------------------------------------------------------------------------
@pytest.mark.parametrize("name", PUBLISHED_PRESETS)
def test_published_presets_are_ppo_and_write_what_they_always_did(name: str) -> None:
    cfg = load_preset(name)
    text = cfg.to_toml()
    assert cfg.algo == "PPO" and not cfg.normalized
    assert "algo =" not in text and "[normalize]" not in text and "[sac]" not in text
    ppo = text.split("[ppo]\n")[1].split("\n\n")[0].splitlines()
    assert [line.split(" = ")[0] for line in ppo] == [
        "learning_rate", "n_steps", "batch_size", "n_epochs", "gamma", "gae_lambda",
        "clip_range", "ent_coef", "vf_coef", "max_grad_norm"]


def test_keywords_once_refused_reach_sb3(tmp_path: Path) -> None:
    path = _write(tmp_path, CLIMB + "[ppo]\ntarget_kl = 0.02\nuse_sde = true\n"
                                    "[policy]\nlog_std_init = -1\n")
    cfg = load_config(path)
    kwargs = cfg.algo_kwargs()
    assert kwargs["target_kl"] == 0.02 and kwargs["use_sde"] is True
    assert kwargs["policy_kwargs"]["log_std_init"] == -1.0
    assert load_config(_write(tmp_path, cfg.to_toml(), "again.toml")) == cfg
    model = algorithms.build_model("PPO", cfg.make_env(), kwargs, seed=0,
                                   tensorboard_log=str(tmp_path))
    assert model.target_kl == 0.02 and model.use_sde
    assert float(model.policy.log_std.detach().mean()) == -1.0


BAD = [
    ("[ppo]\ntarget_kll = 0.1\n", "unknown key ppo.target_kll (not a keyword of PPO); valid "
                                  "keys: learning_rate, n_steps"),
    ("[ppo]\ntarget_kl = 'x'\n", "ppo.target_kl must be a number, got 'x'"),
    ("[ppo]\nseed = 1\n", "ppo.seed is set by train.seed"),
    ("[ppo]\nrollout_buffer_class = 'x'\n", "ppo.rollout_buffer_class takes a Python object"),
    ("[policy]\northo_init = 1\n", "policy.ortho_init must be true or false, got 1"),
    ("[policy]\nnet_arch = [64]\n", "policy.net_arch is set by policy.depth and policy.width"),
    ("[policy]\nlog_std = 1.0\n", "unknown key policy.log_std (not a keyword of PPO's policy)"),
    ("[sac]\ntau = 0.01\n", "[sac] holds SAC settings but train.algo is 'PPO'"),
    ("[train]\nalgo = 'DQN'\n", "train.algo must be one of 'PPO', 'SAC', 'TD3'"),
    ("[train]\nalgo = 'TD3'\n[td3]\naction_noise = -1\n", "td3.action_noise must be a number >= 0"),
    ("[train]\nalgo = 'SAC'\n[sac]\ntrain_freq = [1, 2]\n",
     "sac.train_freq must be an integer or a list [an integer, a string]"),
    ("[train]\nalgo = 'TD3'\n[policy]\nlog_std_init = -2.0\n",
     "unknown key policy.log_std_init (not a keyword of TD3's policy)"),
    ("[normalize]\nobs = 1\n", "normalize.obs must be true or false"),
    ("[normalize]\nclip = 3\n", "unknown key normalize.clip"),
    ("[policy]\nlog_std_init = [-1.0, \"a\"]\n", "a number or a list of numbers"),
    ("[policy]\nlog_std_init = []\n", "a number or a list of numbers"),
]


@pytest.mark.parametrize(("text", "message"), BAD)
def test_bad_trainer_settings_are_one_line_errors(tmp_path: Path, text: str, message: str
                                                  ) -> None:
    path = _write(tmp_path, CLIMB + text, "bad.toml")
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert str(info.value).startswith(f"{path}: ") and message in str(info.value)
    assert "\n" not in str(info.value)


def test_log_std_init_per_action_sets_each_actions_noise_and_round_trips(
        tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "run"
    assert main(["train", "--preset", "E", "--steps", "64", "--no-eval", "--no-progress",
                 "--out", str(out), "--set", "policy.log_std_init=[-1.5, -4.0]"]) == 0
    assert "log_std_init = [-1.5, -4.0]" in (out / runs.CONFIG).read_text()
    model = runs.load_model(out, runs.MODEL)
    # one PPO update moves log_std by at most a few learning rates from where it started
    assert np.allclose(model.policy.log_std.detach().numpy(), [-1.5, -4.0], atol=0.05)
    assert load_config(out / runs.CONFIG).policy["log_std_init"] == [-1.5, -4.0]
    bad = tmp_path / "bad"
    assert main(["train", "--preset", "E", "--steps", "64", "--no-progress", "--out", str(bad),
                 "--set", "policy.log_std_init=[-1.0, -2.0, -3.0]"]) == 2
    err = capsys.readouterr().err
    assert "policy.log_std_init lists 3 values; this env has 2 actions" in err
    assert "Traceback" not in err and not bad.exists()


def test_cli_refuses_an_unknown_keyword_and_writes_nothing(tmp_path: Path,
                                                           capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "out"
    assert main(["train", "--preset", "E", "--set", "ppo.target_kll=0.1", "--out", str(out),
                 "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "unknown key ppo.target_kll" in err and err.count("\n") == 1
    assert "Traceback" not in err and not out.exists()


@pytest.mark.parametrize("existing", [False, True])
def test_a_value_only_sb3_refuses_is_one_line_and_leaves_the_folder_as_it_was(
        tmp_path: Path, capsys: pytest.CaptureFixture, existing: bool) -> None:
    # The name is valid, so the config passes; SAC's constructor is what refuses the value.
    out = tmp_path / "out"
    if existing:
        out.mkdir()
    assert main(["train", "--preset", "E", "--set", "train.algo=SAC", "--set",
                 "sac.ent_coef=plenty", "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "SAC refuses these settings" in err and "nothing was written" in err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert out.exists() == existing and (not existing or not any(out.iterdir()))


@pytest.mark.parametrize("algo", ["SAC", "TD3"])
def test_off_policy_tables_hold_sb3_defaults_and_round_trip(tmp_path: Path, algo: str) -> None:
    table = algo.lower()
    cfg = load_config(_write(tmp_path, CLIMB + f"[train]\nalgo = '{algo}'\n[{table}]\n"
                                               "learning_starts = 10\n"))
    params = inspect.signature(algorithms.model_class(algo)).parameters
    assert cfg.algo_table["learning_starts"] == 10
    for key, value in cfg.algo_table.items():
        if key != "learning_starts":
            assert value == params[key].default, key
    text = cfg.to_toml()
    assert f"[{table}]" in text and "[ppo]" not in text and f'algo = "{algo}"' in text
    assert load_config(_write(tmp_path, text, "again.toml")) == cfg
    # Back to PPO: no SAC/TD3 leftovers, the PPO defaults again.
    back = cfg.with_overrides({"train.algo": "PPO"})
    assert back == load_config(_write(tmp_path, CLIMB, "ppo.toml"))


# --- training, evaluation, robustness, export, resume -------------------------------------
def _train(out: Path, *args: str) -> Path:
    assert main(["train", "--preset", "E", "--seed", "3", "--out", str(out), "--no-progress",
                 "--set", "train.eval_during_episodes=1", *args]) == 0
    return out


@pytest.fixture(scope="module")
def sac_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _train(tmp_path_factory.mktemp("sac") / "run", "--steps", "300",
                  "--checkpoint-every", "100", "--eval-every", "150",
                  "--set", "train.algo=SAC", "--set", "sac.learning_starts=50",
                  "--set", "sac.buffer_size=2000", "--set", "sac.batch_size=64",
                  "--set", "normalize.obs=true", "--set", "normalize.reward=true")


def _vecnormalize(data: bytes):
    return pickle.loads(data)


def test_sac_run_saves_statistics_and_the_newest_replay_buffer(sac_run: Path) -> None:
    beside = (sac_run / VECNORMALIZE).read_bytes()
    assert read_member(sac_run / "model.zip") == beside
    assert read_member(sac_run / "best_model.zip") is not None
    ckpts = sorted(p.name for p in (sac_run / "checkpoints").iterdir())
    assert ckpts == ["ckpt_100_steps.zip", "ckpt_200_steps.zip", "ckpt_300_steps.zip",
                     "ckpt_300_steps_replay_buffer.pkl"]
    for name in ckpts[:3]:
        assert read_member(sac_run / "checkpoints" / name) is not None
    vn = _vecnormalize(beside)
    assert vn.norm_obs and vn.norm_reward and vn.obs_rms.count > 300  # learnt while training
    assert "algo = \"SAC\"" in (sac_run / "config.toml").read_text()


def test_every_flight_sees_the_frozen_statistics(sac_run: Path) -> None:
    from jsbsim_mxs.envs.episodes import evaluate_policy, headline
    from jsbsim_mxs.evaluation.lockstep import DeterministicPolicy

    model = runs.load_model(sac_run)
    assert isinstance(model, NormalizedModel)
    vn = _vecnormalize((sac_run / VECNORMALIZE).read_bytes())
    np.testing.assert_array_equal(model.obs_normalizer.mean, vn.obs_rms.mean)
    env = runs.load_config(sac_run).make_env()
    obs = np.stack([env.reset(seed=s)[0] for s in range(8)])
    normed, _ = model.predict(obs, deterministic=True)
    raw, _ = model.model.predict(obs, deterministic=True)
    assert np.abs(normed - raw).max() > 1e-3  # normalisation changes what it does
    expected, _ = model.model.predict(vn.normalize_obs(obs), deterministic=True)
    np.testing.assert_array_equal(normed, expected)
    # robustness' batch-invariant policy: SAC's squashed mean, on normalised observations
    np.testing.assert_allclose(DeterministicPolicy(model).actions(obs), normed, atol=1e-5)
    # the evaluation during training flew the model as it was saved
    last = runs.read_evaluations(sac_run)[-1]
    assert int(last["timesteps"]) == 300
    again = headline(evaluate_policy(model, env, episodes=1, seed=0))
    assert again["terminal_reward_mean"] == float(last["terminal_reward_mean"])


def test_sac_export_folds_in_the_statistics(sac_run: Path, tmp_path: Path) -> None:
    from jsbsim_mxs.policy import load_policy

    out = tmp_path / "export"
    assert main(["export", str(sac_run), "--out", str(out), "--format", "npz"]) == 0
    model = runs.load_model(sac_run)
    env = runs.load_config(sac_run).make_env()
    obs = np.stack([env.reset(seed=s)[0] for s in range(8)])
    np.testing.assert_allclose(load_policy(out).predict(obs)[0],
                               model.predict(obs, deterministic=True)[0], atol=1e-5)


def test_resume_restores_the_replay_buffer_and_the_statistics(
        sac_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    run = tmp_path / "run"
    shutil.copytree(sac_run, run)
    before = _vecnormalize(read_member(run / "checkpoints" / "ckpt_300_steps.zip"))
    capsys.readouterr()
    assert main(["train", "--resume", str(run), "--steps", "400", "--no-progress",
                 "--no-eval"]) == 0
    assert "empty buffer" not in capsys.readouterr().err
    names = sorted(p.name for p in (run / "checkpoints").iterdir())
    assert "ckpt_400_steps_replay_buffer.pkl" in names
    assert "ckpt_300_steps_replay_buffer.pkl" not in names  # only the newest is kept
    with (run / "checkpoints" / "ckpt_400_steps_replay_buffer.pkl").open("rb") as fh:
        buffer = pickle.load(fh)
    assert buffer.pos == 400  # the 300 restored transitions and 100 new ones
    after = _vecnormalize((run / VECNORMALIZE).read_bytes())
    assert after.obs_rms.count >= before.obs_rms.count + 100  # continued, not restarted
    # From a checkpoint without its buffer the resume says so.
    (run / "checkpoints" / "ckpt_400_steps.zip").unlink()
    (run / "checkpoints" / "ckpt_400_steps_replay_buffer.pkl").unlink()
    meta = runs.read_metadata(run)
    runs.write_metadata(run, {**meta, "status": "interrupted", "timesteps_done": 300})
    assert main(["train", "--resume", str(run), "--steps", "400", "--no-progress",
                 "--no-eval"]) == 0
    assert "from an empty buffer" in capsys.readouterr().err


def test_td3_trains_flies_and_exports(tmp_path: Path) -> None:
    from jsbsim_mxs.evaluation.lockstep import DeterministicPolicy
    from jsbsim_mxs.policy import load_policy

    run = _train(tmp_path / "td3", "--steps", "200", "--checkpoint-every", "200",
                 "--eval-every", "0", "--set", "train.algo=TD3", "--set", "td3.learning_starts=50",
                 "--set", "td3.buffer_size=1000", "--set", "td3.batch_size=64",
                 "--set", "td3.action_noise=0.1")
    model = runs.load_model(run)
    assert type(model).__name__ == "TD3" and model.action_noise is not None
    env = runs.load_config(run).make_env()
    obs = np.stack([env.reset(seed=s)[0] for s in range(8)])
    want = model.predict(obs, deterministic=True)[0]
    np.testing.assert_allclose(DeterministicPolicy(model).actions(obs), want, atol=1e-5)
    assert main(["export", str(run), "--out", str(tmp_path / "x"), "--format", "npz"]) == 0
    np.testing.assert_allclose(load_policy(tmp_path / "x").predict(obs)[0], want, atol=1e-5)


def test_ppo_with_normalisation_and_gsde_resumes_its_statistics(tmp_path: Path) -> None:
    from jsbsim_mxs.evaluation.lockstep import DeterministicPolicy

    run = _train(tmp_path / "ppo", "--steps", "512", "--checkpoint-every", "256",
                 "--eval-every", "256", "--set", "ppo.n_steps=256", "--set", "ppo.use_sde=true",
                 "--set", "ppo.target_kl=0.05", "--set", "policy.log_std_init=-1.0",
                 "--set", "normalize.obs=true", "--no-eval")
    for name in ("model.zip", "best_model.zip", "checkpoints/ckpt_256_steps.zip",
                 "checkpoints/ckpt_512_steps.zip"):
        assert read_member(run / name) is not None, name
    at_512 = _vecnormalize((run / VECNORMALIZE).read_bytes()).obs_rms.count
    assert main(["train", "--resume", str(run), "--steps", "768", "--no-progress",
                 "--no-eval"]) == 0
    assert _vecnormalize((run / VECNORMALIZE).read_bytes()).obs_rms.count >= at_512 + 256
    model = runs.load_model(run)
    assert model.use_sde and model.target_kl == 0.05
    obs = np.stack([runs.load_config(run).make_env().reset(seed=s)[0] for s in range(4)])
    np.testing.assert_allclose(DeterministicPolicy(model).actions(obs),
                               model.predict(obs, deterministic=True)[0], atol=1e-5)
    best = runs.load_model(run, runs.BEST_MODEL)
    assert isinstance(best, NormalizedModel)


def test_a_linear_learning_rate_falls_to_zero_and_survives_a_resume(tmp_path: Path) -> None:
    def lr(run: Path, name: str = runs.MODEL) -> float:
        return runs.load_model(run, name).policy.optimizer.param_groups[0]["lr"]

    run = _train(tmp_path / "lin", "--steps", "768", "--checkpoint-every", "256",
                 "--set", "ppo.n_steps=256", "--set", "train.lr_schedule=linear", "--no-eval")
    cfg = runs.load_config(run)
    assert 'lr_schedule = "linear"' in cfg.to_toml() and cfg.train["lr_schedule"] == "linear"
    assert "train.lr_schedule" in cfg.description  # it changes the learner
    assert cfg.with_overrides({"train.lr_schedule": "constant"}).to_toml().count(
        "\nlr_schedule =") == 0
    # SB3 sets the rate before each update from the fraction of the run still to go.
    assert lr(run, "checkpoints/ckpt_256_steps.zip") == pytest.approx(3e-4 * 2 / 3)
    assert lr(run) == 0.0
    (run / "checkpoints" / "ckpt_768_steps.zip").unlink(missing_ok=True)
    (run / "checkpoints" / "ckpt_512_steps.zip").unlink()
    meta = runs.read_metadata(run)
    runs.write_metadata(run, {**meta, "status": "interrupted"})
    assert main(["train", "--resume", str(run), "--no-progress", "--no-eval"]) == 0
    assert lr(run) == 0.0 and lr(run, "checkpoints/ckpt_512_steps.zip") == pytest.approx(1e-4)
    with pytest.raises(ConfigError, match=r"train\.lr_schedule"):
        load_config(_write(tmp_path, CLIMB + "[train]\nlr_schedule = 'cosine'\n"))


def test_schedule_pickled_under_the_old_module_name_loads():
    # Model zips saved before the stage layout name the schedule jsbsim_mxs.algorithms.
    old = b"cjsbsim_mxs.algorithms\nLinearSchedule\n."
    assert pickle.loads(old) is algorithms.LinearSchedule
    assert algorithms.LinearSchedule.__module__ == "jsbsim_mxs.training.algorithms"


# --- advantages normalised per manoeuvre ---------------------------------------------------
def test_advantages_are_normalised_within_each_demanded_manoeuvre() -> None:
    rng = np.random.default_rng(0)
    n_steps, n_envs = 64, 2
    which = rng.integers(0, 2, (n_steps, n_envs))
    which[0, 0], which[1, 0] = 0, 1  # both manoeuvres are in the rollout
    obs = rng.normal(size=(n_steps, n_envs, 9)).astype(np.float32)
    obs[..., 7:] = np.eye(2)[which]
    # A descent's crash-sized advantages beside a hover's small ones.
    adv = np.where(which == 1, rng.normal(-300, 400, which.shape), rng.normal(2, 0.5, which.shape))
    buffer = type("Buffer", (), {"observations": obs, "advantages": adv.astype(np.float32)})()
    before = buffer.advantages.copy()
    algorithms.normalize_advantages_per_manoeuvre(buffer, 2)
    for m in (0, 1):
        got, was = buffer.advantages[which == m], before[which == m]
        assert got.mean() == pytest.approx(0, abs=1e-5) and got.std() == pytest.approx(1, 1e-4)
        assert np.array_equal(np.argsort(got, kind="stable"), np.argsort(was, kind="stable"))
    lone = type("Buffer", (), {"observations": obs[:1, :1], "advantages": adv[:1, :1].copy()})()
    algorithms.normalize_advantages_per_manoeuvre(lone, 2)  # one step: nothing to scale by
    assert lone.advantages.tolist() == [[0.0]]

    # With normalize.obs the buffer holds what VecNormalize made of each step: its running
    # statistics updated with the step, then (x - mean) / sqrt(var + eps), clipped at 10.
    from stable_baselines3.common.running_mean_std import RunningMeanStd

    rms, normalised_obs = RunningMeanStd(shape=(9,)), np.empty_like(obs)
    for t in range(n_steps):
        rms.update(obs[t])
        normalised_obs[t] = np.clip((obs[t] - rms.mean) / np.sqrt(rms.var + 1e-8), -10, 10)
    normalised = type("Buffer", (), {"observations": normalised_obs,
                                     "advantages": before.copy()})()
    algorithms.normalize_advantages_per_manoeuvre(normalised, 2)
    np.testing.assert_array_equal(normalised.advantages, buffer.advantages)


def test_per_manoeuvre_advantages_train_reproducibly_and_are_checked(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    calls = []
    real = algorithms.normalize_advantages_per_manoeuvre

    def spy(buffer, n):
        hot = buffer.observations[..., -n:]
        assert ((hot > 0).sum(-1) == 1).all()  # raw or normalised: one element > 0 a step
        calls.append((buffer.advantages.shape, n, bool(np.isin(hot, (0, 1)).all())))
        real(buffer, n)

    monkeypatch.setattr(algorithms, "normalize_advantages_per_manoeuvre", spy)
    args = ["--preset", "F", "--seed", "2", "--steps", "512", "--no-progress", "--no-eval",
            "--set", "ppo.n_steps=256", "--set", "train.advantage_norm=per_manoeuvre"]
    a, b = tmp_path / "a", tmp_path / "b"
    assert main(["train", *args, "--out", str(a)]) == 0
    assert calls == [((256, 1), 2, True)] * 2  # after each of the two rollouts, raw one-hot
    assert main(["train", *args, "--out", str(b)]) == 0
    cfg = runs.load_config(a)
    assert 'advantage_norm = "per_manoeuvre"' in (a / "config.toml").read_text()
    assert cfg.algo_kwargs()["normalize_advantage"] is False
    model_a, model_b = runs.load_model(a), runs.load_model(b)
    assert model_a.normalize_advantage is False
    for pa, pb in zip(model_a.policy.parameters(), model_b.policy.parameters(), strict=True):
        assert np.array_equal(pa.detach().numpy(), pb.detach().numpy())
    calls.clear()
    c = tmp_path / "c"
    assert main(["train", *args, "--set", "normalize.obs=true", "--out", str(c)]) == 0
    assert calls == [((256, 1), 2, False)] * 2  # normalised, yet one element > 0 a step
    assert runs.load_config(c).normalized
    default = load_preset("F")
    assert "advantage_norm" not in default.to_toml() and "normalize_advantage" not in \
        default.algo_kwargs()
    for override, match in (
            ({}, "needs several manoeuvres"),
            ({"env.manoeuvres": ["hover", "descent"], "train.algo": "SAC"}, "is for PPO"),
            ({"env.manoeuvres": ["hover", "descent"], "ppo.normalize_advantage": True},
             "replaces ppo.normalize_advantage")):
        with pytest.raises(ConfigError, match=match):
            load_preset("A").with_overrides({"train.advantage_norm": "per_manoeuvre",
                                             **override})


# --- training rewards scaled per manoeuvre -------------------------------------------------
def test_reward_scale_scales_training_rewards_and_leaves_the_logs_true(tmp_path: Path) -> None:
    cfg = load_preset("F").with_overrides({"train.reward_scale": [2.0, 0.01]})
    venv = train_mod.make_vec_env(cfg, 0, tmp_path)
    venv.reset()
    total, ends = 0.0, []
    while len(ends) < 4:  # hover, descent, hover, descent
        _, reward, done, info = venv.step(np.array([[0.3, 0.6]], dtype=np.float32))
        total += float(reward[0])
        if done[0]:
            ends.append((info[0]["manoeuvre"], total, info[0]["episode"]["r"]))
            total = 0.0
    venv.close()
    assert [m for m, _, _ in ends] == ["hover", "descent"] * 2
    for m, scaled, true in ends:
        assert scaled == pytest.approx({"hover": 2.0, "descent": 0.01}[m] * true, rel=1e-5)
    assert any(true == -1000.0 for m, _, true in ends if m == "descent")
    lines = (tmp_path / "0.monitor.csv").read_text().splitlines()[1:]  # after the JSON header
    logged = [float(row["r"]) for row in csv.DictReader(lines)]
    assert logged == pytest.approx([t for _, _, t in ends], rel=1e-5)

    run = tmp_path / "run"
    assert main(["train", "--preset", "F", "--steps", "256", "--no-progress", "--no-eval",
                 "--set", "ppo.n_steps=256", "--set", "train.reward_scale=[1.0, 0.5]",
                 "--out", str(run)]) == 0
    assert "reward_scale = [1.0, 0.5]" in (run / "config.toml").read_text()
    assert runs.load_config(run).train["reward_scale"] == (1.0, 0.5)
    assert "reward_scale" not in load_preset("F").to_toml()
    for scale, match in (([1.0], "one factor per manoeuvre"), ([1.0, 0.0], "numbers > 0"),
                         ("x", "a list of numbers")):
        with pytest.raises(ConfigError, match=match):
            load_preset("F").with_overrides({"train.reward_scale": scale})
    with pytest.raises(ConfigError, match="several manoeuvres"):
        load_preset("A").with_overrides({"train.reward_scale": [1.0]})


def test_per_manoeuvre_reward_scale_divides_by_the_spread_of_past_returns(
        tmp_path: Path) -> None:
    from jsbsim_mxs.training import rewardscale

    cfg = load_preset("F").with_overrides({"train.reward_scale": "per_manoeuvre"})
    assert 'reward_scale = "per_manoeuvre"' in cfg.to_toml()
    venv = train_mod.make_vec_env(cfg, 0, tmp_path)
    venv.reset()
    rng = np.random.default_rng(1)
    total, ends = 0.0, []
    while len(ends) < 8:  # varied actions: returns that differ, crashes among them
        action = np.array([[rng.uniform(-1, 1), rng.uniform(0, 1)]], dtype=np.float32)
        _, reward, done, info = venv.step(action)
        total += float(reward[0])
        if done[0]:
            ends.append((info[0]["manoeuvre"], total, info[0]["episode"]["r"]))
            total = 0.0
    past: dict[str, list[float]] = {"hover": [], "descent": []}
    for m, scaled, true in ends:
        spread = max(float(np.std(past[m])), 1.0) if len(past[m]) >= 2 else 1.0
        assert scaled == pytest.approx(true / spread, rel=1e-5, abs=1e-9)
        past[m].append(true)
    assert max(float(np.std(v)) for v in past.values()) > 1.0  # some episodes were scaled
    # Saved with the RNG states (through JSON, as in a checkpoint) and put back into fresh envs.
    state = json.loads(json.dumps(session.rng_state(_Holder(venv))))
    assert state["reward_scale"][0]["hover"][0] == 4
    fresh = train_mod.make_vec_env(cfg, 0)
    assert session.restore_rng(fresh, state) == []
    assert fresh.get_attr("norm_state") == venv.get_attr("norm_state")
    plain = train_mod.make_vec_env(load_preset("F"), 0)
    assert "reward_scale" not in session.rng_state(_Holder(plain))
    assert session.restore_rng(plain, state) == [
        "the checkpoint has reward-scale statistics but this run does not use them"]
    for v in (venv, fresh, plain):
        v.close()
    assert rewardscale.MIN_SPREAD == 1.0


def test_per_manoeuvre_reward_scale_trains_and_resumes_with_its_statistics(
        tmp_path: Path) -> None:
    run = tmp_path / "F"
    assert main(["train", "--preset", "F", "--steps", "512", "--checkpoint-every", "256",
                 "--no-progress", "--no-eval", "--set", "ppo.n_steps=256",
                 "--set", 'train.reward_scale="per_manoeuvre"', "--out", str(run)]) == 0
    saved = runs.read_state(run / "checkpoints" / "ckpt_512_steps.zip")["reward_scale"][0]
    assert sum(n for n, _, _ in saved.values()) >= 2  # finished episodes were counted
    assert main(["train", "--resume", str(run), "--steps", "768", "--no-progress",
                 "--no-eval"]) == 0
    later = runs.read_state(run / "checkpoints" / "ckpt_768_steps.zip")["reward_scale"][0]
    assert sum(n for n, _, _ in later.values()) > sum(n for n, _, _ in saved.values())


class _Holder:
    """What rng_state needs of a model."""

    num_timesteps = 0

    def __init__(self, venv: object) -> None:
        self.venv = venv

    def get_env(self) -> object:
        return self.venv
