"""Study 000 end to end: its three ways to put actions into the network, each trained in 000's regime
(presets study0-in-input, study0-in-output, study0-heads on CartPole-v0: Monte-Carlo targets, gamma 0.9, Adam 1e-3,
MSE, 10 epochs over the last 200 triplets after each episode), and the variant study0-heads-tuned (the same network
and targets in the tuned cartpole regime), over a few seeds. Prints and records per network: episodes and env
steps run, the best and final greedy evaluation, and how well the predicted Q of the action taken matched the
observed return (values.csv: mean absolute error and correlation over the last 20% of the steps). Writes its
section of benchmarks/RESULTS.md and leaves the run folders under --out for the report and plots.

    .venv/bin/python benchmarks/study0.py [--seeds 3] [--steps 30000] [--out runs/study0] [--presets P ...]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from _results import publish  # noqa: E402

from dqnlab.config import load_config  # noqa: E402
from dqnlab.training.log import read_csv  # noqa: E402
from dqnlab.training.run import run  # noqa: E402

SECTION = "## Study 000: actions in the input, in the output, or a head per action (000's regime, and the tuned one)"
PRESETS = ["study0-in-input", "study0-in-output", "study0-heads", "study0-heads-tuned"]


def value_fit(run_dir: Path) -> tuple[float, float]:
    """(mean |Q - G|, corr(Q, G)) over the last fifth of the recorded steps."""
    rows = read_csv(run_dir / "values.csv")
    rows = rows[int(len(rows) * 0.8):]
    q = np.array([float(r["q_taken"]) for r in rows])
    g = np.array([float(r["return"]) for r in rows])
    if len(q) < 2 or q.std() == 0 or g.std() == 0:
        return float(np.abs(q - g).mean()) if len(q) else float("nan"), float("nan")
    return float(np.abs(q - g).mean()), float(np.corrcoef(q, g)[0, 1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--steps", type=int, default=30_000)
    ap.add_argument("--out", type=Path, default=Path("runs/study0"))
    ap.add_argument("--presets", nargs="+", default=PRESETS, choices=PRESETS)
    args = ap.parse_args()
    rows = []
    for preset in args.presets:
        for seed in range(args.seeds):
            cfg = load_config(preset, [f"train.total_steps={args.steps}"], seed)
            d = args.out / preset / f"s{seed}"
            s = run(cfg, d, progress=False, overwrite=True).summary
            mae, corr = value_fit(d)
            rows.append(f"| {preset} | {seed} | {s['episodes']} | {s['env_steps']} | {s['best_eval_mean']:.1f} | "
                        f"{s['final_eval_mean']:.1f} | {mae:.3f} | {corr:.3f} |")
            print(rows[-1], flush=True)
    text = "\n".join([
        SECTION, "",
        f"Measured {time.strftime('%Y-%m-%d')} with `python benchmarks/study0.py --seeds {args.seeds} "
        f"--steps {args.steps} --presets {' '.join(args.presets)}`. With gamma 0.9 the Monte-Carlo value of a "
        "step is at most 10, so the predicted Q "
        "can be checked against the observed return directly (values.csv, last 20% of the steps).", "",
        "| network | seed | episodes | env steps | best eval | final eval | mean abs(Q - return) | "
        "corr(Q, return) |", "|---|---|---|---|---|---|---|---|", *rows, ""])
    publish(SECTION, text)


if __name__ == "__main__":
    main()
