"""Networks per demanded manoeuvre (PPO, runs F, G): ``policy.critic`` and ``policy.actor``.

SB3's MlpPolicy fits one value network to every manoeuvre's returns. A descent's returns span
-1000..130, a hover's 0..110 and mostly 0..5 while it learns, so the descent's errors set the
shared layers' gradients and the hover's values stay noise: with advantages normalised per
manoeuvre (``train.advantage_norm``) that noise is blown up to the hover's whole policy signal.
With ``policy.critic = "per_manoeuvre"`` the critic is one MLP per manoeuvre (each
``policy.depth`` x ``policy.width``, over the whole observation), and a state's value comes from
the MLP of the manoeuvre its one-hot demands. The networks share no weight, and Adam steps each
weight by its own gradient's scale, so neither manoeuvre's returns set the other's fit.

The actor is one network for all manoeuvres, as published. F and G start both manoeuvres from
the same states, where only the one-hot tells them apart, and the one output layer has to turn
near-equal features into a hover's pull to 90 degrees and a descent's mush at high alpha. With
``policy.actor = "per_manoeuvre"`` the hidden layers stay shared and the output layer is one per
manoeuvre: the last hidden layer's ``width`` outputs go to the demanded manoeuvre's slot of a
``K * width`` vector (zeros elsewhere), so SB3's one linear action layer over it is one
``2 x width`` weight per manoeuvre (its bias and the action noise's ``log_std`` are common). The
exporter and the lock-step runner apply the same gate.

The demanded manoeuvre is the largest of the observation's last ``n_manoeuvres`` elements, as in
``algorithms.normalize_advantages_per_manoeuvre`` (it holds with ``normalize.obs`` too: the
demanded element is the only one above its mean).
"""

from __future__ import annotations

from typing import Any

import torch
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.torch_layers import MlpExtractor
from stable_baselines3.common.utils import get_device
from torch import nn

CHOICES = ("shared", "per_manoeuvre")


def demanded(features: torch.Tensor, n_manoeuvres: int) -> torch.Tensor:
    """The one-hot (as floats) of each row's demanded manoeuvre."""
    which = features[..., -n_manoeuvres:].argmax(dim=-1, keepdim=True)
    slots = torch.arange(n_manoeuvres, device=features.device)
    return (which == slots).to(features.dtype)  # not F.one_hot: this form exports to ONNX


def gate(latents: torch.Tensor, hot: torch.Tensor) -> torch.Tensor:
    """Each row's latent in the slot its one-hot ``hot`` marks, zeros in the others, flattened:
    one latent ``[..., w]`` goes to that slot; of one per manoeuvre ``[..., K, w]`` the marked
    one stays."""
    if latents.dim() == hot.dim():
        latents = latents.unsqueeze(-2)
    return (latents * hot.unsqueeze(-1)).flatten(-2)


class PerManoeuvreExtractor(MlpExtractor):
    """SB3's MLP extractor, with a critic MLP per manoeuvre and/or the actor's latent gated by
    the one-hot (an output layer per manoeuvre)."""

    def __init__(self, feature_dim: int, net_arch: list[int] | dict[str, list[int]],
                 activation_fn: type[nn.Module], device: torch.device | str,
                 n_manoeuvres: int, critic: str = "per_manoeuvre",
                 actor: str = "shared") -> None:
        pi = net_arch.get("pi", []) if isinstance(net_arch, dict) else list(net_arch)
        vf = net_arch.get("vf", []) if isinstance(net_arch, dict) else list(net_arch)
        if critic not in CHOICES or actor not in CHOICES:
            raise ValueError(f"critic and actor must be one of {CHOICES}, got {critic!r}, "
                             f"{actor!r}")
        own_critic = critic == "per_manoeuvre"
        super().__init__(feature_dim, {"pi": list(pi), "vf": [] if own_critic else list(vf)},
                         activation_fn, device)
        if n_manoeuvres < 2 or n_manoeuvres > feature_dim:
            raise ValueError(f"n_manoeuvres must be 2..{feature_dim}, got {n_manoeuvres}")
        self.n_manoeuvres = n_manoeuvres
        self.critic_heads = own_critic
        self.actor_heads = actor == "per_manoeuvre"
        if self.actor_heads:
            self.latent_dim_pi *= n_manoeuvres
        if own_critic:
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
        return demanded(features, self.n_manoeuvres)

    def forward(self, features: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        hot = self.demanded(features)  # once for both halves
        return self._actor(features, hot), self._critic(features, hot)

    def forward_actor(self, features: torch.Tensor) -> torch.Tensor:
        return self._actor(features, self.demanded(features))

    def forward_critic(self, features: torch.Tensor) -> torch.Tensor:
        return self._critic(features, self.demanded(features))

    def _actor(self, features: torch.Tensor, hot: torch.Tensor) -> torch.Tensor:
        latent = self.policy_net(features)
        return gate(latent, hot) if self.actor_heads else latent

    def _critic(self, features: torch.Tensor, hot: torch.Tensor) -> torch.Tensor:
        if not self.critic_heads:
            return self.value_net(features)
        return gate(torch.stack([net(features) for net in self.value_net], dim=-2), hot)


class GatedActor(nn.Module):
    """The deterministic actor of ``policy.actor = "per_manoeuvre"`` as one module (hidden
    layers, gate, output layer), for the exporter's ONNX form."""

    def __init__(self, hidden: nn.Module, output: nn.Module, n_manoeuvres: int) -> None:
        super().__init__()
        self.hidden, self.output, self.n_manoeuvres = hidden, output, n_manoeuvres

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        return self.output(gate(self.hidden(features), demanded(features, self.n_manoeuvres)))


class PerManoeuvrePolicy(ActorCriticPolicy):
    """ActorCriticPolicy (MlpPolicy) with ``PerManoeuvreExtractor``; saved and loaded by SB3
    like any policy (``n_manoeuvres``, ``critic`` and ``actor`` are constructor keywords)."""

    def __init__(self, *args: Any, n_manoeuvres: int, critic: str = "per_manoeuvre",
                 actor: str = "shared", **kwargs: Any) -> None:
        self.n_manoeuvres, self.critic, self.actor = n_manoeuvres, critic, actor
        super().__init__(*args, **kwargs)

    def _build_mlp_extractor(self) -> None:
        self.mlp_extractor = PerManoeuvreExtractor(
            self.features_dim, self.net_arch, self.activation_fn, self.device,
            self.n_manoeuvres, self.critic, self.actor)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(n_manoeuvres=self.n_manoeuvres, critic=self.critic, actor=self.actor)
        return data


class PerManoeuvreCriticPolicy(PerManoeuvrePolicy):
    """The name models saved before ``policy.actor`` existed load by: a critic per manoeuvre."""
