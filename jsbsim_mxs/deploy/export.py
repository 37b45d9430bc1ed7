"""Export a trained run's controller for use without Python's ML stack: ONNX, numpy and C.

`export_run(run, out)` reads the run's model (PPO or A2C MlpPolicy, also with an output layer
per manoeuvre, `policy.actor`; SAC and TD3 actors), folds in the observation normalisation of a
`vecnormalize.pkl` if the run has one, and writes into `out`:

- `policy.onnx`: the deterministic actor, observation in, action clamped to the box out, any
  batch size (input `obs` [batch, n_obs] float32, output `action` [batch, n_act] float32: 2 for
  MXS-v0, 4 for a 6-DoF MXS6-v0 run, whose aileron and rudder are positions);
- `policy.npz`: the same network as float32 arrays, for `jsbsim_mxs.policy` (numpy only);
- `mxs_policy.h`, `mxs_policy.c`: C99 with libm only, the weights as `static const float`
  arrays, the network (`mxs_policy_act`) and the whole on-board loop the env does
  (`mxs_controller_step`: clamp the rate and throttle, integrate the elevator every 0.01 s and
  hold it within ±30°);
- `policy.json`: what an integrator needs: observation order, units and frames, one-hot order,
  action semantics and limits, control period, network, normalisation and provenance, with the
  sha256 of every other file.

Everything is built and checked against the SB3 model before anything is written; the files go
into a temporary folder beside `out` that is renamed at the end, so a failure leaves nothing.

Length: one room, the export. The actor taken apart, its three forms, `policy.json` and the
checks against SB3 share the `Actor` and the observation layout; the C code's fixed text lives
in `templates/` (package data), only the network is generated here.
"""

from __future__ import annotations

import base64
import hashlib
import io
import json
import logging
import math
import os
import pickle
import pickletools
import shutil
import tempfile
import warnings
import zipfile
from dataclasses import dataclass
from importlib.resources import files
from pathlib import Path
from string import Template
from typing import Any

import gymnasium as gym
import numpy as np

from ..aero import physics
from ..envs.env import MAX_ELEVATOR, MAX_RATE, REDUCED
from ..envs.options import DISTURBANCE_KEYS
from ..files import OutputError, check_output_folder, make_folder
from ..policy import load_policy
from ..training.config import PRESETS, load_preset
from ..training.normalize import VECNORMALIZE, read_member
from ..training.train import RunError, _git_state, load_run_config

FORMATS = ("onnx", "npz", "c")
MODEL, BEST_MODEL = "model.zip", "best_model.zip"  # as jsbsim_mxs.training.runs names them
SPEC_VERSION = 1
ONNX_OPSET = 18
# Exported forms must reproduce the SB3 action to this (absolute, rad/s and throttle).
TOLERANCE = 1e-5
_NPZ_DATE = (1980, 1, 1, 0, 0, 0)  # fixed zip timestamps: the same model gives the same bytes


class ExportError(ValueError):
    """A run that cannot be exported, or a bad export request; the message names the file."""


# name, unit, frame, meaning; the env's 13-state order (jsbsim_mxs.envs.env, jsbsim_mxs.flight.sim).
STATE_ENTRIES = (
    ("x", "m", "world NED, from the start", "north position"),
    ("y", "m", "world NED, from the start", "east position"),
    ("z", "m", "world NED, from the start", "down position (climbing makes it negative)"),
    ("u", "m/s", "body", "velocity along the body x axis (forward)"),
    ("v", "m/s", "body", "velocity along the body y axis (right wing)"),
    ("w", "m/s", "body", "velocity along the body z axis (down)"),
    ("qi", "1", "world to body", "quaternion i component (0 in the vertical plane)"),
    ("qj", "1", "world to body", "quaternion j component, sin(theta/2) with theta the pitch "
     "followed continuously through loops"),
    ("qk", "1", "world to body", "quaternion k component (0 in the vertical plane)"),
    ("qw", "1", "world to body", "quaternion scalar part, cos(theta/2), continuous (after a "
     "whole loop the quaternion has changed sign)"),
    ("p", "rad/s", "body", "roll rate"),
    ("q", "rad/s", "body", "pitch rate (positive nose up)"),
    ("r", "rad/s", "body", "yaw rate"),
)
#: MXS6-v0 observes the same 13-state with the quaternion of the full attitude.
SIX_DOF_STATE_ENTRIES = tuple(
    (n, u, f, "world-to-body quaternion of the full attitude (jsbsim_mxs.envs.env6), "
     f"{n[1]} component, kept in the hemisphere of the previous step")
    if n in ("qi", "qj", "qk", "qw") else (n, u, f, d) for n, u, f, d in STATE_ENTRIES)
# Typical magnitudes, for the random observations the export is checked on.
_SCALE = {"x": 30.0, "y": 1.0, "z": 15.0, "u": 12.0, "v": 1.0, "w": 6.0, "p": 1.0, "q": 3.0,
          "r": 1.0, "airspeed": 15.0, "alpha": 0.7, "wind_north": 3.0, "wind_down": 1.0,
          "elevator": 0.2}


