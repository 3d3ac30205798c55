"""Microseconds per gradient step of a population's stacked learner against K, next to one DQNAgent.learn.

A 4-64-64-2 MLP (the closed-form path), batch 64, Double DQN, MSE loss, clipping at 10, Adam, one torch thread
(THREADS=2 in the environment: two);
the batches are made beforehand, so only the learner is timed. Single and stacked steps are timed in alternating
rounds, so that load on the machine falls on both alike; the fastest round of each is reported (the least
disturbed). ``--autograd`` adds a dueling head (the vmap path); ``--conv`` the convolutional networks on their
presets' shapes and batches (``study1-qwop``'s small CNN on 48 x 48 pixels, batch 32; ``crowdnav-conv``'s 1D
convolution over 3 LIDAR scans, batch 128), also through vmap, at K = 1, 2, 4: what a population of conv-net
members saves, or costs, against its members learning one after the other.

    .venv/bin/python benchmarks/stacked_learn.py [--autograd] [--conv [--publish]]

``--conv --publish`` writes the conv networks' table to benchmarks/RESULTS.md (the rule that keeps conv trials
apart on the CPU, ``dqnlab.population.members.slower_stacked``, rests on it).
"""

from __future__ import annotations

import os
import platform
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).parent))
from _results import publish  # noqa: E402

from dqnlab.agent.dqn import DQNAgent  # noqa: E402
from dqnlab.config import AgentConfig, NetConfig  # noqa: E402
from dqnlab.population.stacked import PopulationAgent  # noqa: E402
from dqnlab.replay import Batch  # noqa: E402

CONV_SECTION = "## Populations: conv networks stacked against their members learning apart (CPU)"
B, OBS, A = 64, (4,), 2
KS = (1, 4, 10, 16, 64)


@dataclass(frozen=True)
class Shapes:
    obs: tuple[int, ...] = OBS
    actions: int = A
    batch: int = B
    pixels: bool = False  # uint8 observations (the CNN's), else float32


def _agent(seed: int, net: NetConfig, shapes: Shapes = Shapes()) -> DQNAgent:
    torch.manual_seed(seed)
    return DQNAgent(AgentConfig(loss="mse", double=True, max_grad_norm=10.0, target_update_interval=100),
                    net, shapes.obs, shapes.actions)


def _obs(rng, size: tuple[int, ...], pixels: bool) -> np.ndarray:
    if pixels:
        return rng.integers(0, 256, size=size, dtype=np.uint8)
    return rng.normal(size=size).astype(np.float32)


def _arrays(rng, lead: tuple[int, ...], shapes: Shapes = Shapes()) -> dict[str, np.ndarray]:
    b = shapes.batch
    return dict(obs=_obs(rng, (*lead, b, *shapes.obs), shapes.pixels),
                action=rng.integers(0, shapes.actions, size=(*lead, b)),
                reward=rng.normal(size=(*lead, b)).astype(np.float32),
                discount=np.full((*lead, b), 0.99, np.float32),
                terminated=rng.random((*lead, b)) < 0.05,
                next_obs=_obs(rng, (*lead, b, *shapes.obs), shapes.pixels),
                weights=np.ones((*lead, b), np.float32))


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


def measure(net: NetConfig, ks=KS, rounds: int = 7, calls: int = 200,
            shapes: Shapes = Shapes()) -> list[tuple[int, float, float]]:
    rng = np.random.default_rng(0)
    b = shapes.batch
    single = _agent(0, net, shapes)
    single_batches = [Batch(**_arrays(rng, (), shapes), indices=np.arange(b)) for _ in range(16)]
    single_round = _timer(single.learn, single_batches)
    rows = []
    for k in ks:
        pop = PopulationAgent([_agent(s, net, shapes) for s in range(k)])
        batches = [Batch(**_arrays(rng, (k,), shapes), indices=np.zeros((k, b), np.int64)) for _ in range(16)]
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
    torch.set_num_threads(int(os.environ.get("THREADS", "1")))
    nets = [("mlp 4-64-64-2 (closed form)", NetConfig(hidden=[64, 64]), Shapes(), KS, 200)]
    if "--autograd" in sys.argv:
        nets.append(("dueling 4-64-[32]-2 (vmap autograd)", NetConfig(hidden=[64], head="dueling",
                                                                       head_hidden=[32]), Shapes(), KS, 200))
    if "--conv" in sys.argv:
        nets.append(("study1-qwop's small CNN, 48 x 48 pixels, 16 actions, batch 32 (vmap autograd)",
                     NetConfig(name="cnn", cnn="small"), Shapes((48, 48), 16, 32, pixels=True), (1, 2, 4), 40))
        nets.append(("crowdnav-conv's lidar-conv1d, 3 x 100 beams + 5, 21 actions, batch 128 (vmap autograd)",
                     NetConfig(name="lidar-conv1d", conv1d_beams=100, conv1d_scans=3, conv1d_extra=5),
                     Shapes((305,), 21, 128), (1, 2, 4), 40))
    print(f"torch {torch.__version__}, {torch.get_num_threads()} thread(s)")
    load = os.getloadavg()[0]
    table = []
    for title, net, shapes, ks, calls in nets:
        print(f"\n{title}")
        print(f"{'K':>4} {'single us':>10} {'stack us':>10} {'stack/single':>13} {'per member us':>14} "
              f"{'stack / (K x single)':>21}")
        for k, s_us, p_us in measure(net, ks, calls=calls, shapes=shapes):
            print(f"{k:>4} {s_us:>10.0f} {p_us:>10.0f} {p_us / s_us:>13.2f} {p_us / k:>14.1f} "
                  f"{p_us / (k * s_us):>21.2f}")
            if shapes != Shapes():
                table.append(f"| {title.split(',')[0]} | {k} | {s_us:,.0f} | {p_us:,.0f} | {p_us / k:,.0f} | "
                             f"{p_us / (k * s_us):.2f} |")
    if "--conv" in sys.argv and "--publish" in sys.argv:
        publish(CONV_SECTION, "\n".join([
            CONV_SECTION, "",
            f"Measured {time.strftime('%Y-%m-%d')} on {platform.machine()}, {os.cpu_count()} cores, "
            f"{torch.get_num_threads()} torch thread(s), load average {load:.1f} before; `python "
            "benchmarks/stacked_learn.py --conv --publish`. Microseconds per gradient step (Double DQN, MSE, "
            "clipping, Adam) of one member's own learner and of a population's stacked learner for K members "
            "(vmap over the members), the fastest of 7 alternating rounds; the last column is the stacked step "
            "against K single steps, one member after another: above 1, the population is slower than its members "
            "learning apart. The nets, on their presets' shapes: study1-qwop's small CNN on 48 x 48 pixels, 16 "
            "actions, batch 32; crowdnav-conv's lidar-conv1d on 3 x 100 beams and 5 features, 21 actions, batch "
            "128. On this CPU both cost more stacked, so `dqnlab compare --fuse auto` and `dqnlab tune` train "
            "conv-net trials apart there (`dqnlab.population.members.slower_stacked`).", "",
            "| network | K | single us | stacked us | stacked us per member | stacked / (K x single) |",
            "|---|---|---|---|---|---|", *table, ""]))


if __name__ == "__main__":
    main()
