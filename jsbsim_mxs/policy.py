"""Fly an exported controller (`jsbsim-mxs export`) without torch or SB3.

    from jsbsim_mxs.policy import load_policy
    policy = load_policy("exported/E")               # numpy; or backend="onnxruntime" / "c"
    action = policy.act(obs)                         # (n_obs,) -> (2,), or (N, n_obs) -> (N, 2)
    action, _ = policy.predict(obs, deterministic=True)   # SB3's signature, for fly_episode
    ctl = policy.controller()                        # the on-board loop, as mxs_policy.c does it
    ctl.reset(elevator)                              # the elevator position at engagement
    elevator, rate, throttle = ctl.step(obs)         # every 0.01 s

Backends: "numpy" reads policy.npz; "onnxruntime" runs policy.onnx (the `[export]` extra);
"c" compiles mxs_policy.c with the system's C compiler (`$CC`, else `cc`) and calls it through
ctypes, or loads a library already built from it (`library=`). Every backend checks the files
against the sha256 that policy.json lists. This module imports numpy only (and onnxruntime or
ctypes when asked), never torch or stable-baselines3.
"""

from __future__ import annotations

import ctypes
import hashlib
import io
import json
import os
import shutil
import subprocess
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .files import InputError, read_input, read_input_text

BACKENDS = ("numpy", "onnxruntime", "c")
#: The shipped controllers (package data; jsbsim_mxs.deploy.pretrained makes and flies them).
PRETRAINED_DIR = Path(__file__).resolve().parent / "pretrained"
C_FLAGS = ("-O2", "-std=c99", "-shared", "-fPIC")


class PolicyError(ValueError):
    """An exported folder that cannot be used; the message names the file."""


@dataclass(frozen=True)
class BoxSpec:
    """The bounds and shape of an observation or action vector (what SB3 code reads)."""

    low: np.ndarray
    high: np.ndarray

    @property
    def shape(self) -> tuple[int, ...]:
        return self.low.shape


def _read_spec(folder: Path) -> dict[str, Any]:
    path = folder / "policy.json"
    if not folder.is_dir():
        raise PolicyError(f"{folder}: no such folder")
    if not path.exists():
        raise PolicyError(f"{path}: missing (export the run with `jsbsim-mxs export`)")
    try:
        spec = json.loads(read_input_text(path))
    except InputError as exc:
        raise PolicyError(str(exc)) from None
    except ValueError as exc:
        raise PolicyError(f"{path}: not readable JSON ({type(exc).__name__})") from None
    try:
        if spec["format"] != "jsbsim-mxs controller" or spec["version"] != 1:
            raise PolicyError(f"{path}: not a jsbsim-mxs controller of version 1")
        spec["observation"]["size"], spec["action"]["size"], spec["controller"]["loop"]
        dict(spec["files"])
    except (KeyError, TypeError):
        raise PolicyError(f"{path}: incomplete (no observation, action, controller or "
                          "files)") from None
    return spec


def _file(folder: Path, spec: dict[str, Any], name: str) -> bytes:
    """A listed file's bytes, checked against its sha256 in policy.json."""
    path = folder / name
    if name not in spec["files"]:
        raise PolicyError(f"{folder / 'policy.json'}: lists no {name} (re-export with that "
                          "--format)")
    if not path.exists():
        raise PolicyError(f"{path}: missing")
    try:
        data = read_input(path)
    except InputError as exc:
        raise PolicyError(str(exc)) from None
    if hashlib.sha256(data).hexdigest() != spec["files"][name]:
        raise PolicyError(f"{path}: sha256 differs from policy.json (changed after export?)")
    return data


