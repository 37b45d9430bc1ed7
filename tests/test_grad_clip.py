"""train.grad_clip = "per_network": PPO's gradient clipped to ppo.max_grad_norm in the actor and
the critic separately. Checked against what it claims: a critic gradient a thousand times the
bound no longer shrinks the actor's step, each network's gradient ends at most max_grad_norm
(exactly it where it was above), SB3's global clip would have scaled the actor by the total
norm, and a run with it trains, resumes with the clip restored, and is refused for SAC."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from jsbsim_mxs.cli import main
from jsbsim_mxs.training import algorithms, runs
from jsbsim_mxs.training.config import ConfigError, load_preset


def _model(preset: str, **overrides: object):
    cfg = load_preset(preset).with_overrides(dict(overrides))
    return algorithms.build_model("PPO", cfg.make_env(), cfg.algo_kwargs(), seed=0,
                                  tensorboard_log=None)


def _split(model) -> tuple[list[torch.nn.Parameter], list[torch.nn.Parameter]]:
    named = list(model.policy.named_parameters())
    critic = [p for n, p in named if "value_net" in n]
    return [p for n, p in named if "value_net" not in n], critic


def _set_grads(params: list[torch.nn.Parameter], norm: float, seed: int) -> None:
    g = torch.Generator().manual_seed(seed)
    grads = [torch.randn(p.shape, generator=g) for p in params]
    total = torch.sqrt(sum((x ** 2).sum() for x in grads))
    for p, x in zip(params, grads, strict=True):
        p.grad = x * (norm / total)


def _norm(params: list[torch.nn.Parameter]) -> float:
    return float(torch.sqrt(sum((p.grad ** 2).sum() for p in params)))


@pytest.mark.parametrize("preset, overrides", [
    ("E", {}),  # MlpPolicy
    ("F", {"policy.critic": "per_manoeuvre", "policy.actor": "per_manoeuvre"}),
])
def test_each_network_is_clipped_by_its_own_norm(preset: str, overrides: dict) -> None:
    model = _model(preset, **overrides)
    actor, critic = _split(model)
    assert {id(p) for p in actor} | {id(p) for p in critic} == \
        {id(p) for p in model.policy.parameters()}
    assert any(p is model.policy.log_std for p in actor)
    bound = float(model.max_grad_norm)  # 0.5, as published

    # SB3's own clip, over every parameter: the actor's 0.1 shrinks by 500 / 0.5
    _set_grads(actor, 0.1, 1)
    _set_grads(critic, 500.0, 2)
    torch.nn.utils.clip_grad_norm_(model.policy.parameters(), bound)
    np.testing.assert_allclose(_norm(actor), 0.1 * bound / np.hypot(0.1, 500.0), rtol=1e-4)

    algorithms.clip_per_network(model, bound)
    algorithms.clip_per_network(model, bound)  # once per model, however often called
    assert model.max_grad_norm == float("inf")
    for actor_norm in (0.1, 3.0):
        _set_grads(actor, actor_norm, 1)
        _set_grads(critic, 500.0, 2)
        before = [p.grad.clone() for p in actor]
        # SB3's step: its clip (now a factor of exactly 1), then the optimiser's
        torch.nn.utils.clip_grad_norm_(model.policy.parameters(), model.max_grad_norm)
        model.policy.optimizer.step()
        np.testing.assert_allclose(_norm(critic), bound, rtol=1e-5)
        np.testing.assert_allclose(_norm(actor), min(actor_norm, bound), rtol=1e-5)
        if actor_norm < bound:  # below the bound the actor's gradient is left as it was
            for p, b in zip(actor, before, strict=True):
                assert torch.equal(p.grad, b)


def test_a_run_with_it_trains_resumes_and_sac_refuses_it(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from jsbsim_mxs.training import session

    calls = []
    monkeypatch.setattr(session, "clip_per_network", lambda model, bound: calls.append(bound)
                        or algorithms.clip_per_network(model, bound))
    run = tmp_path / "E"
    args = ["--preset", "E", "--steps", "512", "--checkpoint-every", "256", "--no-progress",
            "--no-eval", "--set", "ppo.n_steps=256", "--set", "train.grad_clip=per_network"]
    assert main(["train", *args, "--out", str(run)]) == 0
    assert 'grad_clip = "per_network"' in (run / "config.toml").read_text()
    assert "grad_clip" not in load_preset("E").to_toml()  # the default is not written
    first = runs.load_model(run)
    assert first.max_grad_norm == float("inf")  # SB3's own clip is off in the saved model
    assert main(["train", "--resume", str(run), "--steps", "768", "--no-progress",
                 "--no-eval"]) == 0
    assert calls == [0.5, 0.5]  # the new run and its resume, each with ppo.max_grad_norm
    resumed = runs.load_model(run)
    assert not all(torch.equal(a, b) for a, b in zip(
        first.policy.parameters(), resumed.policy.parameters(), strict=True))
    with pytest.raises(ConfigError, match=r"train\.grad_clip"):
        load_preset("E").with_overrides({"train.algo": "SAC",
                                         "train.grad_clip": "per_network"})
