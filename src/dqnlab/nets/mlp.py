"""The multilayer perceptron with one output per action."""

from __future__ import annotations

import math

import torch
from torch import nn

from dqnlab.config import NetConfig

ACTIVATIONS: dict[str, type[nn.Module]] = {
    "relu": nn.ReLU,
    "tanh": nn.Tanh,
    "elu": nn.ELU,
    "gelu": nn.GELU,
    "silu": nn.SiLU,
}


class MLPQNet(nn.Module):
    """obs[B, *obs_shape] (flattened, float) -> q[B, n_actions]."""

    def __init__(self, in_features: int, hidden: list[int], n_actions: int, activation: str):
        super().__init__()
        layers: list[nn.Module] = [nn.Flatten()]
        width = in_features
        for h in hidden:
            layers += [nn.Linear(width, h), ACTIVATIONS[activation]()]
            width = h
        layers.append(nn.Linear(width, n_actions))
        self.layers = nn.Sequential(*layers)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.layers(obs.float())


def build_mlp(cfg: NetConfig, obs_shape: tuple[int, ...], n_actions: int) -> nn.Module:
    return MLPQNet(math.prod(obs_shape), list(cfg.hidden), n_actions, cfg.activation)
