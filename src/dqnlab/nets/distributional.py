"""Distributional Q-networks: a distribution of returns per action instead of one value.

Each network keeps the contract of every Q-network, ``forward(obs) -> q[B, A]`` (the mean of the distribution),
so acting, evaluation, record_values and loading a policy work unchanged; ``dist`` gives the distribution the
learner needs (agent/distributional.py):

- ``CategoricalQNet`` (C51, Bellemare et al. 2017): logits[B, A, atoms] on a fixed support; q = sum_i p_i z_i.
- ``QuantileQNet`` (QR-DQN, Dabney et al. 2018a): quantiles[B, A, N] at the fixed fractions (2i + 1) / 2N;
  q = their mean.
- ``ImplicitQuantileQNet`` (IQN, Dabney et al. 2018b): quantiles[B, A, T] at fractions taus[B, T] given as input:
  the trunk's features psi(s) are multiplied by an embedding phi(tau) = relu(W cos(pi i tau) + b),
  i = 0..n-1, before the trunk's last layer (the Atari network's 512-wide dense layer; an MLP's last hidden
  layer), then any head maps them to one value per action. ``forward`` takes the mean over ``act_taus`` evenly
  spaced fractions (the midpoints (2k + 1) / 2K), so a loaded policy is deterministic.

Trunks are the ones of plain networks (MLP, CNN); heads are shared, per-action and dueling (dueling: a value
stream [B, 1, N] plus advantages [B, A, N] minus their mean over actions, on logits for C51 as in Rainbow).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import torch
from torch import nn

from dqnlab.config import AgentConfig, NetConfig
from dqnlab.nets.cnn import CNNTrunk
from dqnlab.nets.conv1d import Conv1dTrunk
from dqnlab.nets.heads import DuelingHead, MLPTrunk, PerActionHead, SharedHead


def cosine_features(taus: torch.Tensor, n: int) -> torch.Tensor:
    """cos(pi * i * tau) for i = 0..n-1: taus[..., T] -> [..., T, n] (IQN's embedding before its linear layer)."""
    i = torch.arange(n, device=taus.device, dtype=taus.dtype)
    return torch.cos(math.pi * taus.unsqueeze(-1) * i)


def quantile_midpoints(n: int, device: torch.device | str | None = None) -> torch.Tensor:
    """The fractions (2i + 1) / 2n, i = 0..n-1: QR-DQN's quantile fractions, IQN's fixed ones for the mean."""
    return (torch.arange(n, device=device, dtype=torch.float32) + 0.5) / n


# ---------------------------------------------------------------- heads: features[B, F] -> [B, A, N]


class SharedDistHead(SharedHead):
    """A * N outputs, [B, A, N]."""

    def __init__(self, in_features: int, n_actions: int, n: int):
        super().__init__(in_features, n_actions * n)
        self.shape = (n_actions, n)

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        return super().forward(features).view(-1, *self.shape)


class PerActionDistHead(PerActionHead):
    """Study 000's heads, each ending in N outputs instead of one."""

    def __init__(self, in_features: int, n_actions: int, n: int, hidden: list[int], activation: str):
        super().__init__(in_features, n_actions, hidden, activation)
        last = ([in_features, *hidden])[-1]
        bound = 1 / math.sqrt(last)
        self.weights[-1] = nn.Parameter(torch.empty(n_actions, n, last).uniform_(-bound, bound))
        self.biases[-1] = nn.Parameter(torch.empty(n_actions, n).uniform_(-bound, bound))
        self.shape = (n_actions, n)

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        return super().forward(features).reshape(-1, *self.shape)


class DuelingDistHead(DuelingHead):
    """Distributional dueling: V[B, 1, N] + A[B, A, N] - mean_a A[B, a, N]."""

    def __init__(self, in_features: int, n_actions: int, n: int, hidden: list[int], activation: str):
        super().__init__(in_features, n_actions * n, hidden, activation)
        self.value_out = nn.Linear(self.value.out_features, n)
        self.shape = (n_actions, n)

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        v = self.value_out(self.value(features)).unsqueeze(1)
        a = self.advantage_out(self.advantage(features)).view(-1, *self.shape)
        return v + a - a.mean(dim=1, keepdim=True)


def dist_head(cfg: NetConfig, in_features: int, n_actions: int, n: int) -> nn.Module:
    if cfg.head == "shared":
        return SharedDistHead(in_features, n_actions, n)
    if cfg.head == "per-action":
        return PerActionDistHead(in_features, n_actions, n, list(cfg.head_hidden), cfg.activation)
    if cfg.head == "dueling":
        return DuelingDistHead(in_features, n_actions, n, list(cfg.head_hidden), cfg.activation)
    raise ValueError(f"net.head = {cfg.head!r} has no distributional form; allowed: shared, per-action, dueling")


# ---------------------------------------------------------------- networks


class CategoricalQNet(nn.Module):
    """C51: ``dist(obs)`` -> logits[B, A, atoms]; ``forward(obs)`` -> q[B, A] = sum softmax(logits) * support."""

    def __init__(self, trunk: nn.Module, head: nn.Module, atoms: int, v_min: float, v_max: float):
        super().__init__()
        self.trunk, self.head = trunk, head
        self.register_buffer("support", torch.linspace(v_min, v_max, atoms), persistent=False)

    def dist(self, obs: torch.Tensor) -> torch.Tensor:
        return self.head(self.trunk(obs))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return (self.dist(obs).softmax(dim=-1) * self.support).sum(dim=-1)


class QuantileQNet(nn.Module):
    """QR-DQN: ``dist(obs)`` -> quantiles[B, A, N] at ``taus`` (the midpoints); ``forward`` -> their mean."""

    def __init__(self, trunk: nn.Module, head: nn.Module, quantiles: int):
        super().__init__()
        self.trunk, self.head = trunk, head
        self.register_buffer("taus", quantile_midpoints(quantiles), persistent=False)

    def dist(self, obs: torch.Tensor) -> torch.Tensor:
        return self.head(self.trunk(obs))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.dist(obs).mean(dim=-1)


class ImplicitQuantileQNet(nn.Module):
    """IQN: ``dist(obs, taus[B, T])`` -> quantiles[B, A, T]; ``forward(obs)`` -> the mean over ``act_taus``
    midpoints, q[B, A]."""

    def __init__(self, trunk: MLPTrunk | CNNTrunk, head: nn.Module, embedding: int, act_taus: int):
        super().__init__()
        self.trunk, self.head = trunk, head
        self.n_cos = embedding
        if isinstance(trunk, CNNTrunk):
            width = trunk.dense[0].in_features
        else:
            width = trunk.layers[-1].in_features if len(trunk.layers) else trunk.out_features
        self.embed = nn.Linear(embedding, width)
        self.register_buffer("act_taus", quantile_midpoints(act_taus), persistent=False)

    def _psi(self, obs: torch.Tensor) -> torch.Tensor:
        """The trunk up to its last layer, [B, width]."""
        t = self.trunk
        if isinstance(t, CNNTrunk):
            x = obs.float() / 255.0 if obs.dtype == torch.uint8 else obs.float()
            return t.convs(x.unsqueeze(1) if x.dim() == 3 else x)
        x = obs.float().flatten(1)
        for layer, act in zip(list(t.layers)[:-1], t.activations, strict=False):
            x = t.dropout(act(layer(x)))
        return x

    def _last(self, x: torch.Tensor) -> torch.Tensor:
        t = self.trunk
        if isinstance(t, CNNTrunk):
            return t.dense(x)
        if len(t.layers):
            x = t.dropout(t.activations[-1](t.layers[-1](x)))
        return x

    def dist(self, obs: torch.Tensor, taus: torch.Tensor) -> torch.Tensor:
        psi = self._psi(obs)  # [B, W]
        b, n_taus = taus.shape
        phi = torch.relu(self.embed(cosine_features(taus, self.n_cos)))  # [B, T, W]
        x = (psi.unsqueeze(1) * phi).reshape(b * n_taus, -1)
        q = self.head(self._last(x))  # [B * T, A]
        return q.view(b, n_taus, -1).transpose(1, 2)  # [B, A, T]

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        taus = self.act_taus.unsqueeze(0).expand(len(obs), -1)
        return self.dist(obs, taus).mean(dim=-1)


def build_distributional(cfg: NetConfig, agent: AgentConfig, obs_shape: tuple[int, ...], n_actions: int,
                         plain_head: Callable[[NetConfig, int, int], nn.Module]) -> nn.Module:
    """The distributional network ``agent.distributional`` names, on the trunk ``cfg`` names; ``plain_head`` is
    build_qnet's head of one value per action (IQN's, applied per fraction)."""
    if cfg.head == "action-in-input":
        raise ValueError(f"agent.distributional = {agent.distributional!r} needs one output per action: "
                         "net.head = 'action-in-input' is not supported; allowed: 'shared', 'per-action', 'dueling'")
    kind = agent.distributional
    if cfg.family == "cnn":
        trunk: nn.Module = CNNTrunk(obs_shape, cfg.cnn)
    elif cfg.family == "conv1d":
        if kind == "iqn":
            raise ValueError("agent.distributional = 'iqn' embeds its fractions before the trunk's last layer, which "
                             "the conv1d trunk does not expose: allowed with net.family = 'conv1d': 'c51', 'qr'")
        trunk = Conv1dTrunk(cfg, obs_shape)
    else:
        trunk = MLPTrunk(math.prod(obs_shape), list(cfg.hidden), cfg.layer_activations, cfg.dropout)
    if kind == "c51":
        return CategoricalQNet(trunk, dist_head(cfg, trunk.out_features, n_actions, agent.atoms), agent.atoms,
                               agent.v_min, agent.v_max)
    if kind == "qr":
        return QuantileQNet(trunk, dist_head(cfg, trunk.out_features, n_actions, agent.quantiles), agent.quantiles)
    if kind == "iqn":
        return ImplicitQuantileQNet(trunk, plain_head(cfg, trunk.out_features, n_actions), agent.iqn_embedding,
                                    agent.iqn_act_taus)
    raise ValueError(f"agent.distributional = {kind!r}: allowed are 'none', 'c51', 'qr', 'iqn'")