class Policy:
    """An exported actor: `act` maps observations to clamped actions."""

    backend = ""

    def __init__(self, folder: Path, spec: dict[str, Any]) -> None:
        self.folder, self.spec = folder, spec
        self.n_obs = int(spec["observation"]["size"])
        self.n_act = int(spec["action"]["size"])
        acts = spec["action"]["entries"]
        self.action_space = BoxSpec(np.array([a["low"] for a in acts], np.float32),
                                    np.array([a["high"] for a in acts], np.float32))
        inf = np.full(self.n_obs, np.inf, np.float32)
        self.observation_space = BoxSpec(-inf, inf)

    def _act(self, obs: np.ndarray) -> np.ndarray:  # obs float32 (N, n_obs)
        raise NotImplementedError

    def act(self, obs: Any) -> np.ndarray:
        """(n_obs,) -> (n_act,) or (N, n_obs) -> (N, n_act), float32."""
        x = np.asarray(obs, np.float32)
        single = x.ndim == 1
        x2 = x.reshape(1, -1) if single else x
        if x2.ndim != 2 or x2.shape[1] != self.n_obs:
            raise ValueError(f"observation must have {self.n_obs} elements per row, got shape "
                             f"{x.shape}")
        out = self._act(np.ascontiguousarray(x2))
        return out[0] if single else out

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, None]:
        """SB3's `predict`: (action, None). An exported actor is deterministic only."""
        if not deterministic:
            raise ValueError("an exported policy is the deterministic actor: no stochastic "
                             "actions")
        return self.act(observation), None

    def controller(self, elevator: float | None = None) -> Controller:
        return Controller(self, elevator)


class NumpyPolicy(Policy):
    backend = "numpy"

    def __init__(self, folder: Path, spec: dict[str, Any]) -> None:
        super().__init__(folder, spec)
        path = folder / "policy.npz"
        raw = _file(folder, spec, "policy.npz")
        try:
            with np.load(io.BytesIO(raw), allow_pickle=False) as z:
                arrays = {k: z[k] for k in z.files}
            n = sum(1 for k in arrays if k.startswith("w"))
            # Transposed once here so that a step is x @ W + b.
            self._layers = [(np.ascontiguousarray(arrays[f"w{i}"].T.astype(np.float32)),
                             arrays[f"b{i}"].astype(np.float32)) for i in range(n)]
            self._activation = str(arrays["activation"])
            # >1: an output layer per manoeuvre, chosen by the input's one-hot (policy.json)
            self._heads = int(arrays["heads"]) if "heads" in arrays else 1
            self._tanh_out = str(arrays["output"]) == "tanh"
            self._low = arrays["action_low"].astype(np.float32)
            self._high = arrays["action_high"].astype(np.float32)
            self._norm = None
            if "obs_mean" in arrays:
                self._norm = (arrays["obs_mean"].astype(np.float64),
                              arrays["obs_std"].astype(np.float64), float(arrays["obs_clip"]))
        except (KeyError, ValueError, OSError, zipfile.BadZipFile) as exc:
            raise PolicyError(f"{path}: not an exported policy ({type(exc).__name__})") from None
        widths = [w.shape for w, _ in self._layers]
        if (self._activation not in ("tanh", "relu") or not n or self._heads < 1
                or self._heads > self.n_obs or widths[0][0] != self.n_obs
                or widths[-1][1] != self.n_act
                or (n > 1 and widths[-1][0] != self._heads * widths[-2][1])):
            raise PolicyError(f"{path}: network does not match policy.json")

    def _act(self, obs: np.ndarray) -> np.ndarray:
        x = obs
        if self._norm is not None:  # float64, as SB3's VecNormalize
            mean, std, clip = self._norm
            x = np.clip((x - mean) / std, -clip, clip).astype(np.float32)
        relu = self._activation == "relu"
        last = len(self._layers) - 1
        if self._heads > 1:  # each row's demanded manoeuvre: the largest of the one-hot
            demanded = x[:, -self._heads:].argmax(axis=1)
        for i, (w, b) in enumerate(self._layers):
            if i == last and self._heads > 1:  # the latent into the demanded one's slot
                gated = np.zeros((x.shape[0], self._heads, x.shape[1]), np.float32)
                gated[np.arange(x.shape[0]), demanded] = x
                x = gated.reshape(x.shape[0], -1)
            x = x @ w + b
            if i < last:
                x = np.maximum(x, np.float32(0.0)) if relu else np.tanh(x)
        if self._tanh_out:  # SB3's unscale_action, in float32
            x = self._low + (np.float32(0.5) * (np.tanh(x) + np.float32(1.0))
                             * (self._high - self._low))
        return np.minimum(np.maximum(x, self._low), self._high)


