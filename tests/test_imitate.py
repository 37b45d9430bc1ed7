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
    env = load_preset("spin-recipe").make_env()
    _, info = env.reset(seed=5)
    direction = math.copysign(1.0, env.sim.state()[12])
    act = DEMONSTRATORS["standard_recovery"].start(env)
    for k in range(50):  # across the switch from opposite rudder to the pull at 0.3 s
        a = act(info)
        assert np.array_equal(a, standard_recovery(k * 0.01, direction, info["elevator"])), k
        assert a[3] == (direction * math.radians(30.0) if k < 30 else 0.0)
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
        act, done = DEMONSTRATORS["powered_recovery"].start(env), False
        while not done:
            a = act(info)
            xs.append(obs)
            ys.append(a)
            obs, _, terminated, truncated, info = env.step(a)
            done = terminated or truncated
    return np.asarray(xs, np.float32), np.asarray(ys, np.float32)


def test_pretrain_fits_actor_and_critic_and_is_seeded() -> None:
    cfg = load_preset("spin-recipe").with_overrides(
        {**SMALL, "train.imitate_episodes": 6, "train.imitate_rounds": 0})
    model = _model(cfg)
    log_std = model.policy.log_std.detach().clone()
    env = cfg.make_env()
    x, y = _flights(env, (11, 12))  # held out: starts the pretraining does not fly
    before = _spread(model, x, y)
    lines: list[str] = []
    record = imitate.pretrain(model, cfg, seed=0, log=lines.append)
    after = _spread(model, x, y)
    assert after < 0.4 * before, (before, after)  # measured: 0.308 -> 0.026
    # The critic: fitted to the returns of the policy's own noisy flights (a fresh critic,
    # near 0 against returns of about 10..200, explains none of their variance).
    assert record["critic_explained_variance"] > 0.5, record  # measured: 0.98
    assert torch.equal(model.policy.log_std, log_std)
    assert record["demonstrator"] == "powered_recovery" and len(record["rounds_success"]) == 1
    assert record["first_episode_seed"] == imitate.SEED_BASE
    assert len(lines) == 2 and "round 0 of 0: the demonstrator succeeds in 6 of 6" in lines[0]
    again = _model(cfg)
    assert imitate.pretrain(again, cfg, seed=0, log=lambda _: None) == record
    assert all(torch.equal(v, again.policy.state_dict()[k])
               for k, v in model.policy.state_dict().items())


def test_a_run_records_its_imitation(tmp_path: Path) -> None:
    out = tmp_path / "run"
    args = ["train", "--preset", "spin-recipe", "--steps", "64", "--no-progress", "--no-eval",
            "--out", str(out)] + [f"--set={k}={v}" for k, v in SMALL.items()]
    assert main(args) == 0
    meta = json.loads((out / "metadata.json").read_text())
    assert meta["imitate"]["episodes"] == 2 and meta["imitate"]["rounds"] == 1
    text = (out / "config.toml").read_text()
    assert 'imitate = "powered_recovery"' in text and "imitate_rounds = 1" in text
    assert "imitate" not in load_preset("spin").to_toml()  # written only when set