@dataclass
class Actor:
    """The deterministic actor of a run, as arrays, plus the torch module and SB3 reference."""

    algorithm: str
    policy_class: str
    weights: list[np.ndarray]        # float32 [out, in] per layer
    biases: list[np.ndarray]         # float32 [out]
    activation: str                  # hidden layers: "tanh" or "relu"
    output: str                      # "clamp" (Gaussian mean) or "tanh" (squashed, rescaled)
    low: np.ndarray                  # float32 action box
    high: np.ndarray
    obs_mean: np.ndarray | None      # float64; normalised obs = clip((obs - mean) / std, ±clip)
    obs_std: np.ndarray | None
    obs_clip: float | None
    body: Any                        # torch module: normalised obs -> pre-clamp action
    model: Any                       # the SB3 model
    vecnormalize: Any                # the SB3 VecNormalize, or None
    heads: int = 1                   # >1: an output layer per manoeuvre (policy.actor)

    @property
    def sizes(self) -> list[int]:
        """Input, hidden and output sizes; with heads the output layer's input is
        ``heads * sizes[-2]`` wide (the gated latent)."""
        return [self.weights[0].shape[1]] + [w.shape[0] for w in self.weights]

    def reference(self, obs: np.ndarray) -> np.ndarray:
        """SB3's deterministic action (clamped to the box, or rescaled from tanh)."""
        x = np.asarray(obs, np.float32)
        if self.vecnormalize is not None:
            x = self.vecnormalize.normalize_obs(x)
        return self.model.predict(x, deterministic=True)[0]


def parse_formats(text: str) -> tuple[str, ...]:
    items = [s.strip().lower() for s in text.split(",") if s.strip()]
    bad = [s for s in items if s not in FORMATS]
    if bad or not items:
        which = f" ({bad[0]!r} is none of them)" if bad else ""
        raise ExportError(f"--format {text!r}: choose a comma-separated subset of "
                          f"{','.join(FORMATS)}{which}")
    return tuple(f for f in FORMATS if f in items)


# --- reading the run --------------------------------------------------------------------------
def _policy_class_name(data: dict[str, Any]) -> tuple[str, str]:
    """(module, class name) of the saved policy class, read without unpickling it."""
    entry = data.get("policy_class")
    if not isinstance(entry, dict):
        raise ValueError("no policy_class")
    module = str(entry.get("__module__", "?"))
    try:
        raw = base64.b64decode(entry[":serialized:"])
        names = [arg for _, arg, _ in pickletools.genops(raw) if isinstance(arg, str)]
    except (KeyError, ValueError, TypeError):
        names = []
    return module, names[-1] if names else "?"


_ALGORITHMS = {
    "stable_baselines3.common.policies": "PPO",  # or A2C: decided by the saved settings
    "stable_baselines3.sac.policies": "SAC",
    "stable_baselines3.td3.policies": "TD3",
    "jsbsim_mxs.training.critics": "PPO",  # networks per manoeuvre (policy.critic, .actor)
}
_KNOWN_OTHERS = {"stable_baselines3.dqn.policies": "DQN"}


def _algorithm(path: Path) -> tuple[str, str]:
    try:
        with zipfile.ZipFile(path) as z:
            data = json.loads(z.read("data"))
        module, cls = _policy_class_name(data)
    except (zipfile.BadZipFile, KeyError, ValueError, OSError) as exc:
        raise ExportError(f"{path}: not a readable SB3 model ({type(exc).__name__})") from None
    algorithm = _ALGORITHMS.get(module)
    if algorithm is None:
        name = _KNOWN_OTHERS.get(module, f"{module}.{cls}")
        raise ExportError(f"{path}: cannot export a {name} policy ({cls}); the exporter handles "
                          "PPO and A2C MlpPolicy, SAC and TD3")
    if algorithm == "PPO" and "clip_range" not in data:
        algorithm = "A2C"
    return algorithm, cls


def _dense_layers(seq: Any, where: str) -> tuple[list[Any], str | None]:
    """The Linear layers of an SB3 MLP (Linear, activation, ...) and its hidden activation."""
    import torch  # heavy

    linears, acts = [], set()
    for m in seq:
        if isinstance(m, torch.nn.Linear):
            linears.append(m)
        elif isinstance(m, torch.nn.Tanh):
            acts.add("tanh")
        elif isinstance(m, torch.nn.ReLU):
            acts.add("relu")
        else:
            raise ExportError(f"{where}: cannot export a {type(m).__name__} layer (only Linear "
                              "with Tanh or ReLU)")
    if len(acts) > 1:
        raise ExportError(f"{where}: mixes activations {sorted(acts)}")
    return linears, next(iter(acts), None)


def _load_vecnormalize(run: Path, n_obs: int, name: str = MODEL) -> Any:
    """The observation normalisation model `name` flies with: for model.zip vecnormalize.pkl
    beside it; for best_model.zip (or a checkpoint) the statistics saved inside the zip."""


    if name == MODEL:
        path = run / "vecnormalize.pkl"
        where = str(path)
        if not path.exists():
            return None
    else:
        path = run / name
        where = f"{path} ({VECNORMALIZE})"
    try:
        data = path.read_bytes() if name == MODEL else read_member(path)
        if data is None:
            return None
        vn = pickle.loads(data)
        rms, norm = vn.obs_rms, bool(vn.norm_obs)
        mean, var = np.asarray(rms.mean, np.float64), np.asarray(rms.var, np.float64)
        eps, clip = float(vn.epsilon), float(vn.clip_obs)
    except Exception as exc:  # any unpickling failure means the same: unusable file
        raise ExportError(f"{where}: not a readable SB3 VecNormalize ({type(exc).__name__})"
                          ) from None
    if not norm:
        return None
    if mean.shape != (n_obs,) or var.shape != (n_obs,):
        raise ExportError(f"{where}: statistics for {mean.shape} observations, the model takes "
                          f"{n_obs}")
    if not (np.isfinite(mean).all() and np.isfinite(var).all() and (var >= 0).all()
            and math.isfinite(eps) and eps >= 0 and clip > 0):
        raise ExportError(f"{where}: non-finite or negative statistics")
    return vn


