"""Each head and each target / replay variant on CartPole-v1 with the `cartpole` preset's other settings:
env steps and training seconds to the first greedy evaluation >= 475 (median over seeds), and learner updates per
second at batch 64 for each head. Writes its section of benchmarks/RESULTS.md.

    .venv/bin/python benchmarks/variants.py [--seeds 3]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).parent))
sys.path.insert(0, str(Path(__file__).parents[1] / "tests"))
from _results import publish  # noqa: E402

from dqnlab.agent.dqn import DQNAgent  # noqa: E402
from dqnlab.config import load_config  # noqa: E402
from dqnlab.replay import UniformReplay  # noqa: E402
from dqnlab.training.run import run  # noqa: E402
from test_learning import VARIANTS as LEARNING_VARIANTS  # noqa: E402

SECTION = "## Variants: heads, targets and replay on CartPole-v1"
# The variants the learning tests check at seed 0, measured here over several seeds.
VARIANTS = {"shared head (the preset)": [], **LEARNING_VARIANTS}
HEADS = {"shared": [], **{h: LEARNING_VARIANTS[h] for h in ("dueling", "per-action", "action-in-input")}}


def updates_per_s(overrides: list[str]) -> float:
    torch.set_num_threads(1)
    cfg = load_config("cartpole", overrides)
    agent = DQNAgent(cfg.agent, cfg.net, (4,), 2)
    rng = np.random.default_rng(0)
    rb = UniformReplay(10_000, (4,), np.float32, cfg.agent.gamma)
    obs = rng.normal(size=(10_000, 4)).astype(np.float32)
    rb.add(obs, rng.integers(0, 2, 10_000), np.ones(10_000, np.float32), obs, rng.random(10_000) < 0.05,
           np.zeros(10_000, bool))
    for _ in range(100):
        agent.learn(rb.sample(64, rng))
    t = time.perf_counter()
    for _ in range(1000):
        agent.learn(rb.sample(64, rng))
    return 1000 / (time.perf_counter() - t)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=3)
    args = ap.parse_args()
    rows = []
    for name, overrides in VARIANTS.items():
        steps, secs, finals = [], [], []
        for seed in range(args.seeds):
            with tempfile.TemporaryDirectory() as tmp:
                s = run(load_config("cartpole", overrides, seed), Path(tmp) / "r", progress=False).summary
            steps.append(s["solved_at_step"])
            secs.append(s["solved_at_train_s"])
            finals.append(s["final_eval_mean"])
        solved = [x for x in steps if x is not None]
        med_steps = f"{statistics.median(solved):,.0f}" if solved else "never"
        med_s = f"{statistics.median([x for x in secs if x is not None]):.2f}" if solved else "-"
        rows.append(f"| {name} | `{' '.join(overrides) or '-'}` | {len(solved)}/{args.seeds} | {med_steps} | "
                    f"{med_s} | {', '.join(f'{f:.0f}' for f in finals)} |")
        print(rows[-1], flush=True)
    head_rows = [f"| {h} | {updates_per_s(o):,.0f} |" for h, o in HEADS.items()]
    text = "\n".join([
        SECTION, "",
        f"Measured {time.strftime('%Y-%m-%d')} with `python benchmarks/variants.py --seeds {args.seeds}` "
        "(seeds 0..n-1, the `cartpole` preset with one change each; evaluation time not counted).", "",
        "| variant | overrides | seeds reaching 475 | median env steps to 475 | median seconds to 475 | "
        "final evals |", "|---|---|---|---|---|---|", *rows, "",
        "Learner updates per second, batch 64, CartPole shapes, 1 torch thread:", "",
        "| head | updates / s |", "|---|---|", *head_rows, ""])
    publish(SECTION, text)


if __name__ == "__main__":
    main()