@pytest.mark.parametrize(("setting", "words"), [
    (["--preset", "E"], "demonstrates spin_recovery on MXS6-v0"),
    (["--preset", "spin-recipe", "--set", "train.init_from=x"], "choose one"),
    (["--preset", "spin-recipe", "--set", "normalize.obs=true"], "[normalize]"),
    (["--preset", "spin-recipe", "--set", "train.imitate=nope"], "train.imitate"),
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
    cfg = load_preset("spin-recipe").with_overrides(SMALL)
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


@pytest.mark.parametrize(("schedule", "factor"), [("constant", 1.0), ("linear", 0.25)])
def test_imitate_keep_adds_its_weight_times_the_imitation_gradient(
        tmp_path: Path, schedule: str, factor: float) -> None:
    # "linear": λ times SB3's remaining progress, here a quarter of the run left.
    weight = 0.7
    cfg = load_preset("spin-recipe").with_overrides({
        **SMALL, "train.imitate_keep": weight, "train.imitate_keep_schedule": schedule})
    model = _model(cfg)
    model._current_progress_remaining = 0.25
    imitate.pretrain(model, cfg, seed=0, log=lambda _: None, out=tmp_path)
    with np.load(tmp_path / imitate.DATASET) as data:
        x, y = torch.as_tensor(data["states"]), torch.as_tensor(data["labels"])
    assert len(x) == len(y) > 100  # two demonstrated and two own episodes (1,815 states)
    imitate.keep(model, cfg, tmp_path)
    imitate.keep(model, cfg, tmp_path)  # once per model: a second call adds nothing
    params = dict(model.policy.named_parameters())
    # The minibatch keep's hook will draw (torch's generator at seed 3), its gradient by hand,
    # before the step moves the weights.
    torch.manual_seed(3)
    idx = torch.randint(len(x), (64,))
    model.policy.optimizer.zero_grad()
    scale = torch.as_tensor(model.action_space.high)
    mean = model.policy.get_distribution(x[idx]).distribution.mean
    (((mean - y[idx]) / scale) ** 2).mean().backward()
    expected = {k: p.grad.clone() for k, p in params.items() if p.grad is not None}
    seen: list[dict[str, torch.Tensor]] = []
    model.policy.optimizer.register_step_pre_hook(  # after keep's: the gradient Adam is given
        lambda *_: seen.append({k: p.grad.clone() for k, p in params.items()
                                if p.grad is not None}))
    model.policy.optimizer.zero_grad()
    torch.manual_seed(3)
    model.policy.optimizer.step()
    actor = [k for k in params if not k.startswith(("mlp_extractor.value_net.", "value_net."))]
    assert len(seen) == 1 and set(seen[0]) == set(expected) == set(actor) - {"log_std"}
    for k in seen[0]:
        want = factor * weight * expected[k]  # to float32's rounding of the tensor's scale
        assert torch.allclose(seen[0][k], want, rtol=1e-5,
                              atol=1e-5 * float(want.abs().max())), k


def test_a_run_keeps_its_imitation_data_and_resumes_with_it(tmp_path: Path,
                                                             capsys: pytest.CaptureFixture
                                                             ) -> None:
    out = tmp_path / "run"
    args = ["train", "--preset", "spin-recipe", "--steps", "64", "--no-progress", "--no-eval",
            "--out", str(out), "--set=train.imitate_keep=0.5"]
    assert main(args + [f"--set={k}={v}" for k, v in SMALL.items()]) == 0
    assert (out / imitate.DATASET).is_file()
    assert "imitate_keep = 0.5" in (out / "config.toml").read_text()
    assert main(["train", "--resume", str(out), "--steps", "1024", "--no-progress"]) == 0
    (out / imitate.DATASET).unlink()
    capsys.readouterr()
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    assert main(["train", "--resume", str(out), "--steps", "1536", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert imitate.DATASET in err and "train.imitate_keep" in err and "Traceback" not in err
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before
    bad = tmp_path / "bad"
    assert main(["train", "--preset", "spin", "--steps", "64", "--no-progress", "--out",
                 str(bad), "--set=train.imitate_keep=1"]) == 2
    assert "needs train.imitate" in capsys.readouterr().err and not bad.exists()
    assert main(["train", "--preset", "spin-recipe", "--steps", "64", "--no-progress",
                 "--out", str(bad), "--set=train.imitate_keep=0",
                 "--set=train.imitate_keep_schedule=linear"]) == 2
    assert "needs train.imitate_keep > 0" in capsys.readouterr().err and not bad.exists()
    assert main(["train", "--preset", "spin", "--steps", "64", "--no-progress", "--out",
                 str(bad), "--set=train.imitate_keep_schedule=linear"]) == 2  # no imitation
    assert "needs train.imitate_keep > 0" in capsys.readouterr().err and not bad.exists()