def _actor_parts(policy: Any, algorithm: str, where: str) -> tuple[list[Any], str | None, str,
                                                                  Any, int]:
    """(linear layers, hidden activation, output "clamp" or "tanh", torch body, heads) of an
    SB3 policy's deterministic actor; heads > 1 only for PPO's output layer per manoeuvre."""
    import torch  # heavy

    heads = 1
    if algorithm in ("PPO", "A2C"):
        extractor = policy.mlp_extractor
        hidden, activation = _dense_layers(extractor.policy_net, where)
        # gSDE with squash_output: the deterministic action is tanh of the mean, rescaled to
        # the action box (SB3's unscale_action), as SAC's; otherwise the mean, clamped.
        output = "tanh" if policy.squash_output else "clamp"
        linears = [*hidden, policy.action_net]
        if getattr(extractor, "actor_heads", False):
            from ..training.critics import GatedActor  # heavy: torch

            heads = int(extractor.n_manoeuvres)
            body = GatedActor(extractor.policy_net, policy.action_net, heads)
        else:
            body = torch.nn.Sequential(extractor.policy_net, policy.action_net)
        if policy.squash_output:
            body = torch.nn.Sequential(body, torch.nn.Tanh())
    elif algorithm == "SAC":
        actor = policy.actor
        if actor.use_sde:
            raise ExportError(f"{where}: SAC with gSDE is not handled")
        hidden, activation = _dense_layers(actor.latent_pi, where)
        linears, output = [*hidden, actor.mu], "tanh"
        body = torch.nn.Sequential(actor.latent_pi, actor.mu, torch.nn.Tanh())
    else:  # TD3 (and DDPG, saved with TD3's policy): mu ends in Tanh
        mods = list(policy.actor.mu)
        if not mods or not isinstance(mods[-1], torch.nn.Tanh):
            raise ExportError(f"{where}: the actor does not end in tanh")
        linears, activation = _dense_layers(mods[:-1], where)
        output, body = "tanh", policy.actor.mu
    return linears, activation, output, body, heads


def load_actor(run: Path, name: str = MODEL) -> Actor:
    """Load the run's model `name` (model.zip, or best_model.zip) and take its deterministic
    actor apart; ExportError if it can't."""
    import torch  # heavy

    path = run / name
    if not run.is_dir():
        raise ExportError(f"{run}: no such run folder")
    if not path.is_file():
        hint = ("is the run finished?" if name == MODEL else
                "trained without evaluations during training?" if name == BEST_MODEL else
                "no such file")
        raise ExportError(f"{path}: no trained model ({hint})")
    algorithm, cls = _algorithm(path)
    # heavy
    import stable_baselines3 as sb3
    from stable_baselines3.common.torch_layers import FlattenExtractor

    try:
        model = getattr(sb3, algorithm).load(path, device="cpu")
    except Exception as exc:  # a zip that parses but does not load is corrupt, whatever broke
        raise ExportError(f"{path}: not a readable {algorithm} model ({type(exc).__name__})"
                          ) from None

    obs_space, act_space = model.observation_space, model.action_space
    if not (isinstance(obs_space, gym.spaces.Box) and len(obs_space.shape) == 1
            and isinstance(act_space, gym.spaces.Box) and act_space.shape in ((2,), (4,))):
        raise ExportError(f"{path}: expects {obs_space} -> {act_space}, not the MXS envs' "
                          "vector observation and 2 actions (4 in 6-DoF)")
    policy = model.policy
    where = f"{path} ({algorithm} {cls})"
    extractors = [getattr(policy, n, None) for n in ("features_extractor",
                                                     "pi_features_extractor")]
    if algorithm in ("SAC", "TD3"):
        extractors = [policy.actor.features_extractor]
    if not all(e is None or isinstance(e, FlattenExtractor) for e in extractors):
        raise ExportError(f"{where}: only MLP policies (a flat observation) can be exported")
    linears, activation, output, body, heads = _actor_parts(policy, algorithm, where)
    if not all(isinstance(m, torch.nn.Linear) for m in linears[-1:]):
        raise ExportError(f"{where}: the actor does not end in a Linear layer")
    weights = [m.weight.detach().cpu().numpy().astype(np.float32) for m in linears]
    biases = [m.bias.detach().cpu().numpy().astype(np.float32) for m in linears]
    if not all(np.isfinite(a).all() for a in weights + biases):
        raise ExportError(f"{path}: the actor has non-finite weights")
    vn = _load_vecnormalize(run, obs_space.shape[0], name)
    mean = std = clip = None
    if vn is not None:
        mean = np.asarray(vn.obs_rms.mean, np.float64)
        std = np.sqrt(np.asarray(vn.obs_rms.var, np.float64) + float(vn.epsilon))
        clip = float(vn.clip_obs)
    body = body.eval()
    return Actor(algorithm, cls, weights, biases, activation or "tanh", output,
                 act_space.low.astype(np.float32), act_space.high.astype(np.float32),
                 mean, std, clip, body, model, vn, heads)


