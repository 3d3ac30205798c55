"""Trunks and heads: the parts every non-plain Q-network is built from (``nets.build_qnet`` composes them).

A trunk maps obs[B, ...] to features[B, F]; a head maps features to q[B, A]. The action-in-input network is the
exception: the action enters with the state, so it is a whole network of its own (it still maps obs -> q[B, A],
evaluating every action in one batched pass).
"""

from __future__ import annotations

import math

import torch
from torch import nn

from dqnlab.nets.mlp import ACTIVATIONS, per_layer


class MLPTrunk(nn.Module):
    """Linear + activation (+ dropout) per hidden width; features[B, hidden[-1]] (the flat input if no layers).
    ``activation``: one name for every layer, or a list of one per layer."""

    def __init__(self, in_features: int, hidden: list[int], activation: str | list[str], dropout: float):
        super().__init__()
        widths = [in_features, *hidden]
        self.layers = nn.ModuleList(nn.Linear(a, b) for a, b in zip(widths[:-1], widths[1:], strict=True))
        self.activation_names = per_layer(activation, len(hidden))
        self.activations = [ACTIVATIONS[name] for name in self.activation_names]
        self.dropout = nn.Dropout(dropout) if dropout > 0 else nn.Identity()
        self.out_features = widths[-1]

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        x = obs.float().flatten(1)
        for layer, act in zip(self.layers, self.activations, strict=True):
            x = self.dropout(act(layer(x)))
        return x


class SharedHead(nn.Module):
    """One output per action."""

    def __init__(self, in_features: int, n_actions: int):
        super().__init__()
        self.out = nn.Linear(in_features, n_actions)

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        return self.out(features)


class PerActionHead(nn.Module):
    """Study 000: each action has hidden layers of its own on the shared trunk, ending in one value. The heads are
    stored stacked (A, out, in) and run in one batched product, so the network never loops over actions; the
    output for action a depends only on head a's weights, so a loss on a moves head a and the trunk alone."""

    def __init__(self, in_features: int, n_actions: int, hidden: list[int], activation: str):
        super().__init__()
        widths = [in_features, *hidden, 1]
        self.weights = nn.ParameterList()
        self.biases = nn.ParameterList()
        for a, b in zip(widths[:-1], widths[1:], strict=True):
            bound = 1 / math.sqrt(a)  # nn.Linear's default initialisation, per head
            self.weights.append(nn.Parameter(torch.empty(n_actions, b, a).uniform_(-bound, bound)))
            self.biases.append(nn.Parameter(torch.empty(n_actions, b).uniform_(-bound, bound)))
        self.activation = ACTIVATIONS[activation]

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        x = features.unsqueeze(1).expand(-1, self.weights[0].shape[0], -1)  # (B, A, F)
        last = len(self.weights) - 1
        for i, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            x = torch.einsum("bai,aoi->bao", x, w) + b
            if i < last:
                x = self.activation(x)
        return x.squeeze(2)  # (B, A)


class DuelingHead(nn.Module):
    """Wang et al. 2016: q = V(s) + A(s, a) - mean_a A(s, a), from two streams on the shared features."""

    def __init__(self, in_features: int, n_actions: int, hidden: list[int], activation: str):
        super().__init__()
        self.value = MLPTrunk(in_features, hidden, activation, 0.0)
        self.advantage = MLPTrunk(in_features, hidden, activation, 0.0)
        self.value_out = nn.Linear(self.value.out_features, 1)
        self.advantage_out = nn.Linear(self.advantage.out_features, n_actions)

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        v = self.value_out(self.value(features))
        a = self.advantage_out(self.advantage(features))
        return v + a - a.mean(dim=1, keepdim=True)


class TrunkHeadQNet(nn.Module):
    """obs -> trunk -> head -> q[B, A]."""

    def __init__(self, trunk: nn.Module, head: nn.Module):
        super().__init__()
        self.trunk = trunk
        self.head = head

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.head(self.trunk(obs))


class ActionInInputQNet(nn.Module):
    """Study 000: Q(s, a) = f([s, one_hot(a)]), one value out. All actions are evaluated in one pass: the state is
    tiled over the actions inside, so to the agent it is a network like any other, obs[B, ...] -> q[B, A]."""

    def __init__(self, in_features: int, n_actions: int, hidden: list[int], activation: str | list[str],
                 dropout: float):
        super().__init__()
        self.n_actions = n_actions
        self.body = MLPTrunk(in_features + n_actions, hidden, activation, dropout)
        self.out = nn.Linear(self.body.out_features, 1)
        self.register_buffer("eye", torch.eye(n_actions), persistent=False)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        x = obs.float().flatten(1)
        b, a = x.shape[0], self.n_actions
        tiled = torch.cat([x.unsqueeze(1).expand(b, a, -1), self.eye.unsqueeze(0).expand(b, a, a)], dim=2)
        return self.out(self.body(tiled.reshape(b * a, -1))).view(b, a)
