"""Noisy networks (Fortunato et al. 2018): linear layers whose weights carry learned, factorised Gaussian noise.

A ``NoisyLinear`` computes y = (mu_W + sigma_W * eps_W) x + mu_b + sigma_b * eps_b with the factorised noise of the
paper: eps_W[j, i] = f(eps_out[j]) f(eps_in[i]), eps_b[j] = f(eps_out[j]), f(e) = sign(e) sqrt(|e|), e ~ N(0, 1).
Since (sigma_W * outer(f_out, f_in)) x = f_out * (sigma_W (f_in * x)), the noisy part costs one more matrix product
and never forms a perturbed weight matrix; the same formula takes one noise draw for a whole batch (rows 1) or one
per sample (rows B: each copy of a vector env acting with its own network).

The noise is off unless it is set: a layer with no noise set computes with the mean weights mu, so evaluation,
greedy policies loaded from a checkpoint and the Q-values reports read are deterministic. The agent sets noise with
``sample_noise(net, generator, rows)`` before a forward pass and clears it with ``clear_noise(net)`` after;
``with_noise`` wraps one pass so.
``make_head_noisy`` turns a built network's head into noisy layers.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TypeVar

import torch
import torch.nn.functional as F
from torch import nn

T = TypeVar("T")


def scale_noise(e: torch.Tensor) -> torch.Tensor:
    """f(e) = sign(e) sqrt(|e|), the paper's factorised-noise function."""
    return e.sign() * e.abs().sqrt()


class NoisyLinear(nn.Module):
    """A linear layer with factorised Gaussian noise. Initialisation as in the paper for factorised noise:
    mu ~ U[-1/sqrt(p), 1/sqrt(p)], sigma = sigma0 / sqrt(p), p the number of inputs."""

    def __init__(self, in_features: int, out_features: int, sigma0: float = 0.5):
        super().__init__()
        self.in_features, self.out_features = int(in_features), int(out_features)
        bound = 1.0 / math.sqrt(in_features)
        self.weight_mu = nn.Parameter(torch.empty(out_features, in_features).uniform_(-bound, bound))
        self.weight_sigma = nn.Parameter(torch.full((out_features, in_features), sigma0 * bound))
        self.bias_mu = nn.Parameter(torch.empty(out_features).uniform_(-bound, bound))
        self.bias_sigma = nn.Parameter(torch.full((out_features,), sigma0 * bound))
        # f(eps_in) (rows, in) and f(eps_out) (rows, out), or None: the mean weights
        self.noise_in: torch.Tensor | None = None
        self.noise_out: torch.Tensor | None = None

    def extra_repr(self) -> str:
        return f"in_features={self.in_features}, out_features={self.out_features}"

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = F.linear(x, self.weight_mu, self.bias_mu)
        if self.noise_in is None:
            return y
        return y + self.noise_out * (F.linear(x * self.noise_in, self.weight_sigma) + self.bias_sigma)


def noisy_layers(net: nn.Module) -> list[NoisyLinear]:
    """The network's noisy layers, in module order (the order noise is drawn in)."""
    return [m for m in net.modules() if isinstance(m, NoisyLinear)]


def sample_noise(net: nn.Module, generator: torch.Generator, rows: int = 1) -> None:
    """Fresh factorised noise for every noisy layer of ``net``, from ``generator``: one draw shared by the whole
    batch (rows 1) or one per sample (rows = the batch size). For each layer, in module order: eps_in, then
    eps_out."""
    for layer in noisy_layers(net):
        device = layer.weight_mu.device
        e_in = torch.randn(rows, layer.in_features, generator=generator, device=device)
        e_out = torch.randn(rows, layer.out_features, generator=generator, device=device)
        layer.noise_in, layer.noise_out = scale_noise(e_in), scale_noise(e_out)


def sample_block_noise(net: nn.Module, generator: torch.Generator, block_rows: list[int]) -> None:
    """Independent noise per block of rows: block i's ``block_rows[i]`` rows share one draw (a batch that stacks
    several passes, each with noise of its own). For each layer, in module order, per block: eps_in, eps_out."""
    for layer in noisy_layers(net):
        device = layer.weight_mu.device
        ins, outs = [], []
        for rows in block_rows:
            e_in = torch.randn(1, layer.in_features, generator=generator, device=device)
            e_out = torch.randn(1, layer.out_features, generator=generator, device=device)
            ins.append(scale_noise(e_in).expand(rows, -1))
            outs.append(scale_noise(e_out).expand(rows, -1))
        layer.noise_in, layer.noise_out = torch.cat(ins), torch.cat(outs)


def clear_noise(net: nn.Module) -> None:
    """Back to the mean weights."""
    for layer in noisy_layers(net):
        layer.noise_in = layer.noise_out = None


def with_noise(net: nn.Module, generator: torch.Generator | None, fn: Callable[[], T], rows: int = 1,
               block: list[int] | None = None) -> T:
    """``fn()`` (a pass of ``net``) with fresh noise where the network is noisy (``generator`` given): one draw for
    the batch (``rows`` 1), one per row (``rows`` the batch size), or one per block of rows (``block``: e.g. the
    sizes of obs and next_obs in one pass); cleared after, so every other caller sees the mean network."""
    if generator is None:
        return fn()
    if block is None:
        sample_noise(net, generator, rows)
    else:
        sample_block_noise(net, generator, block)
    try:
        return fn()
    finally:
        clear_noise(net)


def make_head_noisy(net: nn.Module, sigma0: float) -> nn.Module:
    """Replace the ``nn.Linear`` layers of ``net.head`` (every stream of a dueling head) and of a convolutional
    trunk's dense layer (``net.trunk.dense``: with the output layer, the fully connected layers of the paper's
    Atari networks) with NoisyLinear layers of the same shapes, freshly initialised. Returns ``net``.

    A head must call its layers as modules (``layer(x)``), not read ``layer.weight``: a NoisyLinear has none."""
    parts = [getattr(net, "head", None)]
    trunk = getattr(net, "trunk", None)
    if trunk is not None and isinstance(getattr(trunk, "dense", None), nn.Module):
        parts.append(trunk.dense)
    replaced = 0
    for part in parts:
        if part is None:
            continue
        for parent in list(part.modules()):
            for name, child in list(parent.named_children()):
                if type(child) is nn.Linear:
                    layer = NoisyLinear(child.in_features, child.out_features, sigma0)
                    setattr(parent, name, layer.to(child.weight.device))
                    replaced += 1
    if replaced == 0:
        raise ValueError(f"net.noisy: {type(net).__name__} has no linear layers in a head to make noisy")
    return net