class OnnxPolicy(Policy):
    backend = "onnxruntime"

    def __init__(self, folder: Path, spec: dict[str, Any]) -> None:
        super().__init__(folder, spec)
        raw = _file(folder, spec, "policy.onnx")
        try:
            # optional
            import onnxruntime as ort
        except ImportError:
            raise PolicyError("the onnxruntime backend needs onnxruntime: pip install "
                              "'jsbsim-mxs[export]'") from None
        options = ort.SessionOptions()
        # One thread: the on-board case, and no fight for the cores with a training run.
        options.intra_op_num_threads = options.inter_op_num_threads = 1
        try:
            self._session = ort.InferenceSession(raw, options,
                                                 providers=["CPUExecutionProvider"])
        except Exception as exc:  # onnxruntime raises its own types for a bad graph
            raise PolicyError(f"{folder / 'policy.onnx'}: onnxruntime cannot load it "
                              f"({type(exc).__name__})") from None
        self._input = self._session.get_inputs()[0].name

    def _act(self, obs: np.ndarray) -> np.ndarray:
        return self._session.run(None, {self._input: obs})[0]


class _CState(ctypes.Structure):
    _fields_ = [("elevator", ctypes.c_double), ("rate", ctypes.c_double),
                ("throttle", ctypes.c_double)]


def compile_c(folder: str | os.PathLike[str], library: str | os.PathLike[str],
              flags: tuple[str, ...] = C_FLAGS) -> Path:
    """Build a shared library from an exported folder's mxs_policy.c (PolicyError on failure)."""
    folder, library = Path(folder), Path(library)
    spec = _read_spec(folder)
    _file(folder, spec, "mxs_policy.c")
    _file(folder, spec, "mxs_policy.h")
    cc = os.environ.get("CC") or shutil.which("cc") or "cc"
    cmd = [cc, *flags, "-o", str(library), str(folder / "mxs_policy.c"), "-lm"]
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    except (OSError, subprocess.SubprocessError) as exc:
        raise PolicyError(f"cannot run the C compiler {cc!r} ({type(exc).__name__})") from None
    if done.returncode != 0:
        first = (done.stderr.strip().splitlines() or ["?"])[0]
        raise PolicyError(f"{folder / 'mxs_policy.c'}: {cc} failed: {first}")
    return library


class CPolicy(Policy):
    backend = "c"

    def __init__(self, folder: Path, spec: dict[str, Any], library: Path | None = None) -> None:
        super().__init__(folder, spec)
        self._tmp = None
        if library is None:
            self._tmp = tempfile.TemporaryDirectory(prefix="mxs_policy_")
            library = compile_c(folder, Path(self._tmp.name) / "libmxs_policy.so")
        try:
            self.lib = ctypes.CDLL(str(library))
        except OSError as exc:
            raise PolicyError(f"{library}: cannot load ({exc})") from None
        fp = ctypes.POINTER(ctypes.c_float)
        self.lib.mxs_policy_act.argtypes = [fp, fp]
        self.lib.mxs_policy_act.restype = None
        self.lib.mxs_controller_reset.argtypes = [ctypes.POINTER(_CState), ctypes.c_double]
        self.lib.mxs_controller_reset.restype = None
        self.lib.mxs_controller_step.argtypes = [ctypes.POINTER(_CState), fp]
        self.lib.mxs_controller_step.restype = None
        self._fp = fp

    def _act(self, obs: np.ndarray) -> np.ndarray:
        out = np.empty((obs.shape[0], self.n_act), np.float32)
        f = self.lib.mxs_policy_act
        fp = self._fp
        for i in range(obs.shape[0]):
            f(obs[i].ctypes.data_as(fp), out[i].ctypes.data_as(fp))
        return out

    def controller(self, elevator: float | None = None) -> CController:
        return CController(self, elevator)


