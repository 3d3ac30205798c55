"""A reference for the stacked population agent: the members' own DQNAgents, called one after another.

It has PopulationAgent's interface (act, q_values, learn, episodes_ended, export_member, import_member, keep,
updates, K), so the population loop can run on it: the loop's bookkeeping is then tested apart from the stacked
maths, and the stacked agent is tested against it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from dqnlab.replay import Batch


@dataclass
class Info:
    loss_tensor: torch.Tensor
    td_error: torch.Tensor


class LoopedAgents:
    def __init__(self, agents):
        self.agents = list(agents)

    @property
    def K(self) -> int:
        return len(self.agents)

    @property
    def updates(self) -> np.ndarray:
        return np.array([a.updates for a in self.agents], dtype=np.int64)

    def q_values(self, obs):
        return np.stack([a.q_values(np.asarray(obs[j])) for j, a in enumerate(self.agents)])

    def act(self, obs, epsilons, rngs, with_values=False):
        if with_values:
            pairs = [a.act_with_values(obs[j], float(epsilons[j]), rngs[j]) for j, a in enumerate(self.agents)]
            return np.stack([p[0] for p in pairs]), np.stack([p[1] for p in pairs])
        return np.stack([a.act(obs[j], float(epsilons[j]), rngs[j]) for j, a in enumerate(self.agents)]), None

    def learn(self, batch):
        infos = [a.learn(Batch(**{f: getattr(batch, f)[j] for f in
                                  ("obs", "action", "reward", "discount", "terminated", "next_obs", "weights",
                                   "indices")}))
                 for j, a in enumerate(self.agents)]
        return Info(torch.stack([i.loss_tensor for i in infos]), torch.stack([i.td_error for i in infos]))

    def episodes_ended(self, counts):
        for agent, count in zip(self.agents, counts, strict=True):
            agent.episodes_ended(count)

    def export_member(self, k, agent):
        assert agent is self.agents[k]

    def import_member(self, k, agent):
        assert agent is self.agents[k]

    def keep(self, positions):
        self.agents = [self.agents[p] for p in positions]