# --- the observation's layout -----------------------------------------------------------------
def observation_layout(env_kwargs: dict[str, Any],
                       six_dof: bool = False) -> list[dict[str, Any]]:
    """Name, unit, frame and meaning of each observation element for a run's env settings
    (`six_dof`: MXS6-v0, whose quaternion is the full attitude)."""

    entries = [dict(zip(("name", "unit", "frame", "description"), e, strict=True))
               for e in (SIX_DOF_STATE_ENTRIES if six_dof else STATE_ENTRIES)]
    if env_kwargs.get("reduced_observation"):
        entries = [entries[i] for i in REDUCED]
    if env_kwargs.get("air_data"):
        entries += [{"name": "airspeed", "unit": "m/s", "frame": "air-relative",
                     "description": "true airspeed (what a pitot measures)"},
                    {"name": "alpha", "unit": "rad", "frame": "air-relative",
                     "description": "angle of attack, atan2(w_air, u_air) (what a vane "
                                    "measures)"}]
        if six_dof:
            entries.append({"name": "beta", "unit": "rad", "frame": "air-relative",
                            "description": "sideslip, atan2(v_air, hypot(u_air, w_air)) (what "
                                           "a vane measures)"})
    tau = env_kwargs.get("wind_estimate") or 0.0
    if tau:
        law = (f"the flight computer's estimate: ground minus air velocity, (u - airspeed cos "
               f"alpha, w - airspeed sin alpha) rotated to north-down by the pitch 2 atan2(qj, "
               f"qw), from the sensed elements, low-passed with time constant {tau:g} s "
               f"(gain 1 - exp(-0.01 / {tau:g}) per period, started at the first value)")
        entries += [{"name": f"wind_{d}", "unit": "m/s", "frame": "estimate",
                     "description": f"wind {d}, {law}"} for d in ("north", "down")]
    if env_kwargs.get("observe_elevator"):
        entries.append({"name": "elevator", "unit": "rad", "frame": "control",
                        "description": "elevator deflection as applied now, trailing edge up "
                                       "positive: the sum of the elevator-rate actions x 0.01 s "
                                       "from the start's deflection, held within +-30 deg (the "
                                       "flight computer's own integrator)"})
    for m in env_kwargs.get("manoeuvres") or ():
        entries.append({"name": f"is_{m}", "unit": "1", "frame": "one-hot",
                        "description": f"1.0 when the demanded manoeuvre is {m}, else 0.0"})
    return [{"index": i, **e} for i, e in enumerate(entries)]


def _check_layout(env: Any, layout: list[dict[str, Any]]) -> None:
    """The layout must name what the env really observes: its `observation_names`, and the
    values after a short flight, when position, velocities, attitude and pitch rate all differ."""
    names = tuple(e["name"] for e in layout)
    if names != tuple(env.observation_names):
        raise ExportError(f"the env observes {', '.join(env.observation_names)}; the exporter "
                          f"knows {', '.join(names)}: update "
                          "jsbsim_mxs.deploy.export.observation_layout")
    env.reset(seed=0)
    # A step that moves every state (the aileron and rudder of a 6-DoF env too).
    action = np.array([0.5, 0.8, 0.1, -0.1])[:env.action_space.shape[0]]
    for _ in range(20):
        obs, _, _, _, info = env.step(action)
    state = dict(zip((e[0] for e in STATE_ENTRIES), env.sim.state(), strict=True))
    north, down = info["wind"]
    values = {**state, "airspeed": info["airspeed"], "alpha": info["alpha"],
              "wind_north": north, "wind_down": down, "elevator": info["elevator"]}
    if "beta" in info:  # MXS6-v0's air data
        values["beta"] = info["beta"]
    values.update({f"is_{m}": float(m == info["manoeuvre"]) for m in env.manoeuvre_names})
    for e in layout:
        want, got = np.float32(values[e["name"]]), obs[e["index"]]
        # Air data is computed from the air velocity, JSBSim's own figures may round apart.
        # The wind estimate subtracts two float32 velocities of about 15 m/s.
        tol = {"air-relative": 1e-4 * max(1.0, abs(float(want))), "estimate": 1e-4 * 15
               }.get(e["frame"], 0.0)
        if not abs(float(got) - float(want)) <= tol:
            raise ExportError(f"observation element {e['index']} is not {e['name']}: update "
                              "jsbsim_mxs.deploy.export.observation_layout")


def random_observations(layout: list[dict[str, Any]], n: int, seed: int = 0) -> np.ndarray:
    """Random states over and past the flown range, with a valid one-hot and quaternion."""
    rng = np.random.default_rng(seed)
    names = [e["name"] for e in layout]
    out = np.zeros((n, len(names)), np.float32)
    pitch = rng.uniform(-2 * math.pi, 2 * math.pi, n)
    # A 6-DoF layout's quaternion is the full attitude: random unit quaternions (drawn only
    # then, so MXS-v0's random observations stay what they were).
    full = any(e["name"] == "qi" and "full attitude" in e["description"] for e in layout)
    quat = rng.normal(size=(n, 4)) if full else np.ones((n, 4))
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    hot = [i for i, s in enumerate(names) if s.startswith("is_")]
    choice = rng.integers(0, max(len(hot), 1), n)
    for i, name in enumerate(names):
        if full and name in ("qi", "qj", "qk", "qw"):
            out[:, i] = quat[:, ("qi", "qj", "qk", "qw").index(name)]
        elif name in ("qj", "qw"):
            out[:, i] = np.sin(pitch / 2) if name == "qj" else np.cos(pitch / 2)
        elif name in ("qi", "qk"):
            out[:, i] = 0.0
        elif name.startswith("is_"):
            out[:, i] = choice == hot.index(i)
        else:  # mostly typical values, a tenth up to 10x beyond them
            scale = _SCALE.get(name, 1.0) * np.where(rng.random(n) < 0.1, 10.0, 1.0)
            out[:, i] = rng.normal(0.0, scale)
    return out


