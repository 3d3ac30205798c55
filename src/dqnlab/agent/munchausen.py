"""Munchausen DQN's target (Vieillard et al. 2020) as a plain function of tensors.

With pi = softmax(q_target / tau), the target of a transition (s, a, r, s') is

    y = r + alpha * clip(tau * log pi(a | s), l0, 0)
          + discount * (1 - terminated) * sum_a' pi(a' | s') (q_target(s', a') - tau * log pi(a' | s'))

the scaled log-policy of the action taken (the "Munchausen" bonus, at most 0, clipped below at l0) and the soft
value of the next state (entropy-regularised: the max of DQN becomes a softmax-weighted mean plus tau times the
entropy). tau * log pi = q - tau * logsumexp(q / tau) is computed as tau * log_softmax(q / tau), which subtracts the
max inside, so a small tau on large Q-values neither overflows nor loses the log of a tiny probability.
"""

from __future__ import annotations

import torch


def scaled_log_policy(q: torch.Tensor, tau: float) -> torch.Tensor:
    """tau * log softmax(q / tau) over the last axis (the actions), computed stably; same shape as ``q``."""
    return tau * torch.log_softmax(q / tau, dim=-1)


def munchausen_target(
    reward: torch.Tensor,
    discount: torch.Tensor,
    terminated: torch.Tensor,
    action: torch.Tensor,
    q_target: torch.Tensor,
    next_q_target: torch.Tensor,
    alpha: float,
    tau: float,
    clip: float,
) -> torch.Tensor:
    """The Munchausen target y (B,) from the target network's Q-values of the states (``q_target`` (B, A)) and of
    the next states (``next_q_target`` (B, A)); ``action`` (B,) int64 the actions taken, ``clip`` l0 (< 0).
    Only termination stops bootstrapping (the bonus of the last action is still paid). With a leading member
    axis (a population's stacked learner: Q (K, B, A), the rest (K, B)), ``alpha`` and ``clip`` may be (K, 1)
    tensors and ``tau`` a (K, 1, 1) tensor, one setting per member."""
    log_pi = scaled_log_policy(q_target, tau)  # tau log pi(. | s)
    bonus = log_pi.gather(-1, action.unsqueeze(-1)).squeeze(-1).clamp(max=0.0).clamp(min=clip)
    next_log_pi = scaled_log_policy(next_q_target, tau)  # tau log pi(. | s')
    next_pi = torch.softmax(next_q_target / tau, dim=-1)
    soft_value = (next_pi * (next_q_target - next_log_pi)).sum(dim=-1)
    return reward + alpha * bonus + torch.where(terminated, 0.0, discount * soft_value)
