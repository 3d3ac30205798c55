"""Q-networks by name. ``build_qnet(cfg, obs_shape, n_actions)`` returns a module mapping obs[B, ...] -> q[B, A].

A plain MLP with one output per action (no dropout) is ``MLPQNet``, whose gradients the agent computes in
closed form; every other combination of trunk (mlp, cnn, conv1d over LIDAR beams) and head (shared, per-action,
dueling) is composed from ``heads.py``, and ``action-in-input`` is a network of its own. With ``net.noisy`` the
head's linear layers become noisy ones (``nets/noisy.py``). ``agent.distributional`` (c51, qr, iqn)
gives the networks of ``distributional.py``.
"""

from __future__ import annotations

import math

from torch import nn

from dqnlab.config import AgentConfig, NetConfig
from dqnlab.nets.cnn import CNNTrunk
from dqnlab.nets.conv1d import Conv1dTrunk
from dqnlab.nets.distributional import build_distributional
from dqnlab.nets.heads import (
    ActionInInputQNet,
    DuelingHead,
    MLPTrunk,
    PerActionHead,
    SharedHead,
    TrunkHeadQNet,
)
from dqnlab.nets.mlp import MLPQNet
from dqnlab.nets.noisy import make_head_noisy


def _head(cfg: NetConfig, in_features: int, n_actions: int) -> nn.Module:
    if cfg.head == "shared":
        return SharedHead(in_features, n_actions)
    if cfg.head == "per-action":
        return PerActionHead(in_features, n_actions, list(cfg.head_hidden), cfg.activation)
    return DuelingHead(in_features, n_actions, list(cfg.head_hidden), cfg.activation)


def build_qnet(cfg: NetConfig, obs_shape: tuple[int, ...], n_actions: int,
               agent: AgentConfig | None = None) -> nn.Module:
    """The network ``cfg`` names; with ``agent.distributional`` other than 'none', its distributional form
    (nets/distributional.py: forward still gives q[B, A], the mean; ``dist`` the distribution); with
    ``net.noisy`` its head's linear layers noisy."""
    obs_shape, n_actions = tuple(obs_shape), int(n_actions)
    if agent is not None and agent.distributional != "none":
        net = build_distributional(cfg, agent, obs_shape, n_actions, _head)
    else:
        net = _build(cfg, obs_shape, n_actions)
    return make_head_noisy(net, cfg.noisy_sigma0) if cfg.noisy else net


def _build(cfg: NetConfig, obs_shape: tuple[int, ...], n_actions: int) -> nn.Module:
    if cfg.family == "cnn":
        trunk: nn.Module = CNNTrunk(obs_shape, cfg.cnn)
        return TrunkHeadQNet(trunk, _head(cfg, trunk.out_features, n_actions))
    if cfg.family == "conv1d":
        trunk = Conv1dTrunk(cfg, obs_shape)
        return TrunkHeadQNet(trunk, _head(cfg, trunk.out_features, n_actions))
    in_features = math.prod(obs_shape)
    if cfg.head == "action-in-input":
        return ActionInInputQNet(in_features, n_actions, list(cfg.hidden), cfg.layer_activations,
                                 cfg.dropout)
    if cfg.head == "shared" and cfg.dropout == 0 and not cfg.noisy:
        return MLPQNet(in_features, list(cfg.hidden), n_actions, cfg.layer_activations)
    trunk = MLPTrunk(in_features, list(cfg.hidden), cfg.layer_activations, cfg.dropout)
    return TrunkHeadQNet(trunk, _head(cfg, trunk.out_features, n_actions))
