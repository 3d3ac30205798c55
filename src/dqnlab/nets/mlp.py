"""The multilayer perceptron with one output per action."""

from __future__ import annotations

from collections.abc import Callable

import torch
import torch.nn.functional as F
from torch import nn

ACTIVATIONS: dict[str, Callable[[torch.Tensor], torch.Tensor]] = {
    "relu": torch.relu,
    "tanh": torch.tanh,
    "elu": F.elu,
    "gelu": F.gelu,
    "silu": F.silu,
}


class MLPQNet(nn.Module):
    """obs[B, *obs_shape] (flattened, float) -> q[B, n_actions].

    The forward pass calls ``F.linear`` on the layers' tensors instead of chaining modules: for the small networks
    DQN uses on vector observations, module dispatch costs as much as the arithmetic."""

    def __init__(self, in_features: int, hidden: list[int], n_actions: int, activation: str):
        super().__init__()
        widths = [in_features, *hidden]
        self.hidden = nn.ModuleList(nn.Linear(a, b) for a, b in zip(widths[:-1], widths[1:], strict=True))
        self.out = nn.Linear(widths[-1], n_actions)
        self.activation = ACTIVATIONS[activation]

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        x = obs.float()
        if x.dim() > 2:
            x = x.flatten(1)
        act = self.activation
        for layer in self.hidden:
            x = act(F.linear(x, layer.weight, layer.bias))
        return F.linear(x, self.out.weight, self.out.bias)

