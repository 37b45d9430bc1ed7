"""A 6-DoF (MXS6-v0) run exports: its 4-action controller in every form is the SB3 controller.

A roll run (`roll`, and `roll-recipe`: gSDE with tanh-squashed actions) is trained for 2048 steps
through the real CLI, exported, and each form (numpy, ONNX, the C network, and the ladder's
batched numpy policy) compared with SB3's deterministic actions on flown and random
observations, and flown through a whole episode of the roll.
"""

from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path

import numpy as np
import pytest

from jsbsim_mxs.cli import main
from jsbsim_mxs.deploy.export import observation_layout, random_observations
from jsbsim_mxs.envs.episodes import fly_episode
from jsbsim_mxs.evaluation.evaluate import load_model
from jsbsim_mxs.evaluation.lockstep import DeterministicPolicy
from jsbsim_mxs.policy import load_policy
from jsbsim_mxs.training.train import load_run_config

CC_FLAGS = ["-O2", "-std=c99", "-shared", "-fPIC", "-Wall", "-Wextra", "-pedantic", "-Werror"]


@pytest.fixture(scope="module", params=["roll", "roll-recipe"])
def run(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("runs") / request.param
    assert main(["train", "--preset", request.param, "--steps", "2048", "--seed", "1", "--out",
                 str(out), "--no-progress", "--no-eval"]) == 0
    return out


@pytest.fixture(scope="module")
def policies(run: Path, tmp_path_factory: pytest.TempPathFactory) -> dict:
    folder = tmp_path_factory.mktemp("exported") / "roll"
    assert main(["export", str(run), "--out", str(folder)]) == 0
    lib = folder.parent / "lib_roll.so"
    subprocess.run(["cc", *CC_FLAGS, "-o", str(lib), str(folder / "mxs_policy.c"), "-lm"],
                   check=True, capture_output=True, text=True)
    return {"folder": folder, "numpy": load_policy(folder, "numpy"),
            "onnxruntime": load_policy(folder, "onnxruntime"),
            "c": load_policy(folder, "c", library=lib)}


def test_the_spec_names_four_actions_and_the_full_attitude(policies: dict) -> None:
    spec = json.loads((policies["folder"] / "policy.json").read_text())
    names = [a["name"] for a in spec["action"]["entries"]]
    assert names == ["elevator_rate", "throttle", "aileron", "rudder"]
    for a in spec["action"]["entries"][2:]:
        assert a["low"] == pytest.approx(-math.radians(30.0), rel=1e-6)
        assert a["high"] == pytest.approx(math.radians(30.0), rel=1e-6)
    entries = {e["name"]: e for e in spec["observation"]["entries"]}
    assert len(entries) == 13 and "full attitude" in entries["qi"]["description"]
    assert spec["controller"]["outputs"][-2:] == ["aileron (rad)", "rudder (rad)"]
    header = (policies["folder"] / "mxs_policy.h").read_text()
    assert "#define MXS_POLICY_N_ACT 4" in header and "[3] rudder" in header


def test_every_form_gives_sb3_actions(run: Path, policies: dict) -> None:
    layout = observation_layout(load_run_config(run).env_kwargs(), six_dof=True)
    model = load_model(run)
    env = load_run_config(run).make_env()
    seen = []
    for seed in range(3):  # flown observations, sampled actions after the first episode
        obs, _ = env.reset(seed=seed)
        done = False
        while not done and len(seen) < 3000 * (seed + 1):
            seen.append(obs)
            action, _ = model.predict(obs, deterministic=seed == 0)
            obs, _, terminated, truncated, _ = env.step(action)
            done = terminated or truncated
    obs = np.concatenate([np.array(seen, np.float32), random_observations(layout, 4000, 3)])
    q = obs[-4000:, 6:10]
    assert np.allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-6) and np.abs(q[:, 0]).max() > 0.5
    reference, _ = model.predict(obs, deterministic=True)
    assert reference.shape == (len(obs), 4)
    squashed = load_run_config(run).policy.get("squash_output", False)
    spec = json.loads((policies["folder"] / "policy.json").read_text())
    assert ("tanh" in spec["network"]["output"]) == squashed
    for backend in ("numpy", "onnxruntime", "c"):
        err = float(np.abs(policies[backend].act(obs) - reference).max())
        print(f"\nroll {backend}: largest |action - SB3| {err:.1e} over {len(obs)} observations")
        assert err <= 1e-5, backend
    lockstep = DeterministicPolicy(model)
    assert lockstep.squashed == squashed
    assert float(np.abs(lockstep.actions(obs) - reference).max()) <= 1e-5


def test_every_form_flies_the_same_roll(run: Path, policies: dict) -> None:
    model = load_model(run)
    env = load_run_config(run).make_env()
    ref, ref_summary = fly_episode(model, env, seed=0)
    assert max(abs(x) for x in ref["aileron"]) > 0.0  # the lateral actions do act
    for backend in ("numpy", "onnxruntime", "c"):
        cols, summary = fly_episode(policies[backend], env, seed=0)
        assert summary["end_reason"] == ref_summary["end_reason"], backend
        assert summary["steps"] == ref_summary["steps"] > 1, backend
        err = max(float(np.abs(np.asarray(cols[k]) - np.asarray(v)).max())
                  for k, v in ref.items())
        print(f"\nroll {backend}: {summary['steps']} steps, largest trajectory difference "
              f"{err:.1e}")
        assert err <= 1e-4, backend


def test_the_layout_of_the_6dof_air_data_names_what_the_env_observes() -> None:
    from jsbsim_mxs.envs.env6 import MXS6Env

    kwargs = {"manoeuvre": "spin_recovery", "air_data": True}
    names = [e["name"] for e in observation_layout(kwargs, six_dof=True)]
    assert names == list(MXS6Env(**kwargs).observation_names)
    assert names[-3:] == ["airspeed", "alpha", "beta"]


def test_a_spin_run_with_air_data_and_the_elevator_exports_and_flies_the_same(
        tmp_path: Path) -> None:
    # The export's own check flies the env and compares every observed value with what the
    # layout names: sideslip beta included (it once had no value for it and raised KeyError).
    run, folder = tmp_path / "spin", tmp_path / "exported"
    assert main(["train", "--preset", "spin", "--steps", "256", "--seed", "1", "--out",
                 str(run), "--no-progress", "--no-eval", "--set=env.observe_elevator=true",
                 "--set=train.n_envs=1"]) == 0
    assert main(["export", str(run), "--out", str(folder), "--format", "npz"]) == 0
    spec = json.loads((folder / "policy.json").read_text())
    names = [e["name"] for e in spec["observation"]["entries"]]
    assert names[13:] == ["airspeed", "alpha", "beta", "elevator"]
    model, env = load_model(run), load_run_config(run).make_env()
    ref, ref_summary = fly_episode(model, env, seed=0)
    cols, summary = fly_episode(load_policy(folder, "numpy"), env, seed=0)
    assert summary["steps"] == ref_summary["steps"] > 1
    assert max(float(np.abs(np.asarray(cols[k]) - np.asarray(v)).max())
               for k, v in ref.items()) <= 1e-4