# --- writers ----------------------------------------------------------------------------------
def _npz_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    """np.savez's format with fixed timestamps, so the same model gives the same bytes."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_STORED) as z:
        for name, a in arrays.items():
            member = io.BytesIO()
            np.lib.format.write_array(member, np.array(a, order="C"), allow_pickle=False)
            z.writestr(zipfile.ZipInfo(f"{name}.npy", date_time=_NPZ_DATE), member.getvalue())
    return buf.getvalue()


def npz_arrays(actor: Actor, limits: dict[str, float]) -> dict[str, np.ndarray]:
    arrays: dict[str, np.ndarray] = {}
    for i, (w, b) in enumerate(zip(actor.weights, actor.biases, strict=True)):
        arrays[f"w{i}"], arrays[f"b{i}"] = w, b
    arrays["activation"] = np.array(actor.activation)
    if actor.heads > 1:
        arrays["heads"] = np.array(actor.heads, np.int64)
    arrays["output"] = np.array(actor.output)
    arrays["action_low"], arrays["action_high"] = actor.low, actor.high
    if actor.obs_mean is not None:
        arrays["obs_mean"], arrays["obs_std"] = actor.obs_mean, actor.obs_std
        arrays["obs_clip"] = np.array(actor.obs_clip, np.float64)
    for key, v in limits.items():
        arrays[key] = np.array(v, np.float64)
    return arrays


def _onnx_bytes(actor: Actor) -> bytes:
    # optional
    import onnx
    import torch

    class Deployed(torch.nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.body = actor.body
            self.register_buffer("low", torch.from_numpy(actor.low.copy()))
            self.register_buffer("high", torch.from_numpy(actor.high.copy()))
            self.norm = actor.obs_mean is not None
            if self.norm:  # in float64, as SB3's VecNormalize computes it
                self.register_buffer("mean", torch.from_numpy(actor.obs_mean.copy()))
                self.register_buffer("std", torch.from_numpy(actor.obs_std.copy()))
                self.clip = float(actor.obs_clip)

        def forward(self, obs: torch.Tensor) -> torch.Tensor:
            x = obs
            if self.norm:
                x = torch.clamp((obs.double() - self.mean) / self.std, -self.clip, self.clip)
                x = x.float()
            y = self.body(x)
            if actor.output == "tanh":  # SB3's unscale_action
                y = self.low + 0.5 * (y + 1.0) * (self.high - self.low)
            return torch.minimum(torch.maximum(y, self.low), self.high)

    module = Deployed().eval()
    example = torch.zeros(2, actor.sizes[0])
    onnx_log = logging.getLogger("torch.onnx")
    level = onnx_log.level
    onnx_log.setLevel(logging.ERROR)
    try:
        with warnings.catch_warnings(), torch.no_grad():
            warnings.simplefilter("ignore")
            program = torch.onnx.export(
                module, (example,), dynamo=True, verbose=False, opset_version=ONNX_OPSET,
                input_names=["obs"], output_names=["action"],
                dynamic_shapes=({0: torch.export.Dim("batch")},))
    finally:
        onnx_log.setLevel(level)
    proto = program.model_proto
    # torch records stack traces with this machine's paths: drop them for portable, stable bytes.
    graph = proto.graph
    for item in (*graph.node, *graph.input, *graph.output, *graph.value_info,
                 *graph.initializer):
        del item.metadata_props[:]
    del proto.metadata_props[:]
    proto.doc_string = "jsbsim-mxs MXS2 controller: obs [batch, n] -> clamped action [batch, 2]"
    onnx.checker.check_model(proto, full_check=True)
    return proto.SerializeToString()


def _c_float(v: float) -> str:
    s = f"{float(v):.9g}"  # 9 significant digits round-trip any float32
    if not any(c in s for c in ".en"):
        s += ".0"
    return s + "f"


def _c_double(v: float) -> str:
    return repr(float(v))  # shortest round-trip form, always with "." or "e"


def _c_array(ctype: str, name: str, values: np.ndarray, comment: str, fmt: Any) -> str:
    flat = [fmt(v) for v in np.ravel(values)]
    rows = [", ".join(flat[i:i + 6]) for i in range(0, len(flat), 6)]
    body = ",\n    ".join(rows)
    return f"/* {comment} */\nstatic const {ctype} {name}[{len(flat)}] = {{\n    {body}\n}};\n"


def _template(name: str) -> Template:
    """A C template shipped beside this module (jsbsim_mxs/deploy/templates/NAME.in)."""
    return Template(files(__package__).joinpath("templates", f"{name}.in").read_text("utf-8"))


def c_sources(actor: Actor, spec: dict[str, Any]) -> tuple[str, str]:
    """(mxs_policy.h, mxs_policy.c) for the actor: the templates with the network filled in."""
    sizes = actor.sizes
    ctl = spec["controller"]
    obs_doc = "\n".join(f" *   [{e['index']}] {e['name']} ({e['unit']}, {e['frame']}): "
                        f"{e['description']}" for e in spec["observation"]["entries"])
    header = _template("mxs_policy.h").substitute(
        run=spec["provenance"]["run"], network=" -> ".join(map(str, sizes)),
        activation=actor.activation, algorithm=actor.algorithm,
        heads_note=(f", an output layer per manoeuvre ({actor.heads})" if actor.heads > 1
                    else ""),
        obs_doc=obs_doc, action_doc=_c_action_doc(sizes[-1]), n_obs=sizes[0], n_act=sizes[-1],
        control_dt=repr(ctl["control_period_s"]), max_rate=repr(ctl["rate_limit_rad_s"]),
        max_elevator=repr(ctl["elevator_limit_rad"]),
        reset_elevator=repr(ctl["reset_elevator_rad"]))
    source = _template("mxs_policy.c").substitute(
        max_width=max(max(w.shape) for w in actor.weights), arrays=_c_arrays(actor),
        activate=("x[i] = tanhf(x[i]);" if actor.activation == "tanh"
                  else "x[i] = x[i] > 0.0f ? x[i] : 0.0f;"),
        network=_c_network(actor), last=("a", "b")[len(actor.weights) % 2],
        squash=("        y = tanhf(y);\n        y = ACT_LOW[k] + 0.5f * (y + 1.0f) * "
                "(ACT_HIGH[k] - ACT_LOW[k]);\n" if actor.output == "tanh" else ""))
    return header, source


def _c_action_doc(n_act: int) -> str:
    """The header's action lines: MXS-v0's two, and a 6-DoF run's aileron and rudder."""
    text = (" * Action (mxs_policy_act): [0] elevator rate (rad/s, positive = trailing edge up = "
            "nose up),\n * [1] throttle (0..1)")
    if n_act == 4:
        text += (", [2] aileron and [3] rudder (rad, positions: command them as\n * they "
                 "come; mxs_controller_step handles the elevator and throttle only)")
    return text + ", each clamped to the action box."


