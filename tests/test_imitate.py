"""train.imitate: DAgger from a demonstrator before PPO (jsbsim_mxs.training.imitate). Checked
against what it claims: the demonstrator is the standard recovery of jsbsim_mxs.flight.spin, timed
from the start and turned against the spin; the fitted actor's mean action comes closer to the
demonstrator's on states it did not train on; the critic moves towards the returns; log_std is
untouched; the same seed gives the same weights; the run records what it did; and a run it
cannot apply to is refused naming the key, with nothing written."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import torch

from jsbsim_mxs.cli import main
from jsbsim_mxs.flight.demonstrators import DEMONSTRATORS
from jsbsim_mxs.flight.spin import standard_recovery
from jsbsim_mxs.training import algorithms, imitate
from jsbsim_mxs.training.config import load_preset

SMALL = {"train.imitate_episodes": 2, "train.imitate_rounds": 1, "ppo.n_steps": 64,
         "ppo.batch_size": 64}


def _model(cfg, seed: int = 0):
    return algorithms.build_model("PPO", cfg.make_env(), cfg.algo_kwargs(), seed=seed,
                                  tensorboard_log=None)


def test_the_demonstrator_is_the_standard_recovery_against_the_spin() -> None:
    env = load_preset("spin-imitate").make_env()
    _, info = env.reset(seed=5)
    direction = math.copysign(1.0, env.sim.state()[12])
    act = DEMONSTRATORS["standard_recovery"].start(env)
    for k in range(80):  # across the switch from opposite rudder to the pull at 0.5 s
        a = act(info)
        assert np.array_equal(a, standard_recovery(k * 0.01, direction, info["elevator"])), k
        assert a[3] == (direction * math.radians(30.0) if k < 50 else 0.0)
        _, _, terminated, truncated, info = env.step(a)
        assert not (terminated or truncated)


def _spread(model, x: np.ndarray, y: np.ndarray) -> float:
    with torch.no_grad():
        mean = model.policy.get_distribution(torch.as_tensor(x)).distribution.mean.numpy()
    return float(np.mean(((mean - y) / model.action_space.high) ** 2))


def _flights(env, seeds: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
    """States and actions of the demonstrator's flights from `seeds`' starts."""
    xs, ys = [], []
    for seed in seeds:
        obs, info = env.reset(seed=seed)
        act, done = DEMONSTRATORS["standard_recovery"].start(env), False
        while not done:
            a = act(info)
            xs.append(obs)
            ys.append(a)
            obs, _, terminated, truncated, info = env.step(a)
            done = terminated or truncated
    return np.asarray(xs, np.float32), np.asarray(ys, np.float32)


def test_pretrain_fits_actor_and_critic_and_is_seeded() -> None:
    cfg = load_preset("spin-imitate").with_overrides(
        {**SMALL, "train.imitate_episodes": 6, "train.imitate_rounds": 0})
    model = _model(cfg)
    log_std = model.policy.log_std.detach().clone()
    env = cfg.make_env()
    x, y = _flights(env, (11, 12))  # held out: starts the pretraining does not fly
    before = _spread(model, x, y)
    lines: list[str] = []
    record = imitate.pretrain(model, cfg, seed=0, log=lines.append)
    after = _spread(model, x, y)
    assert after < 0.4 * before, (before, after)  # measured: 0.072 -> 0.021
    # The critic: fitted to the returns of the policy's own noisy flights (a fresh critic,
    # near 0 against returns of about 10..200, explains none of their variance).
    assert record["critic_explained_variance"] > 0.5, record  # measured: 0.69
    assert torch.equal(model.policy.log_std, log_std)
    assert record["demonstrator"] == "standard_recovery" and len(record["rounds_success"]) == 1
    assert record["first_episode_seed"] == imitate.SEED_BASE
    assert len(lines) == 2 and "round 0 of 0: the demonstrator succeeds in 6 of 6" in lines[0]
    again = _model(cfg)
    assert imitate.pretrain(again, cfg, seed=0, log=lambda _: None) == record
    assert all(torch.equal(v, again.policy.state_dict()[k])
               for k, v in model.policy.state_dict().items())


def test_a_run_records_its_imitation(tmp_path: Path) -> None:
    out = tmp_path / "run"
    args = ["train", "--preset", "spin-imitate", "--steps", "64", "--no-progress", "--no-eval",
            "--out", str(out)] + [f"--set={k}={v}" for k, v in SMALL.items()]
    assert main(args) == 0
    meta = json.loads((out / "metadata.json").read_text())
    assert meta["imitate"]["episodes"] == 2 and meta["imitate"]["rounds"] == 1
    text = (out / "config.toml").read_text()
    assert 'imitate = "standard_recovery"' in text and "imitate_rounds = 1" in text
    assert "imitate" not in load_preset("spin").to_toml()  # written only when set


@pytest.mark.parametrize(("setting", "words"), [
    (["--preset", "E"], "demonstrates spin_recovery on MXS6-v0"),
    (["--preset", "spin-imitate", "--set", "train.init_from=x"], "choose one"),
    (["--preset", "spin-imitate", "--set", "normalize.obs=true"], "[normalize]"),
    (["--preset", "spin-imitate", "--set", "train.imitate=nope"], "train.imitate"),
])
def test_refused_runs_name_the_key(setting: list[str], words: str, tmp_path: Path,
                                   capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "bad"
    args = ["train", *setting, "--steps", "64", "--no-progress", "--out", str(out)]
    if setting[1] == "E":
        args += ["--set", "train.imitate=standard_recovery"]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert words in err and "Traceback" not in err, err
    assert not out.exists()


def test_a_stop_request_interrupts_the_imitation_at_the_next_episode_or_pass() -> None:
    cfg = load_preset("spin-imitate").with_overrides(SMALL)
    model = _model(cfg)
    before = {k: v.clone() for k, v in model.policy.state_dict().items()}
    calls = [0]

    def stop() -> bool:  # true from the third check on: inside the first round's fit
        calls[0] += 1
        return calls[0] > 3

    with pytest.raises(KeyboardInterrupt):
        imitate.pretrain(model, cfg, seed=0, log=lambda _: None, stop=stop)
    assert calls[0] == 4  # two episodes flown, one pass fitted (below), then it stopped
    assert any(not torch.equal(v, before[k]) for k, v in model.policy.state_dict().items())
