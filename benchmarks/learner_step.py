"""Microseconds per gradient step of the DQN learner, closed-form MLP gradients against autograd, each learner
variant (noisy nets, Munchausen, C51, QR-DQN, IQN, Rainbow's combination) against DQN, and env steps per second
of the collection loop's parts. Writes its section of benchmarks/RESULTS.md.

    .venv/bin/python benchmarks/learner_step.py
    .venv/bin/python benchmarks/learner_step.py --steps 20 --dry   # a quick check that it runs; writes nothing
"""

from __future__ import annotations

import argparse
import os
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


# Each variant's gradient step against DQN's: (AgentConfig fields, NetConfig fields) over DQN's (MSE, Double DQN,
# a 64-64 MLP); a variant whose network or target the closed form does not cover takes the autograd path.
VARIANTS: dict[str, tuple[dict, dict]] = {
    "DQN (Double)": ({}, {}),
    "noisy head (`net.noisy`)": ({}, {"noisy": True}),
    "noisy head, no Double": ({"double": False}, {"noisy": True}),
    "Munchausen (`agent.munchausen`)": ({"munchausen": True, "double": False}, {}),
    "Munchausen + noisy head": ({"munchausen": True, "double": False}, {"noisy": True}),
    "C51, 51 atoms (`agent.distributional=c51`)": ({"distributional": "c51", "loss": "huber"}, {}),
    "QR-DQN, 25 quantiles": ({"distributional": "qr", "quantiles": 25, "loss": "huber"}, {}),
    "QR-DQN, 200 quantiles": ({"distributional": "qr", "quantiles": 200, "loss": "huber"}, {}),
    "IQN, N = N' = K = 8": ({"distributional": "iqn", "iqn_taus": 8, "iqn_target_taus": 8, "iqn_act_taus": 8,
                             "loss": "huber"}, {}),
    "IQN, N = N' = 64, K = 32": ({"distributional": "iqn", "loss": "huber"}, {}),
    "Rainbow's learner: C51 + noisy dueling head": ({"distributional": "c51", "loss": "huber"},
                                                    {"noisy": True, "head": "dueling"}),
}


def learner_us(hidden: list[int], closed_form: bool, agent_kw: dict | None = None, net_kw: dict | None = None,
               n: int = 1000) -> float:
    torch.manual_seed(0)
    agent = DQNAgent(AgentConfig(**{"loss": "mse", "double": True, **(agent_kw or {})}),
                     NetConfig(hidden=hidden, **(net_kw or {})), (4,), 2)
    agent._closed_form = closed_form and agent._closed_form
    rng = np.random.default_rng(0)
    rb = UniformReplay(10_000, (4,), np.float32, 0.98)
    obs = rng.normal(size=(10_000, 4)).astype(np.float32)
    rb.add(obs, rng.integers(0, 2, 10_000), np.ones(10_000, np.float32), obs, rng.random(10_000) < 0.05,
           np.zeros(10_000, bool))
    return _time(lambda: agent.learn(rb.sample(64, rng)), n)


def collect_steps_per_s(num_envs: int, n: int = 2000) -> float:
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

    return num_envs * 1e6 / _time(step, n)


def variant_rows(n: int) -> list[str]:
    """A row per VARIANTS entry: microseconds per gradient step, the path it takes, and the ratio to DQN's."""
    rows, base = [], None
    for name, (agent_kw, net_kw) in VARIANTS.items():
        us = learner_us([64, 64], True, agent_kw, net_kw, n)
        base = us if base is None else base
        torch.manual_seed(0)
        closed = DQNAgent(AgentConfig(**{"double": True, **agent_kw}), NetConfig(**net_kw), (4,), 2)._closed_form
        rows.append(f"| {name} | {'closed form' if closed else 'autograd'} | {us:.0f} | {us / base:.2f}x |")
        print(rows[-1], flush=True)
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=1000, help="gradient steps (env steps: twice) per timing")
    ap.add_argument("--dry", action="store_true", help="print the tables, leave RESULTS.md alone")
    args = ap.parse_args()
    torch.set_num_threads(1)
    rows = []
    for hidden in ([64, 64], [128, 128], [256, 256]):
        cf, ag = learner_us(hidden, True, n=args.steps), learner_us(hidden, False, n=args.steps)
        rows.append(f"| {hidden} | {cf:.0f} | {ag:.0f} | {ag / cf:.2f}x |")
        print(rows[-1], flush=True)
    variants = variant_rows(args.steps)
    coll = []
    for n in (1, 4, 8, 16):
        sps = collect_steps_per_s(n, 2 * args.steps)
        coll.append(f"| {n} | {sps:,.0f} |")
        print(coll[-1], flush=True)
    text = "\n".join([
        SECTION, "",
        f"Measured {time.strftime('%Y-%m-%d')} with `python benchmarks/learner_step.py --steps {args.steps}` "
        f"(median of 5 x {args.steps:,} steps, load average {os.getloadavg()[0]:.1f} at the end; each step "
        "samples the batch, computes the Double DQN target and MSE loss, clips the gradient norm and takes an Adam "
        "step; both columns use the same direct fused-Adam step, they differ only in how the gradients are "
        "computed).", "",
        "| hidden | closed-form gradients (us) | autograd gradients (us) | speed-up |", "|---|---|---|---|", *rows, "",
        "Each learner variant against DQN, the same batch and 64-64 network (a noisy head draws independent noise "
        "for each pass: the target on s', the online net on s and, with Double DQN, on s'):", "",
        "| variant | gradients | us per step | against DQN |", "|---|---|---|---|", *variants, "",
        "Collection (act for all copies in one forward pass, CartPole's NumPy vector env, replay add), "
        "no learning:", "",
        "| copies | env steps / s |", "|---|---|", *coll, "",
    ])
    publish(SECTION, text, write=not args.dry)


if __name__ == "__main__":
    main()