def load_policy(folder: str | os.PathLike[str], backend: str = "numpy", *,
                library: str | os.PathLike[str] | None = None) -> Policy:
    """An exported folder's actor with the chosen backend (numpy, onnxruntime or c)."""
    folder = Path(folder)
    spec = _read_spec(folder)
    if backend == "numpy":
        return NumpyPolicy(folder, spec)
    if backend == "onnxruntime":
        return OnnxPolicy(folder, spec)
    if backend == "c":
        return CPolicy(folder, spec, None if library is None else Path(library))
    raise PolicyError(f"unknown backend {backend!r}; choose from {', '.join(BACKENDS)}")


def load_pretrained(name: str, backend: str = "numpy") -> Policy:
    """A shipped controller by name (`jsbsim-mxs pretrained` lists them), like `load_policy`:
    no torch. Its env is the config.toml beside it."""
    have = sorted(p.name for p in PRETRAINED_DIR.iterdir()
                  if (p / "provenance.json").is_file()) if PRETRAINED_DIR.is_dir() else []
    if name not in have:
        raise PolicyError(f"no shipped controller {name!r} (have: {', '.join(have) or 'none'})")
    return load_policy(PRETRAINED_DIR / name, backend)


class Controller:
    """The on-board loop of mxs_policy.c in Python: what the env does around the network.

    Each step: action = policy(obs); rate = clamp(action[0], ±rate limit); throttle =
    clamp(action[1], 0, 1); elevator = clamp(elevator + rate × 0.01 s, ±30°), in float64.
    """

    def __init__(self, policy: Policy, elevator: float | None = None) -> None:
        ctl = policy.spec["controller"]
        self.policy = policy
        self.dt = float(ctl["control_period_s"])
        self.max_rate = float(ctl["rate_limit_rad_s"])
        self.max_elevator = float(ctl["elevator_limit_rad"])
        self.elevator = self.rate = self.throttle = 0.0
        self.reset(float(ctl["reset_elevator_rad"]) if elevator is None else elevator)

    def reset(self, elevator: float) -> None:
        """Start from the elevator position at engagement (rad)."""
        self.elevator = min(max(float(elevator), -self.max_elevator), self.max_elevator)
        self.rate = self.throttle = 0.0

    def step(self, obs: Any) -> tuple[float, float, float]:
        """One control period: (elevator position rad, elevator rate rad/s, throttle)."""
        action = self.policy.act(obs)
        self.rate = min(max(float(action[0]), -self.max_rate), self.max_rate)
        self.throttle = min(max(float(action[1]), 0.0), 1.0)
        self.elevator = min(max(self.elevator + self.rate * self.dt, -self.max_elevator),
                            self.max_elevator)
        return self.elevator, self.rate, self.throttle


class CController:
    """mxs_controller_step itself, through ctypes (same interface as Controller)."""

    def __init__(self, policy: CPolicy, elevator: float | None = None) -> None:
        self.policy = policy
        self._state = _CState()
        ctl = policy.spec["controller"]
        self.reset(float(ctl["reset_elevator_rad"]) if elevator is None else elevator)

    @property
    def elevator(self) -> float:
        return self._state.elevator

    def reset(self, elevator: float) -> None:
        self.policy.lib.mxs_controller_reset(ctypes.byref(self._state), float(elevator))

    def step(self, obs: Any) -> tuple[float, float, float]:
        x = np.ascontiguousarray(obs, np.float32)
        if x.shape != (self.policy.n_obs,):
            raise ValueError(f"observation must have {self.policy.n_obs} elements")
        self.policy.lib.mxs_controller_step(ctypes.byref(self._state),
                                            x.ctypes.data_as(self.policy._fp))
        s = self._state
        return s.elevator, s.rate, s.throttle
