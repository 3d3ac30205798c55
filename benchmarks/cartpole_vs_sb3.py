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
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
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
    from dqnlab.config import load_config
    from dqnlab.train.log import read_csv
    from dqnlab.train.loop import run

    cfg = load_config("cartpole", [f"train.eval_every={EVAL_EVERY}", f"train.eval_episodes={EVAL_EPISODES}"], seed)
    with tempfile.TemporaryDirectory() as tmp:
        result = run(cfg, Path(tmp) / "run", progress=False)
        evals = [(int(r["step"]), float(r["train_wall_s"]), float(r["mean"]))
                 for r in read_csv(Path(tmp) / "run" / "evals.csv")]
    s = result.summary
    return {"evals": evals, "final_eval": s["final_eval_mean"], "env_steps": s["env_steps"],
            "train_wall_s": s["train_wall_s"], "threads": cfg.train.torch_threads}


def run_sb3(seed: int) -> dict:
    import gymnasium as gym
    import torch
    from stable_baselines3 import DQN
    from stable_baselines3.common.callbacks import BaseCallback

    from dqnlab.config import EnvConfig
    from dqnlab.train.evaluate import Evaluator, eval_seed

    evaluator = Evaluator(EnvConfig(id="CartPole-v1"), EVAL_EPISODES)

    class Eval(BaseCallback):
        def __init__(self):
            super().__init__()
            self.evals: list[tuple[int, float, float]] = []
            self.eval_s = 0.0
            self.t0 = time.perf_counter()

        def _on_step(self) -> bool:
            if self.num_timesteps % EVAL_EVERY == 0:
                t = time.perf_counter()
                train_s = t - self.t0 - self.eval_s
                res = evaluator.run(lambda obs: self.model.predict(obs, deterministic=True)[0],
                                    eval_seed(seed, len(self.evals)))
                self.eval_s += time.perf_counter() - t
                self.evals.append((self.num_timesteps, train_s, res.mean))
            return True

    env = gym.make("CartPole-v1")
    model = DQN("MlpPolicy", env, seed=seed, verbose=0, device="cpu", **SB3_ZOO)
    cb = Eval()
    cb.t0 = time.perf_counter()
    model.learn(total_timesteps=SB3_STEPS, callback=cb)
    return {"evals": cb.evals, "final_eval": cb.evals[-1][2], "env_steps": SB3_STEPS,
            "train_wall_s": time.perf_counter() - cb.t0 - cb.eval_s, "threads": torch.get_num_threads()}


def first_solved(evals: list) -> tuple[int | None, float | None]:
    for step, wall, mean in evals:
        if mean >= THRESHOLD:
            return step, wall
    return None, None


def _median(values: list) -> float | None:
    values = [v for v in values if v is not None]
    return statistics.median(values) if values else None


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


def _fmt(v, nd=0) -> str:
    if v is None:
        return "never"
    return f"{v:.{nd}f}" if nd else f"{v:,.0f}"


def _ratio(a, b) -> str:
    return "-" if a is None or b is None else f"{a / b:.3f}"


def _cpu_count() -> int:
    import os

    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()


if __name__ == "__main__":
    main()
