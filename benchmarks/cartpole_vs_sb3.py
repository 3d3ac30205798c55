"""dqnlab's `cartpole` preset against Stable-Baselines3's DQN (rl-baselines3-zoo CartPole-v1 hyperparameters).

Both are evaluated the same way: 10 greedy episodes every 1,000 env steps, by the same evaluator and seeds, with
the evaluation time left out of the clock. For each, per seed: the env steps and wall seconds until an evaluation
first reaches >= 475, and the final evaluation. The runs alternate (dqnlab s0, SB3 s0, dqnlab s1, ...), each in
a fresh process, so both see the same machine. Results go to benchmarks/RESULTS.md.

    EXTRAS=bench ./setup.sh && .venv/bin/python benchmarks/cartpole_vs_sb3.py [--seeds 10]
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
import _peers as peers  # noqa: E402
from _results import publish  # noqa: E402

THRESHOLD = 475.0
EVAL_EVERY = 1_000
EVAL_EPISODES = 10
SB3_STEPS = 50_000
# rl-baselines3-zoo hyperparams/dqn.yml, CartPole-v1
SB3_ZOO = dict(
    learning_rate=2.3e-3, batch_size=64, buffer_size=100_000, learning_starts=1_000, gamma=0.99,
    target_update_interval=10, train_freq=256, gradient_steps=128, exploration_fraction=0.16,
    exploration_final_eps=0.04, policy_kwargs=dict(net_arch=[256, 256]),
)
SECTION = "## CartPole-v1: dqnlab `cartpole` vs Stable-Baselines3 DQN (zoo hyperparameters)"


def run_dqnlab(seed: int) -> dict:
    return peers.run_dqnlab("cartpole", seed, [f"train.eval_every={EVAL_EVERY}",
                                               f"train.eval_episodes={EVAL_EPISODES}"])


def run_sb3(seed: int) -> dict:
    return peers.run_sb3("CartPole-v1", seed, SB3_ZOO, SB3_STEPS, EVAL_EVERY, EVAL_EPISODES)


def first_solved(evals: list) -> tuple[int | None, float | None]:
    return peers.first_solved(evals, THRESHOLD)


_median, _fmt, _ratio, _cpu_count = peers.median, peers.fmt, peers.ratio, peers.cpu_count


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=10, help="seeds per library (the first 3 also alone)")
    ap.add_argument("--one", choices=["dqnlab", "sb3"], help=argparse.SUPPRESS)
    ap.add_argument("--seed", type=int, default=0, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.one:
        out = run_dqnlab(args.seed) if args.one == "dqnlab" else run_sb3(args.seed)
        print(json.dumps(out))
        return

    results: dict[str, list[dict]] = {"dqnlab": [], "sb3": []}
    for seed in range(args.seeds):
        for lib in ("dqnlab", "sb3"):
            proc = subprocess.run([sys.executable, __file__, "--one", lib, "--seed", str(seed)],
                                  capture_output=True, text=True, check=False)
            if proc.returncode != 0:
                sys.exit(f"{lib} seed {seed} failed:\n{proc.stderr}")
            r = json.loads(proc.stdout.strip().splitlines()[-1])
            r["seed"] = seed
            r["solved_step"], r["solved_s"] = first_solved(r["evals"])
            results[lib].append(r)
            print(f"{lib:7s} seed {seed}: first >= {THRESHOLD:.0f} at step {r['solved_step']} "
                  f"({r['solved_s'] and round(r['solved_s'], 2)} s), final eval {r['final_eval']:.1f}, "
                  f"{r['env_steps']} steps in {r['train_wall_s']:.1f} s (torch threads {r['threads']})", flush=True)

    lines = [SECTION, "",
             f"Measured {time.strftime('%Y-%m-%d')} on {platform.machine()}, {platform.python_version()}, "
             f"{_cpu_count()} cores; `python benchmarks/cartpole_vs_sb3.py --seeds {args.seeds}`. "
             f"Greedy evaluation of {EVAL_EPISODES} episodes every {EVAL_EVERY:,} env steps, same evaluator and "
             "seeds for both, evaluation time not counted. dqnlab stops once two evaluations in a row hold >= 475 "
             f"(the preset's early stop); SB3 runs its zoo budget of {SB3_STEPS:,} steps. Times to 475 are "
             "training seconds (collecting and learning) until the first evaluation >= 475.", "",
             "| library | seed | env steps to >= 475 | seconds to >= 475 | final eval | env steps run | "
             "train seconds | torch threads |",
             "|---|---|---|---|---|---|---|---|"]
    for lib, rs in results.items():
        for r in rs:
            lines.append(f"| {lib} | {r['seed']} | {_fmt(r['solved_step'])} | {_fmt(r['solved_s'], 2)} | "
                         f"{r['final_eval']:.1f} | {r['env_steps']} | {r['train_wall_s']:.1f} | {r['threads']} |")
    lines += _medians(results, args.seeds)
    if args.seeds > 3:
        lines += ["The first three seeds alone (the 3-seed protocol; with so few seeds a median is mostly luck):"]
        lines += _medians({lib: rs[:3] for lib, rs in results.items()}, 3)
    text = "\n".join(lines)
    publish(SECTION, text)


def _medians(results: dict[str, list[dict]], n: int) -> list[str]:
    med = {lib: (_median([r["solved_step"] for r in rs]), _median([r["solved_s"] for r in rs]))
           for lib, rs in results.items()}
    d, s = med["dqnlab"], med["sb3"]
    ending = {lib: sum(r["final_eval"] >= THRESHOLD for r in rs) for lib, rs in results.items()}
    return ["", "| | dqnlab | SB3 | dqnlab / SB3 |", "|---|---|---|---|",
            f"| median env steps to >= 475 | {_fmt(d[0])} | {_fmt(s[0])} | {_ratio(d[0], s[0])} |",
            f"| median seconds to >= 475 | {_fmt(d[1], 2)} | {_fmt(s[1], 2)} | {_ratio(d[1], s[1])} |",
            f"| seeds ending >= 475 | {ending['dqnlab']}/{n} | {ending['sb3']}/{n} | |", ""]


if __name__ == "__main__":
    main()
