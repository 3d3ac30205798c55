"""n-step and Monte-Carlo returns, folded before transitions enter the replay (works with any replay).

A folded transition (s_t, a_t, R, s_{t+m}, discount = gamma^m, terminated) has R = sum_{k<m} gamma^k r_{t+k}:
the learner's target R + discount * (1 - terminated) * Q(s_{t+m}, .) is then the m-step target. The window is
cut at an episode's end: a termination stops bootstrapping, a truncation (time limit) bootstraps from the last
observation. With ``n=None`` the window is the whole rest of the episode: study 000's Monte-Carlo return, whose
transitions enter the replay when the episode ends.
"""

from __future__ import annotations

import numpy as np


def discounted_sums(rewards: np.ndarray, gamma: float) -> np.ndarray:
    """G_j = sum_{k >= j} gamma^(k - j) r_k for every j (000: rewards 1, 1, 1, 0 with gamma 0.9 give 2.71, 1.9,
    1, 0)."""
    out = np.zeros(len(rewards), dtype=np.float64)
    acc = 0.0
    for j in range(len(rewards) - 1, -1, -1):
        acc = float(rewards[j]) + gamma * acc
        out[j] = acc
    return out


class NStepFolder:
    """Per environment copy, the transitions whose window is still open; ``push`` returns the ones it closes."""

    def __init__(self, num_envs: int, n: int | None, gamma: float):
        if n is not None and n < 1:
            raise ValueError(f"agent.n_step = {n}: must be >= 1")
        self.n, self.gamma = n, float(gamma)
        self.pending: list[list[tuple[np.ndarray, int, float]]] = [[] for _ in range(num_envs)]

    def push(self, obs, action, reward, next_obs, terminated, truncated, valid, next_mask=None
             ) -> dict[str, np.ndarray] | None:
        """One vector step (arrays over the copies; ``valid`` False for NEXT_STEP reset steps). Returns the
        closed transitions as arrays for ``replay.add(**out)``, or None. ``next_mask`` (copies, A): the legal
        actions of ``next_obs``, where the environment gives masks: each closed transition keeps that of the
        state it bootstraps from, the window's last (out["next_mask"])."""
        rows: list[tuple] = []
        masks: list[int] = []  # the copy whose next_mask each row takes
        for i in np.flatnonzero(valid):
            window = self.pending[i]
            window.append((obs[i], int(action[i]), float(reward[i])))
            if terminated[i] or truncated[i]:
                g = discounted_sums(np.array([r for _, _, r in window]), self.gamma)
                m = len(window)
                for j, (o, a, _) in enumerate(window):
                    rows.append((o, a, g[j], next_obs[i], self.gamma ** (m - j), bool(terminated[i]),
                                 bool(truncated[i])))
                masks += [i] * m
                window.clear()
            elif self.n is not None and len(window) == self.n:
                g = discounted_sums(np.array([r for _, _, r in window]), self.gamma)[0]
                o, a, _ = window.pop(0)
                rows.append((o, a, g, next_obs[i], self.gamma**self.n, False, False))
                masks.append(i)
        if not rows:
            return None
        o, a, g, nxt, disc, term, trunc = zip(*rows, strict=True)
        out = {"obs": np.stack(o), "action": np.array(a, dtype=np.int64), "reward": np.array(g, dtype=np.float32),
               "next_obs": np.stack(nxt), "terminated": np.array(term), "truncated": np.array(trunc),
               "discount": np.array(disc, dtype=np.float32)}
        if next_mask is not None:
            out["next_mask"] = next_mask[np.array(masks, dtype=np.int64)]
        return out

    # -- checkpointing: the open windows, flattened with their copy index

    def state_arrays(self, obs_shape: tuple[int, ...], obs_dtype) -> dict[str, np.ndarray]:
        flat = [(i, o, a, r) for i, w in enumerate(self.pending) for o, a, r in w]
        return {
            "env": np.array([f[0] for f in flat], dtype=np.int64),
            "obs": np.stack([f[1] for f in flat]) if flat else np.zeros((0, *obs_shape), dtype=obs_dtype),
            "action": np.array([f[2] for f in flat], dtype=np.int64),
            "reward": np.array([f[3] for f in flat], dtype=np.float64),
        }

    def load_state_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        self.pending = [[] for _ in self.pending]
        for i, o, a, r in zip(arrays["env"], arrays["obs"], arrays["action"], arrays["reward"], strict=True):
            self.pending[int(i)].append((o, int(a), float(r)))
