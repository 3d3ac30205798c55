"""A 1D convolution over LIDAR beams, for flat observations of k scans of B beams followed by extra features
(CrowdNav: ``lidar_history`` scans of ``num_beams`` ranges, then the goal's distance and bearing and the robot's
velocities, 5 values). Long et al. 2018 stack the last 3 scans as the channels of a 1D convolution over the
beams; padding is circular because a 360-degree scan has no edge (the last beam is the first one's neighbour).
The convolutions' features are flattened, go through net.conv1d_dense's layers if it has any (Long et al. put
a 256-unit layer there, so the scan is compressed before the goal and velocity join it), and are joined with the
extra features before net.hidden's dense layers.
"""

from __future__ import annotations

import torch
from torch import nn

from dqnlab.config import NetConfig
from dqnlab.nets.heads import MLPTrunk
from dqnlab.nets.mlp import ACTIVATIONS


def layout(cfg: NetConfig, obs_shape: tuple[int, ...]) -> tuple[int, int, int]:
    """(beams, scans, extra) of a flat observation, from net.conv1d_beams / conv1d_scans / conv1d_extra (one of
    the first two may be null: the observation's size gives it). ValueError naming the fields where they do not
    add up to the observation."""
    if len(obs_shape) != 1:
        raise ValueError(f"net.family = 'conv1d' needs flat observations (k scans of B beams, then "
                         f"net.conv1d_extra features), got shape {tuple(obs_shape)}")
    size, extra = int(obs_shape[0]), cfg.conv1d_extra
    beams, scans = cfg.conv1d_beams, cfg.conv1d_scans
    lidar = size - extra
    if lidar < 1:
        raise ValueError(f"net.conv1d_extra = {extra}: the observations have only {size} values")
    if beams is None and scans is None:
        raise ValueError("net.conv1d_beams and net.conv1d_scans are both null: set at least one (CrowdNav: the "
                         "env's num_beams and lidar_history)")
    if beams is None:
        beams = lidar // scans
    if scans is None:
        scans = lidar // beams
    if scans < 1 or beams < 1 or beams * scans != lidar:
        raise ValueError(f"net.conv1d_scans x net.conv1d_beams + net.conv1d_extra = {cfg.conv1d_scans} x "
                         f"{cfg.conv1d_beams} + {extra} does not make the {size} values of an observation "
                         f"(CrowdNav: lidar_history x num_beams + 5)")
    return beams, scans, extra


class Conv1dTrunk(nn.Module):
    """obs (N, scans * beams + extra) -> features (N, hidden[-1]): scan j is channel j of a 1D signal over the
    beams; each layer of net.conv1d_layers is a circular-padded convolution and the activation; the flat features
    go through net.conv1d_dense's layers (none by default), then, joined with the extra ones, through
    net.hidden's dense layers."""

    def __init__(self, cfg: NetConfig, obs_shape: tuple[int, ...]):
        super().__init__()
        self.beams, self.scans, self.extra = layout(cfg, obs_shape)
        self.lidar = self.beams * self.scans
        channels, length = self.scans, self.beams
        self.convs = nn.ModuleList()
        for out, kernel, stride in cfg.conv1d_layers:
            if length < kernel // 2 + 1:
                raise ValueError(f"net.conv1d_layers = {[list(x) for x in cfg.conv1d_layers]}: a scan of "
                                 f"{self.beams} beams is down to {length} before the kernel of {kernel}; use fewer "
                                 "layers or smaller strides")
            self.convs.append(nn.Conv1d(channels, out, kernel, stride, padding=kernel // 2,
                                        padding_mode="circular"))
            channels, length = out, (length - 1) // stride + 1  # "same" padding for an odd kernel
        self.activation = ACTIVATIONS[cfg.activation]
        self.conv_features = channels * length
        self.scan_dense = MLPTrunk(self.conv_features, list(cfg.conv1d_dense), cfg.activation, cfg.dropout)
        self.dense = MLPTrunk(self.scan_dense.out_features + self.extra, list(cfg.hidden), cfg.layer_activations,
                              cfg.dropout)
        self.out_features = self.dense.out_features

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        x = obs.float()
        h = x[:, :self.lidar].reshape(x.shape[0], self.scans, self.beams)
        for conv in self.convs:
            h = self.activation(conv(h))
        return self.dense(torch.cat([self.scan_dense(h.flatten(1)), x[:, self.lidar:]], dim=1))
