"""Registered ids (one per manoeuvre, one per preset) and the rl-zoo3 hyperparameter file."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import jsbsim_mxs
from jsbsim_mxs.training.config import (
    ENV_IDS_FILE,
    PRESETS,
    PUBLISHED_PRESETS,
    RL_ZOO3_FILE,
    env_ids_json,
    load_preset,
    preset_env_id,
    rl_zoo3_unsupported,
    rl_zoo3_yaml,
)

REPO = Path(__file__).resolve().parent.parent


@pytest.mark.parametrize("manoeuvre", list(jsbsim_mxs.MANOEUVRE_IDS))
def test_one_id_per_manoeuvre(manoeuvre: str) -> None:
    env = gym.make(f"jsbsim_mxs/{jsbsim_mxs.MANOEUVRE_IDS[manoeuvre]}-v0")
    _, info = env.reset(seed=0)
    assert info["manoeuvre"] == manoeuvre and env.spec.max_episode_steps is None
    assert env.observation_space.shape == (13,)
    env.close()


@pytest.mark.parametrize("name", PRESETS)
def test_one_id_per_preset_with_its_env_settings(name: str) -> None:
    cfg = load_preset(name)
    kwargs = cfg.env_kwargs()
    spec = gym.spec(preset_env_id(name))
    assert spec.kwargs == kwargs and spec.max_episode_steps is None  # the env's max_steps ends
    env = gym.make(preset_env_id(name))  # no kwargs: what rl-zoo3's evaluation env does
    obs, _ = env.reset(seed=0)
    n = ((7 if kwargs["reduced_observation"] else 13) + len(kwargs.get("manoeuvres", ()))
         + ((3 if cfg.env["six_dof"] else 2) if kwargs.get("air_data") else 0)  # 6-DoF: beta
         + bool(kwargs.get("observe_elevator")))
    assert obs.shape == env.observation_space.shape == (n,)
    env.close()


@pytest.mark.parametrize("env_id", ["jsbsim_mxs/Climb-v0", preset_env_id("E")])
def test_an_id_honours_max_steps(env_id: str) -> None:
    # No registered TimeLimit cuts the episode before the env's own max_steps does.
    env = gym.make(env_id, max_steps=1200, x_lim=1000.0)
    _, info = env.reset(seed=0)
    hold = np.array([0.0, info["throttle"]], dtype=np.float32)  # trim throttle, elevator held
    steps, done = 0, False
    while not done:
        _, _, terminated, truncated, info = env.step(hold)
        steps += 1
        done = terminated or truncated
    assert steps == 1200 and truncated and info.get("end_reason", "max_steps") == "max_steps"
    env.close()


def test_rl_zoo3_file_matches_the_presets() -> None:
    yaml = pytest.importorskip("yaml")
    assert RL_ZOO3_FILE.read_text(encoding="utf-8") == rl_zoo3_yaml(), (
        "stale: run python tools/preset_files.py")
    table = yaml.safe_load(RL_ZOO3_FILE.read_text(encoding="utf-8"))
    expressible = [p for p in PRESETS if not rl_zoo3_unsupported(load_preset(p))]
    assert set(PUBLISHED_PRESETS) <= set(expressible)
    assert {"A-recipe", "B-recipe", "C-recipe", "D-recipe"} <= set(expressible)
    assert sorted(table) == sorted(preset_env_id(p) for p in expressible)
    for name in expressible:
        cfg, entry = load_preset(name), table[preset_env_id(name)]
        assert entry["n_timesteps"] == cfg.train["timesteps"]
        assert entry["policy"] == "MlpPolicy"
        for key, value in cfg.ppo.items():
            if key == "learning_rate" and cfg.train["lr_schedule"] == "linear":
                value = f"lin_{value!r}"
            assert entry[key] == value, (name, key)
        layers = [cfg.policy["width"]] * cfg.policy["depth"]
        assert f"pi={layers}" in entry["policy_kwargs"]
    # a setting only this package's trainer applies keeps a preset out of the file
    clipped = load_preset("E").with_overrides({"train.grad_clip": "per_network"})
    assert rl_zoo3_unsupported(clipped) == ["train.grad_clip = 'per_network'"]


@pytest.mark.skipif(importlib.util.find_spec("rl_zoo3") is None,
                    reason="rl_zoo3 is not installed (pip install -e '.[zoo]')")
def test_rl_zoo3_trains_and_evaluates_a_preset(tmp_path: Path) -> None:
    # A few thousand steps with an evaluation env made from the id alone (it crashed on the
    # observation shape when that env got the defaults).
    cmd = [sys.executable, "-m", "rl_zoo3.train", "--algo", "ppo", "--env",
           preset_env_id("E"), "-n", "1024", "--gym-packages", "jsbsim_mxs",
           "-conf", str(RL_ZOO3_FILE), "-f", str(tmp_path), "--seed", "0",
           "--eval-freq", "512", "--eval-episodes", "1", "--n-eval-envs", "1",
           "-params", "n_steps:256", "--log-interval", "-1"]
    proc = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=600,
                          env={**os.environ, "PYTHONPATH": str(REPO)})
    assert proc.returncode == 0, proc.stderr[-3000:]
    folder = tmp_path / "ppo" / "jsbsim_mxs-RunE-v0_1"
    assert (folder / "jsbsim_mxs-RunE-v0.zip").is_file()
    assert (folder / "evaluations.npz").is_file()  # the evaluation env ran


def test_the_registered_ids_file_matches_the_presets() -> None:
    # The package registers the preset ids from this file, without the training code.
    assert ENV_IDS_FILE.read_text(encoding="utf-8") == env_ids_json(), (
        "stale: run python tools/preset_files.py")
