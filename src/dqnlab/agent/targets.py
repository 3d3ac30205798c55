"""The Bellman target and the DQN loss as plain functions of tensors.

Both learners use them: the autograd path (``agent/dqn.py``, the reference for any network) and the closed-form
path for plain MLPs (``agent/mlp_grad.py``, tested against the autograd one). Shapes: B samples, A actions; every
function also takes a leading member axis, (K, B) / (K, B, A), as a population's stacked learner passes them (with
one Huber delta per member as a (K, 1) tensor).
"""

from __future__ import annotations

import torch
from torch import nn

LOSSES = ("mse", "huber")


def td_target(
    reward: torch.Tensor,
    discount: torch.Tensor,
    terminated: torch.Tensor,
    next_q_target: torch.Tensor,
    next_q_online: torch.Tensor | None = None,
    next_mask: torch.Tensor | None = None,
) -> torch.Tensor:
    """The Bellman target y = r + discount * (1 - terminated) * Q_target(s', a*).

    a* = argmax_a Q_target(s', a) for DQN, or argmax_a Q_online(s', a) when ``next_q_online`` is given (Double
    DQN: the online net picks, the target net rates, which curbs the max operator's overestimation). Only
    termination stops bootstrapping; a truncated episode keeps its ``terminated`` False. With ``next_mask``
    (bool, True where the action is legal in s'), a* ranges over the legal actions only: the others' values are
    -inf before the argmax (a row with none legal, a terminal state's, picks action 0 and is not bootstrapped).
    Shapes: reward, discount, terminated (..., B); next_q_*, next_mask (..., B, A). Returns (..., B).
    """
    picker = next_q_target if next_q_online is None else next_q_online
    if next_mask is not None:
        picker = picker.masked_fill(~next_mask, float("-inf"))
    best = picker.argmax(dim=-1, keepdim=True)
    next_value = next_q_target.gather(-1, best).squeeze(-1)
    return reward + torch.where(terminated, 0.0, discount * next_value)


def elementwise_loss(pred: torch.Tensor, target: torch.Tensor, kind: str,
                     huber_delta: float | torch.Tensor = 1.0) -> torch.Tensor:
    """Per-sample loss, (B,): 'mse' is (pred - target)^2, 'huber' the smooth L1 loss with ``huber_delta`` (a
    float, or a tensor broadcasting against ``pred``: one delta per member of a population)."""
    if kind == "mse":
        return (pred - target) ** 2
    if kind == "huber":
        if isinstance(huber_delta, torch.Tensor):  # torch's huber_loss takes one float delta; the same formula
            z = (pred - target).abs()
            return torch.where(z < huber_delta, 0.5 * z * z, huber_delta * (z - 0.5 * huber_delta))
        return nn.functional.huber_loss(pred, target, reduction="none", delta=huber_delta)
    raise ValueError(f"agent.loss = {kind!r}: allowed are {', '.join(repr(k) for k in LOSSES)}")


def loss_grad(pred: torch.Tensor, target: torch.Tensor, kind: str,
              huber_delta: float | torch.Tensor = 1.0) -> torch.Tensor:
    """d elementwise_loss / d pred, (B,): 2 (pred - target) for 'mse', the error clipped to +-delta for 'huber'."""
    err = pred - target
    if kind == "mse":
        return 2.0 * err
    if kind == "huber":
        return err.clamp(-huber_delta, huber_delta)
    raise ValueError(f"agent.loss = {kind!r}: allowed are {', '.join(repr(k) for k in LOSSES)}")


def weighted_loss(per_sample: torch.Tensor, weights: torch.Tensor) -> torch.Tensor:
    """The batch loss: the mean of the per-sample losses times their weights (prioritized replay's importance
    weights; 1 for uniform replay). Every learner goes through here, so no variant can drop the weights.
    With a member axis, (K, B) -> (K,): each member's own mean."""
    return (weights * per_sample).mean(dim=-1)


def large_margin(q: torch.Tensor, action: torch.Tensor, margin: float) -> torch.Tensor:
    """DQfD's large-margin term per sample (Hester et al. 2018): max_a [Q(s, a) + l(a_E, a)] - Q(s, a_E), with
    l = ``margin`` for every action but the demonstrator's ``action`` (a_E) and 0 for it. Zero once a_E beats
    every other action by the margin; its gradient raises Q(s, a_E) and lowers the action that beats it."""
    bonus = torch.full_like(q, float(margin))
    bonus.scatter_(1, action.unsqueeze(1), 0.0)
    return (q + bonus).max(dim=1).values - q.gather(1, action.unsqueeze(1)).squeeze(1)
