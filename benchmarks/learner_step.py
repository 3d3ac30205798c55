"""Microseconds per gradient step of the DQN learner, closed-form MLP gradients against autograd, and env steps
per second of the collection loop's parts. Writes its section of benchmarks/RESULTS.md.

    .venv/bin/python benchmarks/learner_step.py
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).parent))
from _results import publish  # noqa: E402

from dqnlab.agent.dqn import DQNAgent  # noqa: E402
from dqnlab.config import AgentConfig, EnvConfig, NetConfig  # noqa: E402
from dqnlab.envs import make_vec_env  # noqa: E402
from dqnlab.replay import UniformReplay  # noqa: E402

SECTION = "## Learner: microseconds per gradient step (batch 64, CartPole shapes, 1 torch thread)"


def _time(fn, n: int, repeats: int = 5) -> float:
    """Median over ``repeats`` of the mean microseconds of ``fn`` over ``n`` calls."""
    for _ in range(max(50, n // 10)):
        fn()
    out = []
    for _ in range(repeats):
        t = time.perf_counter()
        for _ in range(n):
            fn()
        out.append((time.perf_counter() - t) / n * 1e6)
    return statistics.median(out)


def learner_us(hidden: list[int], closed_form: bool) -> float:
    torch.manual_seed(0)
    agent = DQNAgent(AgentConfig(loss="mse", double=True), NetConfig(hidden=hidden), (4,), 2)
    agent._closed_form = closed_form and agent._closed_form
    rng = np.random.default_rng(0)
    rb = UniformReplay(10_000, (4,), np.float32, 0.98)
    obs = rng.normal(size=(10_000, 4)).astype(np.float32)
    rb.add(obs, rng.integers(0, 2, 10_000), np.ones(10_000, np.float32), obs, rng.random(10_000) < 0.05,
           np.zeros(10_000, bool))
    return _time(lambda: agent.learn(rb.sample(64, rng)), 1000)


def collect_steps_per_s(num_envs: int) -> float:
    """Env steps per second of act (one forward pass for all copies) + env step + replay add, no learning."""
    envs = make_vec_env(EnvConfig(id="CartPole-v1", num_envs=num_envs))
    agent = DQNAgent(AgentConfig(), NetConfig(), (4,), 2)
    rb = UniformReplay(100_000, (4,), np.float32, 0.98)
    rng = np.random.default_rng(0)
    state = {"obs": envs.reset(seed=0)[0]}

    def step():
        actions = agent.act(state["obs"], 0.05, rng)
        nxt, r, term, trunc, _ = envs.step(actions)
        rb.add(state["obs"], actions, r, nxt, term, trunc)
        state["obs"] = nxt

    return num_envs * 1e6 / _time(step, 2000)


def main() -> None:
    torch.set_num_threads(1)
    rows = []
    for hidden in ([64, 64], [128, 128], [256, 256]):
        cf, ag = learner_us(hidden, True), learner_us(hidden, False)
        rows.append(f"| {hidden} | {cf:.0f} | {ag:.0f} | {ag / cf:.2f}x |")
        print(rows[-1], flush=True)
    coll = []
    for n in (1, 4, 8, 16):
        sps = collect_steps_per_s(n)
        coll.append(f"| {n} | {sps:,.0f} |")
        print(coll[-1], flush=True)
    text = "\n".join([
        SECTION, "",
        f"Measured {time.strftime('%Y-%m-%d')} with `python benchmarks/learner_step.py` (median of 5 x 1,000 "
        "steps; each step samples the batch, computes the Double DQN target and MSE loss, clips the gradient "
        "norm and takes an Adam step; both columns use the same direct fused-Adam step, they differ only in how the "
        "gradients are computed).", "",
        "| hidden | closed-form gradients (us) | autograd gradients (us) | speed-up |", "|---|---|---|---|", *rows, "",
        "Collection (act for all copies in one forward pass, CartPole's NumPy vector env, replay add), "
        "no learning:", "",
        "| copies | env steps / s |", "|---|---|", *coll, "",
    ])
    publish(SECTION, text)


if __name__ == "__main__":
    main()
