"""A value network per demanded manoeuvre (policy.critic = "per_manoeuvre"): each manoeuvre's
values come from its own network, which no other manoeuvre's data trains; a run with it trains
reproducibly, resumes, and exports its (unchanged) actor."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from jsbsim_mxs.cli import main
from jsbsim_mxs.training import algorithms, runs
from jsbsim_mxs.training.config import PUBLISHED_PRESETS, ConfigError, load_preset
from jsbsim_mxs.training.critics import PerManoeuvreCriticPolicy


def _model(**overrides: object):
    cfg = load_preset("F").with_overrides({"policy.critic": "per_manoeuvre", **overrides})
    return algorithms.build_model("PPO", cfg.make_env(), cfg.algo_kwargs(), seed=0,
                                  tensorboard_log=None)


def _obs(n_obs: int, hot: list[tuple[float, float]]) -> torch.Tensor:
    rng = np.random.default_rng(0)
    obs = rng.normal(size=(len(hot), n_obs)).astype(np.float32)
    obs[:, -2:] = hot
    return torch.as_tensor(obs)


# raw one-hots, then as VecNormalize leaves them (the demanded element the one above 0)
HOT = [(1.0, 0.0), (0.0, 1.0), (1.0, 0.0), (0.0, 1.0), (0.7, -1.2), (-0.4, 2.5)]
HOVER = np.array([0, 2, 4])  # rows demanding env.manoeuvres[0] (hover)
DESCENT = np.array([1, 3, 5])


def test_a_manoeuvres_values_come_from_its_own_network_only() -> None:
    model = _model()
    policy = model.policy
    assert isinstance(policy, PerManoeuvreCriticPolicy)
    obs = _obs(policy.observation_space.shape[0], HOT)
    before = policy.predict_values(obs).detach().numpy().ravel()
    with torch.no_grad():
        for p in policy.mlp_extractor.value_net[1].parameters():  # the descent's
            p.add_(0.5)
    after = policy.predict_values(obs).detach().numpy().ravel()
    np.testing.assert_array_equal(after[HOVER], before[HOVER])
    assert np.all(np.abs(after[DESCENT] - before[DESCENT]) > 1e-4)

    # a loss on the hover's values alone moves no weight of the descent's network
    policy.zero_grad()
    policy.predict_values(obs[HOVER]).sum().backward()
    hover_net, descent_net = policy.mlp_extractor.value_net
    assert all(p.grad is not None and p.grad.abs().sum() > 0 for p in hover_net.parameters())
    assert all(p.grad is None or not p.grad.any() for p in descent_net.parameters())
    # the actor is SB3's: same shape as the shared critic's run, no value weight in it
    shared = algorithms.build_model("PPO", load_preset("F").make_env(),
                                    load_preset("F").algo_kwargs(), seed=0, tensorboard_log=None)
    assert [p.shape for p in policy.mlp_extractor.policy_net.parameters()] == \
        [p.shape for p in shared.policy.mlp_extractor.policy_net.parameters()]


def test_a_run_with_a_critic_per_manoeuvre_trains_reproducibly_resumes_and_exports(
        tmp_path: Path) -> None:
    from jsbsim_mxs.policy import load_policy

    args = ["--preset", "F", "--seed", "1", "--steps", "512", "--checkpoint-every", "256",
            "--no-progress", "--no-eval", "--set", "ppo.n_steps=256",
            "--set", "policy.critic=per_manoeuvre", "--set", "normalize.obs=true",
            "--set", "train.advantage_norm=per_manoeuvre"]
    a, b = tmp_path / "a", tmp_path / "b"
    assert main(["train", *args, "--out", str(a)]) == 0
    assert main(["train", *args, "--out", str(b)]) == 0
    assert 'critic = "per_manoeuvre"' in (a / "config.toml").read_text()
    model_a, model_b = runs.load_model(a), runs.load_model(b)
    assert isinstance(model_a.policy, PerManoeuvreCriticPolicy)
    for pa, pb in zip(model_a.policy.parameters(), model_b.policy.parameters(), strict=True):
        assert np.array_equal(pa.detach().numpy(), pb.detach().numpy())
    untrained = _model(**{"normalize.obs": True})
    assert not np.array_equal(  # training moved the critics
        model_a.policy.mlp_extractor.value_net[0][0].weight.detach().numpy(),
        untrained.policy.mlp_extractor.value_net[0][0].weight.detach().numpy())

    assert main(["train", "--resume", str(a), "--steps", "768", "--no-progress",
                 "--no-eval"]) == 0
    assert (a / "checkpoints" / "ckpt_768_steps.zip").exists()
    env = runs.load_config(a).make_env()
    obs = np.stack([env.reset(seed=s)[0] for s in range(6)])
    model = runs.load_model(a)
    want = model.predict(obs, deterministic=True)[0]
    assert main(["export", str(a), "--out", str(tmp_path / "x"), "--format", "npz"]) == 0
    np.testing.assert_allclose(load_policy(tmp_path / "x").predict(obs)[0], want, atol=1e-5)


@pytest.mark.parametrize("name", PUBLISHED_PRESETS)
def test_published_presets_keep_one_critic_and_do_not_write_the_key(name: str) -> None:
    cfg = load_preset(name)
    assert cfg.policy["critic"] == "shared" and "critic" not in cfg.to_toml()
    assert "policy" not in cfg.algo_kwargs()  # build_model's MlpPolicy


@pytest.mark.parametrize(("override", "message"), [
    ({}, "policy.critic = 'per_manoeuvre' needs several manoeuvres"),
    ({"env.manoeuvres": ["hover", "descent"], "train.algo": "SAC"},
     "policy.critic = 'per_manoeuvre' is for PPO"),
    ({"policy.critic": "each"}, "policy.critic must be one of 'shared', 'per_manoeuvre'"),
])
def test_a_critic_per_manoeuvre_is_refused_where_it_cannot_work(override: dict,
                                                                message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        load_preset("A").with_overrides({"policy.critic": "per_manoeuvre", **override})
