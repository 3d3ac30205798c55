"""Distributional targets and losses as plain functions of tensors, and the gradient step that uses them.

- C51 (Bellemare et al. 2017): the target distribution r + discount * z on the fixed support, projected back onto
  it (``c51_project``), and the cross-entropy of the prediction against it (``c51_loss``).
- QR-DQN (Dabney et al. 2018a) and IQN (Dabney et al. 2018b): the quantile Huber loss over every pair of a
  predicted quantile and a target sample (``quantile_huber_loss``).

The greedy action is the argmax of the mean (``greedy_of_mean``), for acting and in the target: a* is picked by
the online net's mean with Double DQN, by the target net's otherwise, and the target net's distribution at a* is
bootstrapped. ``discount`` is per sample, so n-step and Monte-Carlo transitions need nothing more. The per-sample
loss is what prioritized replay's priorities come from (LearnInfo.td_abs). Shapes: B samples, A actions, N atoms
or quantiles.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import torch
from torch import nn

from dqnlab.agent.targets import weighted_loss
from dqnlab.nets.noisy import with_noise


def c51_project(next_probs: torch.Tensor, reward: torch.Tensor, discount: torch.Tensor, terminated: torch.Tensor,
                support: torch.Tensor) -> torch.Tensor:
    """The categorical projection of r + discount * (1 - terminated) * z onto ``support`` (N evenly spaced atoms).

    Each shifted atom Tz_j, clipped to [v_min, v_max], gives its probability p_j to the two atoms around it in
    proportion to closeness: with b = (Tz_j - v_min) / dz, atom floor(b) gets p_j (ceil(b) - b) and atom ceil(b)
    gets p_j (b - floor(b)); an atom landing on z_i exactly (floor = ceil) gives it all its mass.
    next_probs [B, N], reward / discount / terminated [B], support [N] -> probabilities [B, N]."""
    v_min, v_max = support[0], support[-1]
    dz = (v_max - v_min) / (len(support) - 1)
    shift = torch.where(terminated, 0.0, discount).unsqueeze(-1)
    tz = (reward.unsqueeze(-1) + shift * support).clamp(v_min, v_max)  # [B, N]
    b = ((tz - v_min) / dz).clamp(0, len(support) - 1)
    lower, upper = b.floor(), b.ceil()
    to_lower = next_probs * (upper - b + (lower == upper).to(b.dtype))
    to_upper = next_probs * (b - lower)
    out = torch.zeros_like(next_probs)
    out.scatter_add_(-1, lower.long(), to_lower)
    return out.scatter_add_(-1, upper.long(), to_upper)


def c51_loss(logits: torch.Tensor, target_probs: torch.Tensor) -> torch.Tensor:
    """Per-sample cross-entropy -sum_i m_i log softmax(logits)_i: logits, target_probs [B, N] -> [B]."""
    return -(target_probs * logits.log_softmax(dim=-1)).sum(dim=-1)


def quantile_huber_loss(pred: torch.Tensor, target: torch.Tensor, taus: torch.Tensor, kappa: float
                        ) -> torch.Tensor:
    """Per-sample quantile Huber loss: sum_i mean_j rho_kappa(tau_i, target_j - pred_i).

    rho_kappa(tau, u) = |tau - 1{u < 0}| * L_kappa(u) / kappa, L_kappa the Huber loss (0.5 u^2 for |u| <= kappa,
    kappa (|u| - 0.5 kappa) beyond), as Dabney et al. 2018b write it (for kappa = 1 the same as QR-DQN's).
    pred [B, N] quantiles at fractions taus ([N] or [B, N]), target [B, M] samples (no gradient) -> [B].
    The gradient flows to ``pred`` only, computed with the loss in one pass over the [B, N, M] pairs
    (``_QuantileHuber``: a third of autograd's passes); from ``SORTED_FROM`` pairs per sample on, from the sorted
    targets' prefix sums instead (``_QuantileHuberSorted``: O((N + M) log M), the same numbers)."""
    fn = _QuantileHuberSorted if pred.shape[-1] * target.shape[-1] >= SORTED_FROM else _QuantileHuber
    return fn.apply(pred, target.detach(), taus.detach(), float(kappa))


SORTED_FROM = 2048  # pairs per sample (N * M) from which the sorted form is the cheaper one (measured on a CPU)


class _QuantileHuber(torch.autograd.Function):
    """quantile_huber_loss with its gradient d/dpred_i = -mean_j |tau_i - 1{u_ij < 0}| clip(u_ij, +-kappa) / kappa
    computed in the forward pass."""

    @staticmethod
    def forward(ctx, pred, target, taus, kappa):
        u = target.unsqueeze(-2) - pred.unsqueeze(-1)  # [B, N, M]
        tau = taus.unsqueeze(-1)
        weight = torch.where(u < 0, 1.0 - tau, tau)
        clipped = u.clamp(-kappa, kappa)
        huber = u.abs_()  # |u|, then |c| (|u| - |c| / 2): 0.5 u^2 inside kappa, kappa (|u| - kappa / 2) beyond
        clipped_abs = clipped.abs()
        huber.add_(clipped_abs, alpha=-0.5).mul_(clipped_abs)
        loss = huber.mul_(weight).mean(dim=-1).sum(dim=-1).div_(kappa)
        ctx.save_for_backward(weight.mul_(clipped).mean(dim=-1).div_(-kappa))  # d loss / d pred, [B, N]
        return loss

    @staticmethod
    def backward(ctx, grad_loss):
        (grad_pred,) = ctx.saved_tensors
        return grad_loss.unsqueeze(-1) * grad_pred, None, None, None


class _QuantileHuberSorted(torch.autograd.Function):
    """quantile_huber_loss from the sorted targets. For quantile theta_i the targets fall into four ranges by
    u = T - theta: u < -kappa (weight 1 - tau, Huber kappa (-u - kappa / 2)), -kappa <= u < 0 (1 - tau,
    u^2 / 2), 0 <= u <= kappa (tau, u^2 / 2), u > kappa (tau, kappa (u - kappa / 2)). Each range's sums of 1, T
    and T^2 come from prefix sums of the sorted targets (in float64: the squares' differences cancel), found by
    binary search, so no [N, M] pair is ever formed. The loss is continuous where the ranges meet, so ties may
    fall either side."""

    @staticmethod
    def forward(ctx, pred, target, taus, kappa):
        dtype, m = pred.dtype, target.shape[-1]
        t = target.to(torch.float64).sort(dim=-1).values  # [B, M]
        zero = t.new_zeros(*t.shape[:-1], 1)
        s1 = torch.cat([zero, t.cumsum(-1)], -1)  # s1[k] = sum of the k smallest
        s2 = torch.cat([zero, (t * t).cumsum(-1)], -1)
        theta = pred.detach().to(torch.float64)  # [B, N]
        tau = taus.to(torch.float64).expand_as(theta)
        cuts = torch.searchsorted(t, torch.stack([theta - kappa, theta, theta + kappa], -1).flatten(-2))
        cuts = cuts.view(*theta.shape, 3)
        lo, mid, hi = cuts.unbind(-1)  # targets below theta - kappa, below theta, at most theta + kappa (by count)
        end = torch.full_like(lo, m)

        def range_sums(a, b):
            n = (b - a).to(torch.float64)
            return n, s1.gather(-1, b) - s1.gather(-1, a), s2.gather(-1, b) - s2.gather(-1, a)

        n_a, s_a, _ = range_sums(torch.zeros_like(lo), lo)
        n_b, s_b, q_b = range_sums(lo, mid)
        n_c, s_c, q_c = range_sums(mid, hi)
        n_d, s_d, _ = range_sums(hi, end)
        half = 0.5 * kappa
        square_b = 0.5 * (q_b - 2 * theta * s_b + n_b * theta * theta)
        square_c = 0.5 * (q_c - 2 * theta * s_c + n_c * theta * theta)
        linear_a = kappa * (n_a * (theta - half) - s_a)
        linear_d = kappa * (s_d - n_d * (theta + half))
        per = (1 - tau) * (linear_a + square_b) + tau * (square_c + linear_d)
        loss = per.sum(-1) / (m * kappa)
        grad = ((1 - tau) * (kappa * n_a - (s_b - n_b * theta)) - tau * ((s_c - n_c * theta) + kappa * n_d))
        ctx.save_for_backward((grad / (m * kappa)).to(dtype))
        return loss.to(dtype)

    @staticmethod
    def backward(ctx, grad_loss):
        (grad_pred,) = ctx.saved_tensors
        return grad_loss.unsqueeze(-1) * grad_pred, None, None, None


def greedy_of_mean(values: torch.Tensor, mask: torch.Tensor | None = None) -> torch.Tensor:
    """argmax_a of the mean over the last axis: values [B, A, N] (quantiles, or atoms' values p * z) -> a* [B];
    among the legal actions where ``mask`` [B, A] bool is given."""
    mean = values.mean(dim=-1)
    if mask is not None:
        mean = mean.masked_fill(~mask, float("-inf"))
    return mean.argmax(dim=-1)


def _with_noise(agent: Any, net: nn.Module, fn: Callable[[], torch.Tensor], block: list[int] | None = None
                ) -> torch.Tensor:
    """``fn()`` (a pass of ``net``) with fresh noise where the agent's network is noisy: one draw for the batch, or
    one per block of rows (``block``: the sizes of obs and next_obs in one pass)."""
    return with_noise(net, agent.noise_generator, fn, block=block)


def sample_taus(generator: torch.Generator, batch: int, n: int, device: torch.device) -> torch.Tensor:
    """IQN's fractions, uniform in [0, 1), [batch, n], from the agent's own generator (kept in checkpoints)."""
    return torch.rand(batch, n, generator=generator, device=device)


def _taken(dist: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
    """dist [B, A, N] at each sample's action -> [B, N]."""
    return dist.gather(1, action.view(-1, 1, 1).expand(-1, 1, dist.shape[-1])).squeeze(1)


def _picker(agent: Any, next_obs: torch.Tensor, *taus: torch.Tensor) -> torch.Tensor:
    """(No grad.) The online net's distribution of next_obs in eval mode (dropout off), for Double DQN."""
    online = agent.online
    if not agent._has_modes:
        return _with_noise(agent, online, lambda: online.dist(next_obs, *taus))
    online.eval()
    try:
        return _with_noise(agent, online, lambda: online.dist(next_obs, *taus))
    finally:
        online.train()


def distributional_loss(agent: Any, obs, action, reward, discount, terminated, next_obs, weights, next_mask=None
                        ) -> tuple[torch.Tensor, torch.Tensor]:
    """The batch loss of ``agent.cfg.distributional`` by autograd, its gradients left in ``.grad``; returns the
    loss and the per-sample losses (prioritized replay's priorities). ``agent`` is a DQNAgent. ``next_mask``: the
    next states' legal actions (a* among them), or None. A noisy network draws fresh noise for each pass: the
    target's on next_obs, the online net's on obs, and for Double DQN on next_obs (as DQNAgent's passes do)."""
    cfg, online, target = agent.cfg, agent.online, agent.target
    kind, double = cfg.distributional, cfg.double
    online_dist = None
    if double and kind != "iqn" and not agent._has_modes:
        # one online pass over obs and next_obs together: half the dispatch cost of two
        both = _with_noise(agent, online, lambda: online.dist(torch.cat([obs, next_obs])),
                           block=[len(obs), len(next_obs)])
        online_dist, next_online = both[: len(obs)], both[len(obs):].detach()
    with torch.no_grad():
        not_done = torch.where(terminated, 0.0, discount).unsqueeze(-1)
        if kind == "c51":
            next_probs = _with_noise(agent, target, lambda: target.dist(next_obs)).softmax(dim=-1)  # [B, A, N]
            z = target.support
            if not double:
                pick = next_probs
            else:
                pick = (_picker(agent, next_obs) if online_dist is None else next_online).softmax(dim=-1)
            best = greedy_of_mean(pick * z, next_mask)
            m = c51_project(_taken(next_probs, best), reward, discount, terminated, z)
        elif kind == "qr":
            next_quantiles = _with_noise(agent, target, lambda: target.dist(next_obs))
            pick = next_quantiles if not double else _picker(agent, next_obs) if online_dist is None else next_online
            y = reward.unsqueeze(-1) + not_done * _taken(next_quantiles, greedy_of_mean(pick, next_mask))
            taus = online.taus
        else:  # iqn: N fractions for the online net, N' for the target, K for picking a*
            b, gen, dev = len(obs), agent.tau_generator, obs.device
            taus = sample_taus(gen, b, cfg.iqn_taus, dev)
            target_taus = sample_taus(gen, b, cfg.iqn_target_taus, dev)
            pick_taus = sample_taus(gen, b, cfg.iqn_act_taus, dev)
            if double:
                pick = _picker(agent, next_obs, pick_taus)
                next_quantiles = _with_noise(agent, target, lambda: target.dist(next_obs, target_taus))
            else:
                pick = _with_noise(agent, target, lambda: target.dist(next_obs, pick_taus))
                next_quantiles = _with_noise(agent, target, lambda: target.dist(next_obs, target_taus))
            y = reward.unsqueeze(-1) + not_done * _taken(next_quantiles, greedy_of_mean(pick, next_mask))
    if online_dist is None and kind != "iqn":
        online_dist = _with_noise(agent, online, lambda: online.dist(obs))
    if kind == "c51":
        per_sample = c51_loss(_taken(online_dist, action), m)
    elif kind == "qr":
        per_sample = quantile_huber_loss(_taken(online_dist, action), y, taus, cfg.huber_delta)
    else:
        per_sample = quantile_huber_loss(_taken(_with_noise(agent, online, lambda: online.dist(obs, taus)), action),
                                         y, taus, cfg.huber_delta)
    loss = weighted_loss(per_sample, weights)
    agent.optimizer.zero_grad(set_to_none=True)
    loss.backward()
    return loss, per_sample.detach()
