"""Q-networks by name. ``build_qnet(cfg, obs_shape, n_actions)`` returns a module mapping obs[B, ...] -> q[B, A]."""

from __future__ import annotations

from collections.abc import Callable

from torch import nn

from dqnlab.config import NetConfig
from dqnlab.nets.mlp import build_mlp

NETS: dict[str, Callable[[NetConfig, tuple[int, ...], int], nn.Module]] = {
    "mlp": build_mlp,
}


def build_qnet(cfg: NetConfig, obs_shape: tuple[int, ...], n_actions: int) -> nn.Module:
    return NETS[cfg.name](cfg, tuple(obs_shape), int(n_actions))
