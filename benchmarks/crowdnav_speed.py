"""Env steps per second of dqnlab/CrowdNav-v0 (circle_crossing, 100 beams) with 5 and 20 pedestrians: one env
(``gymnasium.make``) and the vector env (``gymnasium.make_vec``, its own NumPy vector entry point, 64 copies
by default), random actions, resets included (NEXT_STEP autoresets in the vector env). The goals set for it: at
least 5,000 steps/s with 5 pedestrians in one env, and the vector env at least 10x that. Prints a table and
writes it to benchmarks/RESULTS.md.

    .venv/bin/python benchmarks/crowdnav_speed.py [--steps 5000] [--copies 64] [--note "shared machine"]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import dqnlab.envs  # noqa: F401 - registers dqnlab/CrowdNav-v0

sys.path.insert(0, str(Path(__file__).parent))
from _results import publish  # noqa: E402

SECTION = "## dqnlab/CrowdNav-v0: environment speed"
ENV_ID = "dqnlab/CrowdNav-v0"


def single_steps_per_second(pedestrians: int, steps: int, seed: int = 0) -> float:
    """One env, random actions for ``steps`` steps (resetting at episode ends), best of 3 runs."""
    env = gym.make(ENV_ID, num_pedestrians=pedestrians)
    rng = np.random.default_rng(seed)
    actions = rng.integers(env.action_space.n, size=steps)
    best = 0.0
    for _ in range(3):
        env.reset(seed=seed)
        t0 = time.perf_counter()
        for a in actions:
            _, _, term, trunc, _ = env.step(a)
            if term or trunc:
                env.reset()
        best = max(best, steps / (time.perf_counter() - t0))
    env.close()
    return best


def vector_steps_per_second(pedestrians: int, copies: int, steps: int, seed: int = 0, **options) -> float:
    """``copies`` worlds in one vector env (with the env's keyword ``options``), random actions for ``steps`` env
    steps in all, best of 3 runs."""
    envs = gym.make_vec(ENV_ID, num_envs=copies, vectorization_mode="vector_entry_point",
                        num_pedestrians=pedestrians, **options)
    rng = np.random.default_rng(seed)
    rounds = max(steps // copies, 10)
    actions = rng.integers(envs.single_action_space.n, size=(rounds, copies))
    best = 0.0
    for _ in range(3):
        envs.reset(seed=seed)
        t0 = time.perf_counter()
        for a in actions:
            envs.step(a)
        best = max(best, rounds * copies / (time.perf_counter() - t0))
    envs.close()
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=5000, help="env steps per run (each of 3)")
    parser.add_argument("--copies", type=int, default=64, help="worlds in the vector env")
    parser.add_argument("--note", default="", help="a line about the machine (e.g. that it was shared)")
    args = parser.parse_args()
    n, k = args.steps, args.copies
    rows = []
    for peds in (5, 20):
        one = single_steps_per_second(peds, n)
        vec = vector_steps_per_second(peds, k, 4 * n)
        rows.append((peds, one, vec))
    one5, vec5 = rows[0][1], rows[0][2]
    lines = [SECTION, "", f"Measured {time.strftime('%Y-%m-%d')} on {platform.machine()} ({os.cpu_count()} CPUs), "
             f"circle_crossing, 100 beams of 3.5 m, 2 social-force sub-steps, random actions, resets included, "
             f"best of 3 runs (one env: {n:,} steps; vector env: {k} copies, {max(4 * n // k, 10) * k:,} env "
             f"steps); `python benchmarks/crowdnav_speed.py --steps {n} --copies {k}`."
             + (f" {args.note}" if args.note else ""), "",
             f"| pedestrians | one env, steps/s | vector env x{k}, env steps/s | vector / one |", "|---|---|---|---|"]
    lines += [f"| {p} | {a:,.0f} | {b:,.0f} | {b / a:.1f}x |" for p, a, b in rows]
    lines += ["", f"Goals: one env with 5 pedestrians >= 5,000 steps/s: {one5:,.0f} "
              f"({'met' if one5 >= 5000 else 'not met'}); vector env >= 10x that: {vec5 / one5:.1f}x "
              f"({'met' if vec5 >= 10 * one5 else 'not met'}).", ""]
    publish(SECTION, "\n".join(lines))


if __name__ == "__main__":
    main()
