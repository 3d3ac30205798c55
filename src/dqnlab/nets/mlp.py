"""The multilayer perceptron with one output per action."""

from __future__ import annotations

from collections.abc import Callable

import torch
import torch.nn.functional as F
from torch import nn


def linear(x: torch.Tensor) -> torch.Tensor:
    """No activation: a layer whose output goes on as it is (net.activations' 'linear')."""
    return x


ACTIVATIONS: dict[str, Callable[[torch.Tensor], torch.Tensor]] = {
    "linear": linear,
    "relu": torch.relu,
    "tanh": torch.tanh,
    "elu": F.elu,
    "gelu": F.gelu,
    "silu": F.silu,
}


class MLPQNet(nn.Module):
    """obs[B, *obs_shape] (flattened, float) -> q[B, n_actions].

    The forward pass calls ``F.linear`` on the layers' tensors instead of chaining modules: for the small networks
    DQN uses on vector observations, module dispatch costs as much as the arithmetic. ``activation``: one name
    for every hidden layer, or a list of one per layer (``activation_names`` keeps them)."""

    def __init__(self, in_features: int, hidden: list[int], n_actions: int, activation: str | list[str]):
        super().__init__()
        widths = [in_features, *hidden]
        self.hidden = nn.ModuleList(nn.Linear(a, b) for a, b in zip(widths[:-1], widths[1:], strict=True))
        self.out = nn.Linear(widths[-1], n_actions)
        self.activation_names = per_layer(activation, len(hidden))
        self.activations = [ACTIVATIONS[name] for name in self.activation_names]
        # the one activation of every layer, or None where they differ
        self.activation = self.activations[0] if len(set(self.activation_names)) == 1 else None

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        x = obs.float()
        if x.dim() > 2:
            x = x.flatten(1)
        for layer, act in zip(self.hidden, self.activations, strict=True):
            x = act(F.linear(x, layer.weight, layer.bias))
        return F.linear(x, self.out.weight, self.out.bias)


def per_layer(activation: str | list[str], n_layers: int) -> list[str]:
    """One activation name per hidden layer, from one name for all or a list of one per layer."""
    if isinstance(activation, str):
        return [activation] * n_layers
    names = list(activation)
    if len(names) != n_layers:
        raise ValueError(f"activations {names}: one per hidden layer, and there are {n_layers}")
    return names