def _c_arrays(actor: Actor) -> str:
    """The weights, biases, action box and normalisation as static C arrays."""
    parts = []
    for i, (w, b) in enumerate(zip(actor.weights, actor.biases, strict=True)):
        parts.append(_c_array("float", f"W{i}", w, f"layer {i}: {w.shape[0]} x {w.shape[1]}, "
                              f"row-major (W{i}[row * {w.shape[1]} + col])", _c_float))
        parts.append(_c_array("float", f"B{i}", b, f"layer {i} bias", _c_float))
    parts.append(_c_array("float", "ACT_LOW", actor.low, "action box, low", _c_float))
    parts.append(_c_array("float", "ACT_HIGH", actor.high, "action box, high", _c_float))
    if actor.obs_mean is not None:
        parts.append(_c_array("double", "OBS_MEAN", actor.obs_mean,
                              "observation normalisation: mean", _c_double))
        parts.append(_c_array("double", "OBS_STD", actor.obs_std,
                              "observation normalisation: sqrt(var + epsilon)", _c_double))
        parts.append(f"#define OBS_CLIP {actor.obs_clip!r}\n")
    return "".join(parts)


def _c_network(actor: Actor) -> str:
    """mxs_policy_act's body from the input loop's statement to the last layer, in buffers a/b."""
    n_obs, heads = actor.sizes[0], actor.heads
    if actor.obs_mean is not None:
        parts = ["        a[i] = (float)clampd(((double)obs[i] - OBS_MEAN[i]) / OBS_STD[i], "
                 "-OBS_CLIP, OBS_CLIP);\n"]
    else:
        parts = ["        a[i] = obs[i];\n"]
    if heads > 1:  # the one-hot is the network input's last `heads` elements
        parts.append(f"""    int demanded = 0;  /* the largest of the one-hot: its output layer */
    for (int i = 1; i < {heads}; ++i)
        if (a[{n_obs - heads} + i] > a[{n_obs - heads} + demanded])
            demanded = i;
""")
    bufs = ("a", "b")
    n_layers = len(actor.weights)
    for i, w in enumerate(actor.weights):
        src, dst = bufs[i % 2], bufs[(i + 1) % 2]
        if heads > 1 and i == n_layers - 1:
            # the latent into the demanded manoeuvre's slot, zeros in the others
            width = w.shape[1] // heads
            parts.append(f"""    for (int i = {width} * {heads} - 1; i >= 0; --i)
        {src}[i] = i / {width} == demanded ? {src}[i % {width}] : 0.0f;
""")
        parts.append(f"    dense(W{i}, B{i}, {src}, {w.shape[1]}, {w.shape[0]}, {dst});\n")
        if i < n_layers - 1:
            parts.append(f"    activate({dst}, {w.shape[0]});\n")
    return "".join(parts)


# --- policy.json ------------------------------------------------------------------------------
def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _preset_of(cfg: Any) -> str | None:
    """The preset whose settings the run's config has (its step total may differ): a recipe
    that changes only [train] (B-recipe's learning-rate schedule) is the recipe, not its base."""

    def key(c: Any) -> tuple:
        return (c.env, c.policy, c.ppo, c.normalize,
                {k: v for k, v in c.train.items() if k not in ("timesteps", "seed")})

    want = key(cfg)
    return next((name for name in PRESETS if key(load_preset(name)) == want), None)


def _read_metadata(run: Path) -> dict[str, Any]:
    path = run / "metadata.json"
    try:
        meta = json.loads(path.read_text())
    except FileNotFoundError:
        raise ExportError(f"{path}: missing (not a run folder?)") from None
    except (OSError, ValueError) as exc:
        raise ExportError(f"{path}: not readable JSON ({type(exc).__name__})") from None
    if not isinstance(meta, dict):
        raise ExportError(f"{path}: not a JSON object")
    return meta


def build_spec(run: Path, actor: Actor, cfg: Any, layout: list[dict[str, Any]],
               start: dict[str, float], meta: dict[str, Any], model: str = MODEL
               ) -> dict[str, Any]:
    """controller.json: what goes in, what comes out, the loop around the network, the network,
    the normalisation and where it all came from."""
    env_kwargs = cfg.env_kwargs()
    return {
        "format": "jsbsim-mxs controller", "version": SPEC_VERSION,
        "observation": _observation_spec(actor, layout, env_kwargs),
        "action": _action_spec(actor),
        "controller": _controller_spec(start, env_kwargs),
        "network": _network_spec(actor),
        "normalisation": _normalisation_spec(actor),
        "provenance": _provenance_spec(run, cfg, meta, model),
        "files": {},
    }


