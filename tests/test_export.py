"""The exported controller (ONNX, numpy, C) is the SB3 controller: open loop, closed loop, loop.

Two runs are trained for 2048 steps through the real CLI (preset E: 7-state, 2x64; preset G:
7-state + one-hot, 3x64), exported, and compared with SB3's deterministic actions.
"""

from __future__ import annotations

import hashlib
import json
import math
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import onnx
import pytest

from jsbsim_mxs.cli import main
from jsbsim_mxs.deploy.export import (
    Actor,
    ExportError,
    _check_layout,
    c_sources,
    observation_layout,
    random_observations,
)
from jsbsim_mxs.envs.env import MAX_ELEVATOR, MAX_RATE, MXSEnv
from jsbsim_mxs.evaluation.evaluate import fly_episode, load_model
from jsbsim_mxs.flight import trajectory
from jsbsim_mxs.policy import Controller, CPolicy, load_policy
from jsbsim_mxs.training.train import load_run_config

BACKENDS = ("numpy", "onnxruntime", "c")
CC_FLAGS = ["-O2", "-std=c99", "-shared", "-fPIC", "-Wall", "-Wextra", "-pedantic", "-Werror"]


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("runs")
    out = {}
    for preset in ("E", "G"):
        code = main(["train", "--preset", preset, "--steps", "2048", "--seed", "1", "--out",
                     str(root / preset), "--no-progress", "--no-eval"])
        assert code == 0
        out[preset] = root / preset
    return out


