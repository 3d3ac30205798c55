"""Env steps per second of dqnlab/QWOP-v0 (state and 84x84 pixel observations) against Gymnasium's
BipedalWalker-v3 (no rendering and rgb_array frames), random actions, resets included. The goal set for it: QWOP
from the state at least as fast as BipedalWalker without rendering, QWOP's 84x84 pixels at least 10x faster
than BipedalWalker's rgb_array. Prints a table and writes it to benchmarks/RESULTS.md.

    .venv/bin/python benchmarks/qwop_speed.py [--steps 5000]
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import dqnlab.envs  # noqa: F401 - registers dqnlab/QWOP-v0

sys.path.insert(0, str(Path(__file__).parent))
from _results import publish  # noqa: E402

SECTION = "## dqnlab/QWOP-v0: environment speed beside BipedalWalker-v3"


def steps_per_second(env: gym.Env, steps: int, render: bool = False, seed: int = 0) -> float:
    """Random actions for ``steps`` steps (resetting at episode ends), best of 3 runs."""
    rng = np.random.default_rng(seed)
    env.action_space.seed(seed)
    best = 0.0
    for _ in range(3):
        env.reset(seed=seed)
        t0 = time.perf_counter()
        for _ in range(steps):
            _, _, term, trunc, _ = env.step(env.action_space.sample())
            if render:
                env.render()
            if term or trunc:
                env.reset(seed=int(rng.integers(2**31)))
        best = max(best, steps / (time.perf_counter() - t0))
    env.close()
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=5000)
    args = parser.parse_args()
    n = args.steps
    rows = [
        ("dqnlab/QWOP-v0 state", steps_per_second(gym.make("dqnlab/QWOP-v0"), n)),
        ("dqnlab/QWOP-v0 pixels 84x84 grey", steps_per_second(gym.make("dqnlab/QWOP-v0", obs_type="pixels"), n)),
        ("dqnlab/QWOP-v0 pixels 84x84 crop", steps_per_second(
            gym.make("dqnlab/QWOP-v0", obs_type="pixels", pixel_view="crop"), n)),
        ("BipedalWalker-v3 render_mode=None", steps_per_second(gym.make("BipedalWalker-v3"), n)),
        ("BipedalWalker-v3 rgb_array (600x400)", steps_per_second(
            gym.make("BipedalWalker-v3", render_mode="rgb_array"), max(200, n // 10), render=True)),
    ]
    q_state, q_pix, bw, bw_rgb = rows[0][1], rows[1][1], rows[3][1], rows[4][1]
    lines = [SECTION, "", f"Measured {time.strftime('%Y-%m-%d')} on {platform.machine()}, one process, random "
             f"actions, resets included, best of 3 runs of {n:,} steps (BipedalWalker's rgb_array: {max(200, n // 10)}"
             f" steps); `python benchmarks/qwop_speed.py --steps {n}`.", "",
             "| environment | env steps/s |", "|---|---|"]
    lines += [f"| {name} | {sps:,.0f} |" for name, sps in rows]
    lines += ["", f"QWOP state / BipedalWalker without rendering: {q_state / bw:.2f}x (goal >= 1); QWOP 84x84 pixels "
              f"/ BipedalWalker rgb_array: {q_pix / bw_rgb:.1f}x (goal >= 10).", ""]
    publish(SECTION, "\n".join(lines))


if __name__ == "__main__":
    main()
