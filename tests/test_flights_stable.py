"""Flights stay bit-identical: a fixed set of seeded flights and short trainings, compared with
values recorded before a refactoring.

(a) Every published preset, recipe and wind/robust preset's env (and a few env configs no preset
uses: a trim start, the actuator, a steady wind with a gust, a fixed airframe and latency, the
outdoor condition) flies seeded episodes of seeded random actions; a SHA-256 of each config's
states, observations, rewards and endings must equal the recorded one. (b) A few very short
trainings through the real CLI (a published preset, the fast path with eight envs, recipes with
normalisation and per-manoeuvre heads) must end with the recorded terminal reward of their
deterministic evaluation flight, to the last digit (training runs on the reproducible kernels,
jsbsim_mxs.training.kernels, which tests/conftest.py selects).

The values hold on one set of versions (JSBSim, NumPy, torch, SB3, Gymnasium); the golden file
says which. A change that is meant to change flights (new physics, a new default, another
version) regenerates them deliberately, from the repository root:

    PYTHONPATH=$PWD python tests/test_flights_stable.py   # rewrites tests/data/flights_stable.json

and says so in its commit message. A refactoring must never need that.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

GOLDEN = Path(__file__).resolve().parent / "data" / "flights_stable.json"

# The presets whose envs are flown: every published run, recipe, wind and robust preset, 6-DoF
# roll. A fixed list, so a new preset does not change this test (add it with its golden value).
PRESETS = ("A", "A-recipe", "A-robust", "A-wind", "B", "B-recipe", "C", "C-moderate",
           "C-recipe", "C-robust", "C-wind", "D", "D-recipe", "E", "E-fast", "E-robust",
           "E-wind", "F", "F-recipe", "G", "G-recipe", "roll", "roll-recipe")
# Env configs no preset flies, for the options the presets leave at their defaults.
EXTRA_ENVS: dict[str, dict[str, Any]] = {
    "trim18-actuator": {"manoeuvre": "climb", "start": "trim", "airspeed": 18.0,
                        "gamma_noise": 0.1, "actuator": True},
    "wind-gust-air-data": {"manoeuvre": "turnaround", "air_data": True, "wind": {
        "steady": {"north": -3.0, "down": 0.5},
        "gust": {"down": -2.0, "start": 0.5, "rise": 0.4, "hold": 0.2, "fall": 0.5}}},
    "airframe-latency": {"manoeuvre": "hover", "reduced_observation": True, "latency": 2,
                         "airframe": {"mass": 1.05, "cg_x": 0.005, "lift": 0.95},
                         "sensor_noise": 0.5},
    "outdoor": {"manoeuvres": ["hover", "descent"], "condition": "outdoor"},
}
FLIGHT_STEPS = 1500  # per config, episodes restarted as they end (unseeded: new draws each time)
# Trainings: (name, CLI arguments after `train`). Each is one or two PPO rollouts.
TRAININGS: dict[str, list[str]] = {
    "E-2048": ["--preset", "E", "--steps", "2048", "--seed", "0"],
    "E-fast-2048": ["--preset", "E-fast", "--steps", "2048", "--seed", "1"],
    "F-recipe-2048": ["--preset", "F-recipe", "--steps", "2048", "--seed", "2",
                      "--set", "ppo.n_steps=1024"],
    "G-recipe-2048": ["--preset", "G-recipe", "--steps", "2048", "--seed", "0",
                      "--set", "ppo.n_steps=1024", "--set", "ppo.batch_size=128"],
}


def _make_env(name: str) -> Any:
    from jsbsim_mxs.envs.env import MXSEnv
    from jsbsim_mxs.training.config import load_preset

    if name in EXTRA_ENVS:
        return MXSEnv(**EXTRA_ENVS[name])
    return load_preset(name).make_env()


def fly_hash(name: str) -> str:
    """SHA-256 of FLIGHT_STEPS steps of seeded random actions through env `name`."""
    env = _make_env(name)
    rng = np.random.default_rng(7)
    low, high = env.action_space.low, env.action_space.high
    digest = hashlib.sha256()

    def record(obs: np.ndarray, *numbers: float) -> None:
        digest.update(np.asarray(obs, np.float64).tobytes())
        digest.update(np.asarray(env.sim.state(), np.float64).tobytes())
        digest.update(np.asarray(numbers, np.float64).tobytes())

    obs, _ = env.reset(seed=3)
    record(obs)
    for _ in range(FLIGHT_STEPS):
        # Mostly nose-up elevator rate and high throttle, so episodes last some steps.
        action = rng.uniform(low + 0.3 * (high - low), high).astype(env.action_space.dtype)
        obs, reward, terminated, truncated, info = env.step(action)
        record(obs, reward, terminated, truncated)
        if terminated or truncated:
            digest.update(str(info.get("end_reason")).encode())
            obs, _ = env.reset()
            record(obs)
    env.close()
    return digest.hexdigest()


def train_and_fly(name: str, out: Path) -> dict[str, Any]:
    """Train TRAININGS[name] into `out` with the evaluation after it, as `jsbsim-mxs train`
    does: per manoeuvre, the deterministic flight's terminal and total reward and steps, and a
    SHA-256 of the evaluation's CSVs (every step of the flight)."""
    from jsbsim_mxs.cli import main

    assert main(["train", *TRAININGS[name], "--out", str(out), "--no-progress"]) == 0
    summary = json.loads((out / "eval" / "summary.json").read_text())
    result: dict[str, Any] = {
        m: {"terminal_reward": r["terminal_reward_mean"], "reward": r["episode_reward_mean"],
            "steps": r["first_episode"]["steps"]} for m, r in summary["manoeuvres"].items()}
    digest = hashlib.sha256()
    for csv in sorted((out / "eval").glob("*.csv")):
        digest.update(csv.name.encode() + csv.read_bytes())
    result["csv_sha256"] = digest.hexdigest()
    return result


