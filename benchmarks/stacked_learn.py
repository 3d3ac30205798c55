"""Microseconds per gradient step of a population's stacked learner against K, next to one DQNAgent.learn.

A 4-64-64-2 MLP (the closed-form path), batch 64, Double DQN, MSE loss, clipping at 10, Adam, one torch thread
(THREADS=2 in the environment: two);
the batches are made beforehand, so only the learner is timed. Single and stacked steps are timed in alternating
rounds, so that load on the machine falls on both alike; the fastest round of each is reported (the least
disturbed). ``--autograd`` adds a dueling head (the vmap path).

    .venv/bin/python benchmarks/stacked_learn.py [--autograd]
"""

from __future__ import annotations

import sys
import time

import numpy as np
import torch

from dqnlab.agent.dqn import DQNAgent
from dqnlab.config import AgentConfig, NetConfig
from dqnlab.population.stacked import PopulationAgent
from dqnlab.replay import Batch

B, OBS, A = 64, (4,), 2
KS = (1, 4, 10, 16, 64)


def _agent(seed: int, net: NetConfig) -> DQNAgent:
    torch.manual_seed(seed)
    return DQNAgent(AgentConfig(loss="mse", double=True, max_grad_norm=10.0, target_update_interval=100),
                    net, OBS, A)


def _arrays(rng, lead: tuple[int, ...]) -> dict[str, np.ndarray]:
    return dict(obs=rng.normal(size=(*lead, B, *OBS)).astype(np.float32),
                action=rng.integers(0, A, size=(*lead, B)),
                reward=rng.normal(size=(*lead, B)).astype(np.float32),
                discount=np.full((*lead, B), 0.99, np.float32),
                terminated=rng.random((*lead, B)) < 0.05,
                next_obs=rng.normal(size=(*lead, B, *OBS)).astype(np.float32),
                weights=np.ones((*lead, B), np.float32))


def _timer(fn, inputs):
    """Seconds per call of fn over the prepared inputs, a round at a time."""
    state = {"i": 0}

    def one_round(n: int) -> float:
        t = time.perf_counter()
        for _ in range(n):
            fn(inputs[state["i"] % len(inputs)])
            state["i"] += 1
        return (time.perf_counter() - t) / n
    return one_round


def measure(net: NetConfig, ks=KS, rounds: int = 7, calls: int = 200) -> list[tuple[int, float, float]]:
    rng = np.random.default_rng(0)
    single = _agent(0, net)
    single_batches = [Batch(**_arrays(rng, ()), indices=np.arange(B)) for _ in range(16)]
    single_round = _timer(single.learn, single_batches)
    rows = []
    for k in ks:
        pop = PopulationAgent([_agent(s, net) for s in range(k)])
        batches = [Batch(**_arrays(rng, (k,)), indices=np.zeros((k, B), np.int64)) for _ in range(16)]
        pop_round = _timer(pop.learn, batches)
        n = max(20, calls // max(1, k // 8))
        single_round(50), pop_round(20)  # warm up
        s_times, p_times = [], []
        for _ in range(rounds):
            s_times.append(single_round(calls))
            p_times.append(pop_round(n))
        rows.append((k, min(s_times) * 1e6, min(p_times) * 1e6))
    return rows


def main() -> None:
    torch.set_num_threads(int(__import__("os").environ.get("THREADS", "1")))
    nets = [("mlp 4-64-64-2 (closed form)", NetConfig(hidden=[64, 64]))]
    if "--autograd" in sys.argv:
        nets.append(("dueling 4-64-[32]-2 (vmap autograd)", NetConfig(hidden=[64], head="dueling",
                                                                       head_hidden=[32])))
    print(f"torch {torch.__version__}, 1 thread, batch {B}")
    for title, net in nets:
        print(f"\n{title}")
        print(f"{'K':>4} {'single us':>10} {'stack us':>10} {'stack/single':>13} {'per member us':>14}")
        for k, s_us, p_us in measure(net):
            print(f"{k:>4} {s_us:>10.0f} {p_us:>10.0f} {p_us / s_us:>13.2f} {p_us / k:>14.1f}")


if __name__ == "__main__":
    main()
