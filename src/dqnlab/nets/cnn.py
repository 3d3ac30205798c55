"""Convolutional trunks for pixel observations; uint8 pixels are scaled to [0, 1] inside the network."""

from __future__ import annotations

import torch
from torch import nn

# (out channels, kernel, stride) per conv layer, then the width of the dense layer
CNN_SPECS: dict[str, tuple[list[tuple[int, int, int]], int]] = {
    "nature": ([(32, 8, 4), (64, 4, 2), (64, 3, 1)], 512),  # Mnih et al. 2015, for 84x84 stacks
    "small": ([(16, 5, 2), (32, 3, 2)], 256),  # for small crops (study 001's thighs and lower torso)
}


class CNNTrunk(nn.Module):
    """obs (B, C, H, W) or (B, H, W) -> features (B, dense); the flattened size is computed from the shape."""

    def __init__(self, obs_shape: tuple[int, ...], kind: str):
        super().__init__()
        if len(obs_shape) not in (2, 3):
            raise ValueError(f"net.family = 'cnn' needs image observations (C, H, W) or (H, W), got {obs_shape}")
        channels = 1 if len(obs_shape) == 2 else obs_shape[0]
        convs, dense = CNN_SPECS[kind]
        layers: list[nn.Module] = []
        for out, k, stride in convs:
            layers += [nn.Conv2d(channels, out, k, stride), nn.ReLU()]
            channels = out
        self.convs = nn.Sequential(*layers, nn.Flatten())
        with torch.no_grad():
            flat = self.convs(torch.zeros(1, *self._chw(obs_shape))).shape[1]
        self.dense = nn.Sequential(nn.Linear(flat, dense), nn.ReLU())
        self.out_features = dense

    @staticmethod
    def _chw(obs_shape: tuple[int, ...]) -> tuple[int, ...]:
        return (1, *obs_shape) if len(obs_shape) == 2 else tuple(obs_shape)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        x = obs.float() / 255.0 if obs.dtype == torch.uint8 else obs.float()
        if x.dim() == 3:
            x = x.unsqueeze(1)
        return self.dense(self.convs(x))