def _versions() -> dict[str, str]:
    import gymnasium
    import jsbsim
    import stable_baselines3
    import torch

    return {"jsbsim": jsbsim.__version__, "numpy": np.__version__, "torch": torch.__version__,
            "stable_baselines3": stable_baselines3.__version__,
            "gymnasium": gymnasium.__version__}


def _golden() -> dict[str, Any]:
    return json.loads(GOLDEN.read_text(encoding="utf-8"))


def _why(golden: dict[str, Any]) -> str:
    now = _versions()
    changed = {k: (v, now.get(k)) for k, v in golden["versions"].items() if now.get(k) != v}
    return (f"versions changed since the recording (recorded, now): {changed}" if changed else
            "same versions as the recording: the change alters flights")


@pytest.mark.parametrize("name", [*PRESETS, *EXTRA_ENVS])
def test_env_flights_are_bit_identical(name: str) -> None:
    golden = _golden()
    assert fly_hash(name) == golden["flights"][name], _why(golden)


@pytest.mark.parametrize("name", TRAININGS)
def test_short_trainings_end_at_the_recorded_reward(name: str, tmp_path: Path) -> None:
    golden = _golden()
    assert train_and_fly(name, tmp_path / name) == golden["trainings"][name], _why(golden)


def test_the_golden_file_covers_exactly_these_cases() -> None:
    golden = _golden()
    assert sorted(golden["flights"]) == sorted([*PRESETS, *EXTRA_ENVS])
    assert sorted(golden["trainings"]) == sorted(TRAININGS)


def _record() -> None:
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        golden = {"versions": _versions(),
                  "flights": {n: fly_hash(n) for n in [*PRESETS, *EXTRA_ENVS]},
                  "trainings": {n: train_and_fly(n, Path(tmp) / n) for n in TRAININGS}}
    GOLDEN.write_text(json.dumps(golden, indent=1) + "\n", encoding="utf-8")
    print(f"wrote {GOLDEN}")


if __name__ == "__main__":
    # The kernels tests/conftest.py selects, before torch computes.
    os.environ.update({"ATEN_CPU_CAPABILITY": "default", "MKL_CBWR": "COMPATIBLE"})
    _record()
    sys.exit(0)