def _observation_spec(actor: Actor, layout: list[dict[str, Any]],
                      env_kwargs: dict[str, Any]) -> dict[str, Any]:
    sizes = actor.sizes
    manoeuvres = list(env_kwargs.get("manoeuvres") or ())
    return {
        "size": sizes[0], "dtype": "float32", "entries": layout,
        "one_hot": manoeuvres,
        "notes": "Position is re-based to zero when a manoeuvre starts. Body axes: x "
                 "forward, y right, z down. Body velocities are ground-relative (inertial), "
                 "air data air-relative. Bounds the env treats as divergence: |position| "
                 "<= 1000 m, |body velocity| <= 100 m/s, |rate| <= 50 rad/s, airspeed <= "
                 "60 m/s.",
    }


def _action_spec(actor: Actor) -> dict[str, Any]:
    sizes = actor.sizes
    low, high = actor.low.tolist(), actor.high.tolist()
    return {
        "size": sizes[-1], "dtype": "float32",
        "entries": [
            {"index": 0, "name": "elevator_rate", "unit": "rad/s", "low": low[0],
             "high": high[0], "description": "elevator deflection rate, positive = "
             "trailing edge up = nose up (±60°/s)"},
            {"index": 1, "name": "throttle", "unit": "1", "low": low[1], "high": high[1],
             "description": "throttle, set directly"}],
        "clamp": "the network's output is clamped to [low, high] (float32) in every form",
    }


def _controller_spec(start: dict[str, float], env_kwargs: dict[str, Any]) -> dict[str, Any]:
    """The loop the network sits in: limits, integration of the rate, reset, what it was
    trained with."""
    return {
        "control_period_s": physics.CONTROL_DT,
        "rate_limit_rad_s": MAX_RATE, "elevator_limit_rad": MAX_ELEVATOR,
        "throttle_limits": [0.0, 1.0],
        "reset_elevator_rad": start["elevator"], "start_throttle": start["throttle"],
        "loop": "each period: action = network(obs); rate = clamp(action[0], ±rate_limit); "
                "throttle = clamp(action[1], 0, 1); elevator = clamp(elevator + rate × "
                "period, ±elevator_limit) in float64; command elevator (position) and "
                "throttle",
        "reset": "elevator = the position at engagement (the run's episodes began at "
                 "reset_elevator_rad, the trim elevator)",
        "outputs": ["elevator (rad)", "elevator_rate (rad/s)", "throttle (0..1)"],
        "actuator": "trained through the aircraft's servo model (lag, rate limit): the "
                    "elevator output is the servo's command" if env_kwargs.get("actuator")
                    else "trained with the elevator at its commanded position (no servo "
                         "model); a real servo adds its lag",
        "wind": "trained in wind (see the run's config.toml)"
                if env_kwargs.get("wind") or env_kwargs.get("wind_randomisation")
                else "trained in still air",
    }


def _network_spec(actor: Actor) -> dict[str, Any]:
    sizes = actor.sizes
    n_params = sum(w.size + b.size for w, b in zip(actor.weights, actor.biases, strict=True))
    return {
        "algorithm": actor.algorithm, "policy_class": actor.policy_class,
        "layers": sizes, "activation": actor.activation,
        **({"heads": {
            "count": actor.heads,
            "gate": "before the output layer, the last hidden layer's n outputs go to slot k "
                    f"of {actor.heads} (a vector of {actor.heads} x n, zeros in the other "
                    "slots), k the index of the largest of the network input's last "
                    f"{actor.heads} elements (the one-hot, after any normalisation): an "
                    "output layer per manoeuvre"}} if actor.heads > 1 else {}),
        "output": {"clamp": "clamp to the action box",
                   "tanh": "tanh, rescaled to the action box, clamped"}[actor.output],
        "parameters": int(n_params), "weights_bytes": int(4 * n_params),
        "dtype": "float32",
    }


def _normalisation_spec(actor: Actor) -> dict[str, Any] | None:
    if actor.obs_mean is None:
        return None
    return {"mean": actor.obs_mean.tolist(), "std": actor.obs_std.tolist(),
            "clip": actor.obs_clip,
            "formula": "clip((obs - mean) / std, -clip, clip) in float64, then float32; "
                       "std = sqrt(var + epsilon) of the run's VecNormalize",
            "source": "vecnormalize.pkl"}


def _provenance_spec(run: Path, cfg: Any, meta: dict[str, Any], model: str) -> dict[str, Any]:
    exporter = _git_state()
    return {
        "run": str(run.resolve()), "description": cfg.description, "preset": _preset_of(cfg),
        "model": model, "model_sha256": _sha256((run / model).read_bytes()),
        "run_git_commit": meta.get("git_commit"), "run_git_dirty": meta.get("git_dirty"),
        "fits_sha256": meta.get("fits_sha256"), "seed": meta.get("seed"),
        "timesteps": meta.get("timesteps_done"),
        "exporter_git_commit": exporter["git_commit"],
        "exporter_git_dirty": exporter["git_dirty"],
    }


