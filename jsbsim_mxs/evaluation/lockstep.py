"""A trained policy's deterministic action, computed so that batching cannot change it.

SB3's `predict` runs the network through torch, whose matrix kernels (MKL) are chosen by batch
size: the same observation gives an action differing in the last float32 bit alone, in a batch of
2..15 and in a batch of 16 or more (measured with torch 2.13 on this machine: up to 5e-9 rad/s).
Flying many episodes in lockstep would then not reproduce the episodes flown one at a time.
`DeterministicPolicy` evaluates the same network (the actor's mean action, clipped to the action
space, as `predict(deterministic=True)` does) in float64 numpy with a fixed order of operations
per element: each layer's sum over its inputs is accumulated one input after another, every
product and addition rounded on its own, so a row's action depends on that row only. It agrees
with SB3's float32 result to float32 rounding (about 1e-7 relative).

PPO's actor gives the mean action clipped to the box; SAC's the mean squashed by tanh and TD3's
actor output (which ends in tanh), both scaled from [-1, 1] to the box, as SB3's `predict` does.
A model trained with observation normalisation (`normalize.NormalizedModel`) has its observations
normalised first, with the frozen statistics, exactly as its `predict` does.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces

_ACTIVATIONS = {"Tanh": np.tanh, "ReLU": lambda x: np.maximum(x, 0.0)}


class PolicyError(ValueError):
    """The model is not an MLP actor-critic whose deterministic action this module can compute."""


def _layer(linear: Any) -> tuple[np.ndarray, np.ndarray]:
    w = linear.weight.detach().cpu().double().numpy()  # (out, in)
    return np.ascontiguousarray(w.T), linear.bias.detach().cpu().double().numpy()


def _actor(policy: Any) -> tuple[list[Any], Any, bool, Any]:
    """(hidden modules, output layer, tanh-squashed, features extractor) of a PPO, SAC or TD3
    MlpPolicy's deterministic actor."""
    # heavy
    from stable_baselines3.common.policies import ActorCriticPolicy
    from stable_baselines3.sac.policies import SACPolicy
    from stable_baselines3.td3.policies import TD3Policy
    from torch import nn

    if isinstance(policy, ActorCriticPolicy):
        # squash_output (with gSDE): the deterministic action is tanh of the mean, rescaled
        return (list(policy.mlp_extractor.policy_net), policy.action_net,
                bool(policy.squash_output), policy.pi_features_extractor)
    if isinstance(policy, SACPolicy):
        actor = policy.actor
        if actor.use_sde:
            raise PolicyError("SAC with gSDE is not supported")
        return list(actor.latent_pi), actor.mu, True, actor.features_extractor
    if isinstance(policy, TD3Policy):
        mods = list(policy.actor.mu)
        if len(mods) < 2 or not isinstance(mods[-1], nn.Tanh):
            raise PolicyError("the TD3 actor does not end in tanh")
        return mods[:-2], mods[-2], True, policy.actor.features_extractor
    raise PolicyError(f"{type(policy).__name__}: only PPO, SAC and TD3 MlpPolicy actors are "
                      "supported")


class DeterministicPolicy:
    """The deterministic action of an SB3 `MlpPolicy` PPO, SAC or TD3 model, row by row
    independent."""

    def __init__(self, model: Any) -> None:
        # heavy
        from stable_baselines3.common.torch_layers import FlattenExtractor
        from torch import nn

        policy = model.policy
        modules, head, self.squashed, extractor = _actor(policy)
        obs_space, act_space = policy.observation_space, policy.action_space
        if not (isinstance(obs_space, spaces.Box) and len(obs_space.shape) == 1
                and isinstance(act_space, spaces.Box) and len(act_space.shape) == 1
                and isinstance(extractor, FlattenExtractor)):
            raise PolicyError("only flat Box observations and actions are supported")
        self.normalizer = getattr(model, "obs_normalizer", None)
        self.layers: list[tuple[np.ndarray, np.ndarray, Any]] = []
        i = 0
        while i < len(modules):
            lin = modules[i]
            if not isinstance(lin, nn.Linear):
                raise PolicyError(f"unsupported layer {type(lin).__name__} in the policy network")
            act = None
            if i + 1 < len(modules) and not isinstance(modules[i + 1], nn.Linear):
                name = type(modules[i + 1]).__name__
                if name not in _ACTIVATIONS:
                    raise PolicyError(f"unsupported activation {name} in the policy network")
                act = _ACTIVATIONS[name]
                i += 1
            self.layers.append((*_layer(lin), act))
            i += 1
        if not isinstance(head, nn.Linear):
            raise PolicyError("the action head is not a linear layer")
        self.layers.append((*_layer(head), None))
        # policy.actor = "per_manoeuvre": the head's input is the latent gated by the one-hot
        mlp = getattr(policy, "mlp_extractor", None)
        self.heads = (int(mlp.n_manoeuvres) if getattr(mlp, "actor_heads", False)
                      else 1)
        self.n_obs = int(obs_space.shape[0])
        self.low = act_space.low.astype(np.float64)
        self.high = act_space.high.astype(np.float64)

    def actions(self, obs: np.ndarray) -> np.ndarray:
        """Actions (N, n_actions) for observations (N, n_obs)."""
        x = np.asarray(obs, dtype=np.float64)
        if x.ndim != 2 or x.shape[1] != self.n_obs:
            raise ValueError(f"observations must have shape (N, {self.n_obs}), got {x.shape}")
        if self.normalizer is not None:  # row by row elementwise: batching cannot change it
            x = self.normalizer(np.asarray(obs, dtype=np.float32)).astype(np.float64)
        if self.heads > 1:
            demanded = x[:, -self.heads:].argmax(axis=1)
        for i, (wt, b, act) in enumerate(self.layers):
            if self.heads > 1 and i == len(self.layers) - 1:
                gated = np.zeros((x.shape[0], self.heads, x.shape[1]))
                gated[np.arange(x.shape[0]), demanded] = x
                x = gated.reshape(x.shape[0], -1)
            # y = b + x_0 w_0 + x_1 w_1 + ..., in that order for every element: no BLAS kernel
            # whose blocking, and so whose rounding, would depend on the batch size.
            y = np.repeat(b[None, :], x.shape[0], axis=0)
            term = np.empty_like(y)
            for k in range(wt.shape[0]):
                np.multiply(x[:, k:k + 1], wt[k], out=term)
                y += term
            x = y if act is None else act(y)
        if self.squashed:  # SB3's unscale_action of the tanh output
            return self.low + 0.5 * (np.tanh(x) + 1.0) * (self.high - self.low)
        return np.clip(x, self.low, self.high)

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, None]:
        """SB3's `predict` signature (deterministic only), so `evaluate.fly_episode` takes it."""
        if not deterministic:
            raise ValueError("DeterministicPolicy only gives deterministic actions")
        obs = np.asarray(observation)
        if obs.ndim == 1:
            return self.actions(obs[None])[0], None
        return self.actions(obs), None
