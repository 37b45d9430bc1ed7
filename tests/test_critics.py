"""Networks per demanded manoeuvre. A value network each (policy.critic = "per_manoeuvre"): each
manoeuvre's values come from its own network, which no other manoeuvre's data trains; a run with
it trains reproducibly, resumes, and exports its (unchanged) actor. An output layer each
(policy.actor = "per_manoeuvre"): a manoeuvre's actions come from its own slice of the output
layer behind shared hidden layers, in training, in the lock-step runner and in every exported
form."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from jsbsim_mxs.cli import main
from jsbsim_mxs.training import algorithms, runs
from jsbsim_mxs.training.config import PUBLISHED_PRESETS, ConfigError, load_preset
from jsbsim_mxs.training.critics import PerManoeuvreCriticPolicy, PerManoeuvrePolicy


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
    assert isinstance(policy, PerManoeuvrePolicy) and policy.critic == "per_manoeuvre"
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
    # models saved before policy.actor existed name PerManoeuvreCriticPolicy(n_manoeuvres=...)
    old = PerManoeuvreCriticPolicy(policy.observation_space, policy.action_space,
                                   lambda _: 3e-4, n_manoeuvres=2,
                                   net_arch={"pi": [64] * 3, "vf": [64] * 3})
    assert [p.shape for p in old.parameters()] == [p.shape for p in policy.parameters()]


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
    assert isinstance(model_a.policy, PerManoeuvrePolicy)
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
    assert cfg.policy["actor"] == "shared" and "actor" not in cfg.to_toml()
    assert "policy" not in cfg.algo_kwargs()  # build_model's MlpPolicy


@pytest.mark.parametrize("key", ["critic", "actor"])
@pytest.mark.parametrize(("override", "message"), [
    ({}, "policy.{key} = 'per_manoeuvre' needs several manoeuvres"),
    ({"env.manoeuvres": ["hover", "descent"], "train.algo": "SAC"},
     "policy.{key} = 'per_manoeuvre' is for PPO"),
    ({"env.manoeuvres": ["hover", "descent"], "train.algo": "TD3"},
     "policy.{key} = 'per_manoeuvre' is for PPO"),
    ({"policy.{key}": "each"}, "policy.{key} must be one of 'shared', 'per_manoeuvre'"),
])
def test_networks_per_manoeuvre_are_refused_where_they_cannot_work(key: str, override: dict,
                                                                   message: str) -> None:
    override = {k.format(key=key): v for k, v in override.items()}
    with pytest.raises(ConfigError, match=message.format(key=key)):
        load_preset("A").with_overrides({f"policy.{key}": "per_manoeuvre", **override})


def test_a_manoeuvres_actions_come_from_its_own_output_layer() -> None:
    model = _model(**{"policy.critic": "shared", "policy.actor": "per_manoeuvre"})
    policy = model.policy
    width = 64
    assert policy.action_net.in_features == 2 * width
    assert isinstance(policy.mlp_extractor.value_net, torch.nn.Sequential)  # one critic
    obs = _obs(policy.observation_space.shape[0], HOT)
    before = policy.predict(obs.numpy(), deterministic=True)[0]
    with torch.no_grad():
        policy.action_net.weight[:, width:] += 0.5  # the descent's output layer
    after = policy.predict(obs.numpy(), deterministic=True)[0]
    np.testing.assert_array_equal(after[HOVER], before[HOVER])
    assert np.all(np.abs(after[DESCENT] - before[DESCENT]).max(axis=1) > 1e-4)
    # both manoeuvres train the shared hidden layers; each only its own output weights
    policy.zero_grad()
    dist = policy.get_distribution(obs[HOVER])
    dist.distribution.mean.sum().backward()
    grad = policy.action_net.weight.grad
    assert grad[:, :width].abs().sum() > 0 and not grad[:, width:].any()
    assert all(p.grad.abs().sum() > 0 for p in policy.mlp_extractor.policy_net.parameters())


def test_a_run_with_an_output_layer_per_manoeuvre_flies_the_same_everywhere(
        tmp_path: Path) -> None:
    from jsbsim_mxs.deploy.export import random_observations
    from jsbsim_mxs.evaluation.lockstep import DeterministicPolicy
    from jsbsim_mxs.policy import load_policy

    run = tmp_path / "run"
    assert main(["train", "--preset", "G", "--seed", "2", "--steps", "512", "--no-progress",
                 "--no-eval", "--set", "ppo.n_steps=256", "--set", "policy.actor=per_manoeuvre",
                 "--set", "normalize.obs=true", "--out", str(run)]) == 0
    text = (run / "config.toml").read_text()
    assert 'actor = "per_manoeuvre"' in text and "critic" not in text
    model = runs.load_model(run)
    cfg = runs.load_config(run)
    env = cfg.make_env()
    from jsbsim_mxs.deploy.export import observation_layout

    obs = np.concatenate([np.stack([env.reset(seed=s)[0] for s in range(4)]),
                          random_observations(observation_layout(cfg.env_kwargs()), 200)])
    want = model.predict(obs, deterministic=True)[0]
    hot = obs[:, -2:].argmax(axis=1)
    assert set(hot) == {0, 1}
    np.testing.assert_allclose(DeterministicPolicy(model).actions(obs), want, atol=1e-6)
    out = tmp_path / "x"
    assert main(["export", str(run), "--out", str(out)]) == 0
    spec = __import__("json").loads((out / "policy.json").read_text())
    assert spec["network"]["heads"]["count"] == 2
    for backend in ("numpy", "onnxruntime", "c"):
        got = load_policy(out, backend=backend).predict(obs)[0]
        np.testing.assert_allclose(got, want, atol=1e-5, err_msg=backend)
    # the same network with the descent's output layer changed flies the hover alike
    policy = load_policy(out)
    flipped = obs.copy()
    flipped[:, -2:] = flipped[:, -2:][:, ::-1]
    assert not np.allclose(policy.predict(flipped)[0], want, atol=1e-3)