def _lateral_actions(spec: dict[str, Any], actor: Actor, env: Any) -> None:
    """A 6-DoF (MXS6-v0) controller's aileron and rudder: positions, commanded as they come."""
    if actor.sizes[-1] != 4:
        raise ExportError(f"a 6-DoF run's actor has {actor.sizes[-1]} outputs, not 4")
    for i, (name, sign, limit) in enumerate((
            ("aileron", "positive rolls right wing down", env.max_aileron),
            ("rudder", "positive gives a rightward side force and yaws the nose left",
             env.max_rudder)), start=2):
        spec["action"]["entries"].append({
            "index": i, "name": name, "unit": "rad", "low": float(actor.low[i]),
            "high": float(actor.high[i]), "description": f"{name} position, {sign} "
            f"(±{math.degrees(limit):g}°), commanded directly"})
    ctl = spec["controller"]
    ctl["loop"] += ("; aileron = clamp(action[2], ±aileron_limit), rudder = clamp(action[3], "
                    "±rudder_limit): command them as positions")
    ctl["aileron_limit_rad"], ctl["rudder_limit_rad"] = env.max_aileron, env.max_rudder
    ctl["outputs"] += ["aileron (rad)", "rudder (rad)"]


# --- the whole export -------------------------------------------------------------------------
def _check(out: Path, actor: Actor, obs: np.ndarray, formats: tuple[str, ...]) -> float:
    """Load what was written with the torch-free runtime; it must give SB3's actions."""

    ref = actor.reference(obs)
    worst = 0.0
    backends = ["numpy"] if "npz" in formats else []
    if "onnx" in formats:
        try:
            import onnxruntime  # noqa: F401 - optional
            backends.append("onnxruntime")
        except ImportError:
            pass
    if "c" in formats and shutil.which(os.environ.get("CC") or "cc"):
        backends.append("c")  # compiled with the system's compiler, when there is one
    for backend in backends:
        err = float(np.abs(load_policy(out, backend=backend).act(obs) - ref).max())
        if not err <= TOLERANCE:
            raise ExportError(f"{backend} form differs from SB3 by {err:.2e} (> {TOLERANCE}); "
                              "nothing written")
        worst = max(worst, err)
    return worst


def check_export_folder(out: str | os.PathLike[str]) -> Path:
    """`out` if an export can be written there: new (and creatable) or an empty folder."""
    try:
        return check_output_folder(out, empty=True)
    except OutputError as exc:
        raise ExportError(f"{exc}; choose another --out or remove it") from None


def export_run(run: Path, out: Path, formats: tuple[str, ...] = FORMATS, *,
               best: bool = False) -> dict[str, str]:
    """Write the exported controller into `out` (new or empty); returns {file: sha256}. With
    `best` the run's best_model.zip (the best of its evaluations during training) is exported
    instead of model.zip."""

    run, out = Path(run), check_export_folder(out)
    if not run.is_dir():  # before the (slow) ONNX import
        raise ExportError(f"{run}: no such run folder")
    if "onnx" in formats:
        try:
            import onnx  # noqa: F401 - optional
            import onnxscript  # noqa: F401 - torch's default ONNX exporter needs it
        except ImportError as exc:
            raise ExportError(f"ONNX export needs {exc.name}: pip install 'jsbsim-mxs[export]' "
                              "(or leave onnx out of --format)") from None
    try:
        cfg = load_run_config(run)
    except RunError as exc:
        raise ExportError(str(exc)) from None
    six_dof = bool(cfg.env["six_dof"])
    meta = _read_metadata(run)
    name = BEST_MODEL if best else MODEL
    actor = load_actor(run, name)
    env_kwargs = cfg.env_kwargs()
    # What each element means does not depend on the air or the sensors: the layout is checked
    # on the true state, without the run's wind, airframe, latency or sensor errors.
    env = cfg.env_class()(**{k: v for k, v in env_kwargs.items() if k not in DISTURBANCE_KEYS})
    layout = observation_layout(env_kwargs, six_dof)
    _check_layout(env, layout)
    obs0, info = env.reset(seed=0)
    if layout and len(layout) != actor.sizes[0]:
        raise ExportError(f"{run / name}: takes {actor.sizes[0]} observations but "
                          f"{run / 'config.toml'} makes {len(layout)}")
    spec = build_spec(run, actor, cfg, layout,
                      {"elevator": float(info["elevator"]), "throttle": float(info["throttle"])},
                      meta, name)
    if six_dof:
        _lateral_actions(spec, actor, env)
    limits = {"control_period_s": spec["controller"]["control_period_s"],
              "rate_limit_rad_s": spec["controller"]["rate_limit_rad_s"],
              "elevator_limit_rad": spec["controller"]["elevator_limit_rad"],
              "reset_elevator_rad": spec["controller"]["reset_elevator_rad"]}
    files: dict[str, bytes] = {}
    if "onnx" in formats:
        files["policy.onnx"] = _onnx_bytes(actor)
    if "npz" in formats:
        files["policy.npz"] = _npz_bytes(npz_arrays(actor, limits))
    if "c" in formats:
        header, source = c_sources(actor, spec)
        files["mxs_policy.h"], files["mxs_policy.c"] = header.encode(), source.encode()
    spec["files"] = {name: _sha256(data) for name, data in files.items()}
    files["policy.json"] = (json.dumps(spec, indent=2, ensure_ascii=False) + "\n").encode()

    try:
        make_folder(out.parent)
    except OutputError as exc:
        raise ExportError(str(exc)) from None
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        for name, data in files.items():
            (tmp / name).write_bytes(data)
        obs = np.concatenate([obs0[None], random_observations(layout, 2000)])
        _check(tmp, actor, obs, formats)
        umask = os.umask(0)
        os.umask(umask)
        tmp.chmod(0o777 & ~umask)  # mkdtemp makes it private; the export is an ordinary folder
        if out.exists():
            out.rmdir()  # empty, checked above
        os.replace(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return spec["files"] | {"policy.json": _sha256(files["policy.json"])}
