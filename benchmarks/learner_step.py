"""Microseconds per gradient step of the DQN learner, closed-form MLP gradients against autograd, the
distributional learners (C51, QR-DQN, IQN) against DQN, and env steps per second of the collection loop's parts.
Writes its section of benchmarks/RESULTS.md.

    .venv/bin/python benchmarks/learner_step.py
    .venv/bin/python benchmarks/learner_step.py --tiny   # a few steps of each, to check the script; no file written
"""

from __future__ import annotations

import argparse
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
# (label, AgentConfig fields) of the distributional rows; the DQN rows they are read against come first
DISTRIBUTIONAL = [
    ("DQN (Huber, closed form)", {}),
    ("DQN (Huber, autograd)", {"closed_form": False}),
    ("C51, 51 atoms", {"distributional": "c51"}),
    ("QR-DQN, 25 quantiles", {"distributional": "qr", "quantiles": 25}),
    ("QR-DQN, 200 quantiles", {"distributional": "qr", "quantiles": 200}),
    ("IQN, N = N' = K = 16", {"distributional": "iqn", "iqn_taus": 16, "iqn_target_taus": 16, "iqn_act_taus": 16}),
    ("IQN, N = N' = 64, K = 32", {"distributional": "iqn"}),
]
STEPS = {"n": 1000, "repeats": 5}  # --tiny makes them small


def _time(fn, n: int, repeats: int = 5) -> float:
    """Median over ``repeats`` of the mean microseconds of ``fn`` over ``n`` calls."""
    n, repeats = min(n, STEPS["n"]), min(repeats, STEPS["repeats"])
    for _ in range(min(50, max(5, n // 10))):
        fn()
    out = []
    for _ in range(repeats):
        t = time.perf_counter()
        for _ in range(n):
            fn()
        out.append((time.perf_counter() - t) / n * 1e6)
    return statistics.median(out)


def learner_us(hidden: list[int], closed_form: bool, **agent_fields) -> float:
    torch.manual_seed(0)
    fields = {"loss": "mse", "double": True, **agent_fields}
    agent = DQNAgent(AgentConfig(**fields), NetConfig(hidden=hidden), (4,), 2)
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
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tiny", action="store_true", help="a few steps of each, to check the script; writes nothing")
    args = ap.parse_args()
    if args.tiny:
        STEPS.update(n=10, repeats=1)
    torch.set_num_threads(1)
    dist = []
    base = None
    for label, fields in DISTRIBUTIONAL:
        fields = {"closed_form": True, "loss": "huber", **fields}
        us = learner_us([64, 64], **fields)
        base = base or us
        dist.append(f"| {label} | {us:.0f} | {us / base:.1f}x |")
        print(dist[-1], flush=True)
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
        "Distributional learners (agent.distributional; Double DQN, the 64-64 MLP, Huber / their own losses; all "
        "but DQN by autograd), against DQN:", "",
        "| learner | us per gradient step | against DQN |", "|---|---|---|", *dist, "",
    ])
    if args.tiny:
        print("\n" + text)
        return
    publish(SECTION, text)


if __name__ == "__main__":
    main()