@pytest.fixture(scope="module")
def exported(runs: dict[str, Path], tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("exported")
    for preset, run in runs.items():
        assert main(["export", str(run), "--out", str(root / preset)]) == 0
    return {p: root / p for p in runs}


def _compile(folder: Path, tmp: Path) -> Path:
    lib = tmp / f"lib_{folder.name}.so"
    subprocess.run(["cc", *CC_FLAGS, "-o", str(lib), str(folder / "mxs_policy.c"), "-lm"],
                   check=True, capture_output=True, text=True)
    return lib


@pytest.fixture(scope="module")
def policies(exported: dict[str, Path], tmp_path_factory: pytest.TempPathFactory) -> dict:
    """Every backend of every export; the C one built here with cc -O2 -std=c99 (warnings fail)."""
    tmp = tmp_path_factory.mktemp("lib")
    out = {}
    for preset, folder in exported.items():
        out[preset] = {"numpy": load_policy(folder, "numpy"),
                       "onnxruntime": load_policy(folder, "onnxruntime"),
                       "c": load_policy(folder, "c", library=_compile(folder, tmp))}
    return out


def _flight_observations(run: Path, n: int) -> np.ndarray:
    """Observations from real flights: deterministic first, then sampled actions (both
    manoeuvres, alternating, for the multi run)."""
    model = load_model(run)
    env = MXSEnv(**load_run_config(run).env_kwargs())
    seen: list[np.ndarray] = []
    seed = 0
    while len(seen) < n:
        obs, _ = env.reset(seed=seed)
        done = False
        while not done:
            seen.append(obs)
            action, _ = model.predict(obs, deterministic=seed < len(env.manoeuvre_names))
            obs, _, terminated, truncated, _ = env.step(action)
            done = terminated or truncated
        seed += 1
    return np.array(seen[:n], np.float32)


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_export_writes_every_file(runs: dict[str, Path], exported: dict[str, Path]) -> None:
    for preset, layers, hot in (("E", [7, 64, 64, 2], []),
                                ("G", [9, 64, 64, 64, 2], ["hover", "descent"])):
        folder = exported[preset]
        assert sorted(p.name for p in folder.iterdir()) == [
            "mxs_policy.c", "mxs_policy.h", "policy.json", "policy.npz", "policy.onnx"]
        spec = json.loads((folder / "policy.json").read_text())
        assert spec["files"] == {n: _sha(folder / n) for n in spec["files"]}
        assert set(spec["files"]) == {"policy.onnx", "policy.npz", "mxs_policy.h", "mxs_policy.c"}
        assert spec["network"]["layers"] == layers and spec["network"]["activation"] == "tanh"
        assert spec["observation"]["one_hot"] == hot
        names = [e["name"] for e in spec["observation"]["entries"]]
        assert names == ["x", "z", "u", "w", "qj", "qw", "q"] + [f"is_{m}" for m in hot]
        assert spec["controller"]["control_period_s"] == 0.01
        assert spec["controller"]["elevator_limit_rad"] == math.radians(30)
        assert spec["controller"]["rate_limit_rad_s"] == math.radians(60)
        meta = json.loads((runs[preset] / "metadata.json").read_text())
        prov = spec["provenance"]
        assert prov["preset"] == preset and prov["run"] == str(runs[preset].resolve())
        assert prov["fits_sha256"] == meta["fits_sha256"]
        assert prov["run_git_commit"] == meta["git_commit"]
        assert prov["model_sha256"] == _sha(runs[preset] / "model.zip")
        model = onnx.load(str(folder / "policy.onnx"))
        onnx.checker.check_model(model, full_check=True)
        dims = model.graph.input[0].type.tensor_type.shape.dim
        assert dims[0].dim_param and dims[1].dim_value == layers[0]  # any batch size


def test_observation_layout_is_checked_against_the_env(runs: dict[str, Path]) -> None:
    for preset, extra in (("E", {}), ("G", {}), ("E", {"air_data": True}),
                          ("G", {"air_data": True, "reduced_observation": False}),
                          ("G", {"air_data": True, "wind_estimate": 0.25}),
                          ("G", {"air_data": True, "observe_elevator": True})):
        kwargs = {**load_run_config(runs[preset]).env_kwargs(), **extra}
        env, layout = MXSEnv(**kwargs), observation_layout(kwargs)
        _check_layout(env, layout)
        names = [e["name"] for e in layout]
        if extra.get("air_data"):  # airspeed and alpha after the state, before any one-hot
            tail = (["airspeed", "alpha"] + ["wind_north", "wind_down"] * bool(extra.get(
                "wind_estimate")) + ["elevator"] * bool(extra.get("observe_elevator"))
                + (["is_hover", "is_descent"] if preset == "G" else []))
            assert names[-len(tail):] == tail
        for i, j in ((0, 1), (2, 3), (4, 5), (len(layout) - 2, len(layout) - 1)):
            swapped = [dict(e) for e in layout]
            swapped[i]["name"], swapped[j]["name"] = layout[j]["name"], layout[i]["name"]
            with pytest.raises(ExportError,
                               match=r"update jsbsim_mxs\.deploy\.export\.observation_layout"):
                _check_layout(env, swapped)


def test_export_is_byte_stable(runs: dict[str, Path], exported: dict[str, Path],
                               tmp_path: Path) -> None:
    again = tmp_path / "again"
    assert main(["export", str(runs["E"]), "--out", str(again)]) == 0
    for path in exported["E"].iterdir():
        assert (again / path.name).read_bytes() == path.read_bytes(), path.name


@pytest.mark.parametrize("preset", ["E", "G"])
def test_every_form_gives_sb3_actions_on_10000_observations(
        preset: str, runs: dict[str, Path], policies: dict) -> None:
    run = runs[preset]
    layout = observation_layout(load_run_config(run).env_kwargs())
    obs = np.concatenate([_flight_observations(run, 5000),
                          random_observations(layout, 5000, seed=7)])
    assert obs.shape[0] == 10_000
    if preset == "G":  # both manoeuvres' one-hot
        assert {tuple(r) for r in obs[:, -2:]} == {(1.0, 0.0), (0.0, 1.0)}
    reference, _ = load_model(run).predict(obs, deterministic=True)  # SB3 clamps to the box
    box = policies[preset]["numpy"].action_space
    saturated = (reference == box.low) | (reference == box.high)
    assert saturated.any() and not saturated.all()  # the clamp is exercised, and so is the net
    for backend in BACKENDS:
        actions = policies[preset][backend].act(obs)
        assert actions.shape == (10_000, 2) and actions.dtype == np.float32
        err = float(np.abs(actions - reference).max())
        print(f"{preset} {backend}: largest |action - SB3| {err:.1e}")  # docs/EXPORT.md
        assert err <= 1e-5, f"{backend}: {err:.2e}"
        single = policies[preset][backend].predict(obs[123], deterministic=True)[0]
        assert single.shape == (2,) and np.abs(single - reference[123]).max() <= 1e-5


@pytest.mark.parametrize("preset", ["E", "G"])
def test_every_form_flies_the_same_episode(preset: str, runs: dict[str, Path],
                                           policies: dict) -> None:
    run = runs[preset]
    model = load_model(run)
    env = MXSEnv(**load_run_config(run).env_kwargs())
    for manoeuvre in env.manoeuvre_names:
        options = {"manoeuvre": manoeuvre} if env.multi else None
        ref, ref_summary = fly_episode(model, env, seed=0, options=options)
        for backend in BACKENDS:
            cols, summary = fly_episode(policies[preset][backend], env, seed=0, options=options)
            assert summary["end_reason"] == ref_summary["end_reason"], backend
            assert summary["steps"] == ref_summary["steps"] > 1, backend
            errs = {key: float(np.abs(np.asarray(cols[key]) - np.asarray(values)).max())
                    for key, values in ref.items()}
            print(f"{preset} {backend} {manoeuvre}: largest trajectory difference "
                  f"{max(errs.values()):.1e}")  # docs/EXPORT.md
            for key, err in errs.items():
                assert err <= 1e-4, f"{backend} {manoeuvre} {key}: {err:.2e}"


def test_controllers_integrate_the_elevator_as_the_env_does(runs: dict[str, Path],
                                                            policies: dict) -> None:
    run = runs["G"]
    env = MXSEnv(**load_run_config(run).env_kwargs())
    for backend in ("c", "numpy"):  # mxs_controller_step through ctypes, and the Python one
        for manoeuvre in env.manoeuvre_names:
            obs, info = env.reset(seed=0, options={"manoeuvre": manoeuvre})
            ctl = policies["G"][backend].controller()
            ctl.reset(info["elevator"])
            done, steps = False, 0
            while not done:
                elevator, rate, throttle = ctl.step(obs)
                obs, _, terminated, truncated, info = env.step(np.array([rate, throttle]))
                assert info["elevator"] == elevator and info["throttle"] == throttle
                done, steps = terminated or truncated, steps + 1
            assert steps > 1


def test_controllers_clamp_and_hold(exported: dict[str, Path], tmp_path: Path) -> None:
    """A network whose action is (obs[0], obs[1]) drives the C and Python loops into every
    limit; both must follow the env's loop exactly."""
    spec = json.loads((exported["E"] / "policy.json").read_text())
    eye = np.zeros((4, 7), np.float32)
    eye[0, 0], eye[1, 0], eye[2, 1], eye[3, 1] = 1.0, -1.0, 1.0, -1.0
    pick = np.array([[1, -1, 0, 0], [0, 0, 1, -1]], np.float32)  # relu(x) - relu(-x) = x
    low, high = np.array([-MAX_RATE, 0.0], np.float32), np.array([MAX_RATE, 1.0], np.float32)
    actor = Actor("PPO", "test", [eye, pick], [np.zeros(4, np.float32), np.zeros(2, np.float32)],
                  "relu", "clamp", low, high, None, None, None, None, None, None)
    header, source = c_sources(actor, spec)
    (tmp_path / "mxs_policy.h").write_text(header)
    (tmp_path / "mxs_policy.c").write_text(source)
    c_ctl = CPolicy(tmp_path, spec, library=_compile(tmp_path, tmp_path)).controller()

    class Identity:  # the same network in numpy, for the Python loop
        def act(self, obs: np.ndarray) -> np.ndarray:
            return np.minimum(np.maximum(np.asarray(obs[:2], np.float32), low), high)

    Identity.spec = spec
    py_ctl = Controller(Identity())
    rng = np.random.default_rng(1)
    demand = np.concatenate([np.full(60, 5.0), np.full(30, -0.5), np.full(100, -5.0),
                             rng.uniform(-2.0, 2.0, 300)])
    throttle = np.concatenate([np.full(60, 1.7), np.full(130, -0.3), rng.uniform(-1, 2, 300)])
    elevator = -0.05
    c_ctl.reset(elevator)
    py_ctl.reset(elevator)
    seen = set()
    for d, t in zip(demand, throttle, strict=True):
        obs = np.zeros(7, np.float32)
        obs[0], obs[1] = d, t
        # The env's loop (MXSEnv.step), on the float32 action the network gives.
        rate = min(max(float(np.float32(min(max(d, -MAX_RATE), MAX_RATE))), -MAX_RATE), MAX_RATE)
        elevator = min(max(elevator + rate * 0.01, -MAX_ELEVATOR), MAX_ELEVATOR)
        want = (elevator, rate, min(max(float(np.float32(t)), 0.0), 1.0))
        assert c_ctl.step(obs) == want
        assert py_ctl.step(obs) == want
        seen.update(v for v in (*want, -want[0], -want[1]) if v in (MAX_ELEVATOR, MAX_RATE))
        seen.update(v for v in want[2:] if v in (0.0, 1.0))
    assert seen == {MAX_ELEVATOR, MAX_RATE, 0.0, 1.0}  # every limit was reached
    for start, held in ((2.0, MAX_ELEVATOR), (-2.0, -MAX_ELEVATOR), (0.1, 0.1)):
        c_ctl.reset(start)
        py_ctl.reset(start)
        assert c_ctl.elevator == py_ctl.elevator == held


def test_vecnormalize_is_folded_in(runs: dict[str, Path], tmp_path: Path) -> None:
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    run = tmp_path / "E-norm"
    shutil.copytree(runs["E"], run)
    kwargs = load_run_config(run).env_kwargs()
    vn = VecNormalize(DummyVecEnv([lambda: MXSEnv(**kwargs)]), clip_obs=3.0)
    rng = np.random.default_rng(0)
    vn.obs_rms.mean = rng.normal(0.0, 2.0, 7)
    vn.obs_rms.var = rng.uniform(0.5, 30.0, 7)
    vn.save(str(run / "vecnormalize.pkl"))
    assert main(["export", str(run), "--out", str(tmp_path / "x")]) == 0
    spec = json.loads((tmp_path / "x" / "policy.json").read_text())
    assert spec["normalisation"]["clip"] == 3.0
    obs = random_observations(observation_layout(kwargs), 3000, seed=5)
    model = load_model(run)
    reference, _ = model.predict(vn.normalize_obs(obs), deterministic=True)
    assert np.abs(model.predict(obs, deterministic=True)[0] - reference).max() > 1e-3
    assert (np.abs(vn.normalize_obs(obs)) == 3.0).any()  # the clip is exercised
    lib = _compile(tmp_path / "x", tmp_path)
    for backend in BACKENDS:
        policy = load_policy(tmp_path / "x", backend, library=lib if backend == "c" else None)
        assert np.abs(policy.act(obs) - reference).max() <= 1e-5, backend


@pytest.mark.parametrize("algorithm, formats", [("SAC", "onnx,npz,c"), ("TD3", "npz,c")])
def test_sac_and_td3_actors_export(algorithm: str, formats: str, runs: dict[str, Path],
                                   tmp_path: Path) -> None:
    import stable_baselines3 as sb3

    run = tmp_path / algorithm
    run.mkdir()
    for name in ("config.toml", "metadata.json"):
        shutil.copy(runs["E"] / name, run / name)
    env = MXSEnv(**load_run_config(run).env_kwargs())
    model = getattr(sb3, algorithm)("MlpPolicy", env, seed=0, device="cpu", learning_starts=50,
                                    policy_kwargs={"net_arch": [32, 32]})
    model.learn(100)
    model.save(run / "model.zip")
    out = tmp_path / "x"
    assert main(["export", str(run), "--out", str(out), "--format", formats]) == 0
    spec = json.loads((out / "policy.json").read_text())
    assert spec["network"]["algorithm"] == algorithm and spec["network"]["layers"] == [7, 32, 32, 2]
    obs = random_observations(observation_layout(load_run_config(run).env_kwargs()), 3000)
    reference, _ = model.predict(obs, deterministic=True)
    lib = _compile(out, tmp_path)
    for backend in BACKENDS if "onnx" in formats else ("numpy", "c"):
        policy = load_policy(out, backend, library=lib if backend == "c" else None)
        assert np.abs(policy.act(obs) - reference).max() <= 1e-5, backend


def _bad_run(kind: str, runs: dict[str, Path], tmp: Path) -> Path:
    run = tmp / f"bad-{kind}"
    if kind == "missing":
        return run
    shutil.copytree(runs["E"], run)
    if kind == "no-model":
        (run / "model.zip").unlink()
    elif kind == "corrupt-model":
        (run / "model.zip").write_bytes(b"PK\x03\x04 not really a zip")
    elif kind == "truncated-model":
        data = (runs["E"] / "model.zip").read_bytes()
        (run / "model.zip").write_bytes(data[: len(data) // 2])
    elif kind == "corrupt-metadata":
        (run / "metadata.json").write_text("{")
    elif kind == "dqn":
        from stable_baselines3 import DQN

        DQN("MlpPolicy", "CartPole-v1", device="cpu").save(run / "model.zip")
    elif kind == "corrupt-vecnormalize":
        (run / "vecnormalize.pkl").write_bytes(b"not a pickle")
    return run


@pytest.mark.parametrize("kind, message", [
    ("missing", "no such run folder"), ("no-model", "no trained model"),
    ("corrupt-model", "not a readable SB3 model"), ("truncated-model", "not a readable"),
    ("corrupt-metadata", "metadata.json: not readable JSON"), ("dqn", "cannot export a DQN"),
    ("corrupt-vecnormalize", "vecnormalize.pkl: not a readable"),
    ("bad-format", "--format 'onnx,pdf'"), ("out-not-empty", "already exists"),
])
def test_bad_input_is_one_line_exit_2_and_writes_nothing(
        kind: str, message: str, runs: dict[str, Path], tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    run = runs["E"] if kind in ("bad-format", "out-not-empty") else _bad_run(kind, runs, tmp_path)
    out = tmp_path / "out" / "policy"
    out.parent.mkdir()
    if kind == "out-not-empty":
        out.mkdir()
        (out / "keep.txt").write_text("mine")
    fmt = "onnx,pdf" if kind == "bad-format" else "onnx,npz,c"
    capsys.readouterr()
    assert main(["export", str(run), "--out", str(out), "--format", fmt]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("jsbsim-mxs export: error: ")
    assert message in err
    if kind == "out-not-empty":
        assert [p.name for p in out.iterdir()] == ["keep.txt"]
        assert [p.name for p in out.parent.iterdir()] == ["policy"]
    else:
        assert list(out.parent.iterdir()) == []  # no folder, no temporary left behind


def test_evaluate_flies_the_export_without_torch(runs: dict[str, Path],
                                                 exported: dict[str, Path],
                                                 tmp_path: Path) -> None:
    run = tmp_path / "G"
    shutil.copytree(runs["G"], run)
    assert main(["evaluate", str(run)]) == 0  # the SB3 model, into eval/
    script = textwrap.dedent(f"""
        import importlib.abc, sys

        class Block(importlib.abc.MetaPathFinder):
            def find_spec(self, name, path=None, target=None):
                if name.split(".")[0] in ("torch", "stable_baselines3"):
                    raise ImportError(f"blocked: {{name}}")
                return None

        sys.meta_path.insert(0, Block())
        try:
            import torch  # noqa: F401
            raise SystemExit("torch was importable")
        except ImportError:
            pass
        import numpy as np
        from jsbsim_mxs.policy import load_policy
        for backend in ("numpy", "onnxruntime", "c"):
            p = load_policy({str(exported["G"])!r}, backend)
            assert p.act(np.zeros(9, np.float32)).shape == (2,)
        from jsbsim_mxs.cli import main
        code = main(["evaluate", {str(run)!r}, "--policy", {str(exported["G"])!r}])
        bad = [m for m in sys.modules if m.split(".")[0] in ("torch", "stable_baselines3")]
        assert not bad, bad
        raise SystemExit(code)
        """)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    sb3 = json.loads((run / "eval" / "summary.json").read_text())
    ours = json.loads((run / "eval_policy" / "summary.json").read_text())
    assert ours.pop("policy")["backend"] == "numpy"
    assert sorted(ours["manoeuvres"]) == sorted(sb3["manoeuvres"]) == ["descent", "hover"]
    for name, first in ((n, m["first_episode"]) for n, m in sb3["manoeuvres"].items()):
        mine = ours["manoeuvres"][name]["first_episode"]
        assert (mine["end_reason"], mine["steps"]) == (first["end_reason"], first["steps"])
        assert mine["terminal_reward"] == pytest.approx(first["terminal_reward"], abs=1e-3)
    for csv in ("output.csv", "descent_output.csv"):
        a = trajectory.read_csv(run / "eval" / csv)
        b = trajectory.read_csv(run / "eval_policy" / csv)
        assert all(np.abs(np.asarray(a[k]) - np.asarray(b[k])).max() <= 1e-4 for k in a)
    for png in ("side.png", "traces.png"):
        assert (run / "eval_policy" / png).is_file()


def test_evaluate_rejects_an_export_of_another_shape(runs: dict[str, Path],
                                                     exported: dict[str, Path],
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    capsys.readouterr()
    assert main(["evaluate", str(runs["E"]), "--policy", str(exported["G"])]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "policy.json: observation has (9,)" in err
    assert main(["evaluate", str(runs["E"]), "--policy", str(runs["E"])]) == 2
    assert "policy.json: missing" in capsys.readouterr().err
