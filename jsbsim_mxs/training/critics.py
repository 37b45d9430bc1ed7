"""A value network per demanded manoeuvre (``policy.critic = "per_manoeuvre"``; PPO, runs F, G).

SB3's MlpPolicy fits one value network to every manoeuvre's returns. A descent's returns span
-1000..130, a hover's 0..110 and mostly 0..5 while it learns, so the descent's errors set the
shared layers' gradients and the hover's values stay noise: with advantages normalised per
manoeuvre (``train.advantage_norm``) that noise is blown up to the hover's whole policy signal.
Here the critic is one MLP per manoeuvre (each ``policy.depth`` x ``policy.width``, over the whole
observation), and a state's value comes from the MLP of the manoeuvre its one-hot demands. The
networks share no weight, and Adam steps each weight by its own gradient's scale, so neither
manoeuvre's returns set the other's fit. The actor is SB3's, unchanged, so evaluation, the
lock-step runner and the exporter read it as they read any PPO MlpPolicy.

The demanded manoeuvre is the largest of the observation's last ``n_manoeuvres`` elements, as in
``algorithms.normalize_advantages_per_manoeuvre`` (it holds with ``normalize.obs`` too). The
critic's latent is the chosen MLP's output in that manoeuvre's slot and zeros elsewhere, so SB3's
one linear value head becomes one head per manoeuvre (its bias is common to all).
"""

from __future__ import annotations

from typing import Any

import torch
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.torch_layers import MlpExtractor
from stable_baselines3.common.utils import get_device
from torch import nn


class PerManoeuvreCriticExtractor(MlpExtractor):
    """SB3's actor MLP, and one critic MLP per manoeuvre whose latents are masked by the one-hot."""

    def __init__(self, feature_dim: int, net_arch: list[int] | dict[str, list[int]],
                 activation_fn: type[nn.Module], device: torch.device | str,
                 n_manoeuvres: int) -> None:
        pi = net_arch.get("pi", []) if isinstance(net_arch, dict) else list(net_arch)
        vf = net_arch.get("vf", []) if isinstance(net_arch, dict) else list(net_arch)
        super().__init__(feature_dim, {"pi": list(pi), "vf": []}, activation_fn, device)
        if n_manoeuvres < 2 or n_manoeuvres > feature_dim:
            raise ValueError(f"n_manoeuvres must be 2..{feature_dim}, got {n_manoeuvres}")
        self.n_manoeuvres = n_manoeuvres
        nets = []
        for _ in range(n_manoeuvres):
            layers: list[nn.Module] = []
            last = feature_dim
            for width in vf:
                layers += [nn.Linear(last, width), activation_fn()]
                last = width
            nets.append(nn.Sequential(*layers))
        self.value_net = nn.ModuleList(nets).to(get_device(device))
        self.latent_dim_vf = n_manoeuvres * (vf[-1] if vf else feature_dim)

    def demanded(self, features: torch.Tensor) -> torch.Tensor:
        """The one-hot (as floats) of each row's demanded manoeuvre."""
        which = features[..., -self.n_manoeuvres:].argmax(dim=-1)
        return nn.functional.one_hot(which, self.n_manoeuvres).to(features.dtype)

    def forward_critic(self, features: torch.Tensor) -> torch.Tensor:
        latents = torch.stack([net(features) for net in self.value_net], dim=-2)
        return (latents * self.demanded(features).unsqueeze(-1)).flatten(-2)


class PerManoeuvreCriticPolicy(ActorCriticPolicy):
    """ActorCriticPolicy (MlpPolicy) with ``PerManoeuvreCriticExtractor``; saved and loaded by
    SB3 like any policy (``n_manoeuvres`` is one of its constructor keywords)."""

    def __init__(self, *args: Any, n_manoeuvres: int, **kwargs: Any) -> None:
        self.n_manoeuvres = n_manoeuvres
        super().__init__(*args, **kwargs)

    def _build_mlp_extractor(self) -> None:
        self.mlp_extractor = PerManoeuvreCriticExtractor(
            self.features_dim, self.net_arch, self.activation_fn, self.device, self.n_manoeuvres)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data["n_manoeuvres"] = self.n_manoeuvres
        return data
