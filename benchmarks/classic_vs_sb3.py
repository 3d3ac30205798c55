"""dqnlab's tuned `mountaincar` and `acrobot` presets against Stable-Baselines3's DQN with the rl-baselines3-zoo
hyperparameters, side by side in one run.

Both are evaluated the same way: 10 greedy episodes every 2,000 env steps by the same evaluator and seeds, the
evaluation time left out of the clock. Per seed: env steps and training seconds until an evaluation first reaches
Gymnasium's solved level (MountainCar-v0 -110, Acrobot-v1 -100), and the final evaluation. SB3 runs its zoo
budget; dqnlab its preset (which stops once the level holds). Runs alternate (dqnlab s0, SB3 s0, dqnlab s1, ...),
each in a fresh process whose whole wall time is kept beside the training seconds (`_peers.race`, the loop the
other races share). Results go to benchmarks/RESULTS.md.

    EXTRAS=bench ./setup.sh && .venv/bin/python benchmarks/classic_vs_sb3.py [--seeds 3]
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
import _peers as peers  # noqa: E402
from _results import publish  # noqa: E402

EVAL_EVERY = 2_000
EVAL_EPISODES = 10
# rl-baselines3-zoo hyperparams/dqn.yml
GAMES = {
    "MountainCar-v0": {"preset": "mountaincar", "solved": -110.0, "sb3_steps": 120_000, "sb3": dict(
        learning_rate=4e-3, batch_size=128, buffer_size=10_000, learning_starts=1_000, gamma=0.98,
        target_update_interval=600, train_freq=16, gradient_steps=8, exploration_fraction=0.2,
        exploration_final_eps=0.07, policy_kwargs=dict(net_arch=[256, 256]))},
    "Acrobot-v1": {"preset": "acrobot", "solved": -100.0, "sb3_steps": 100_000, "sb3": dict(
        learning_rate=6.3e-4, batch_size=128, buffer_size=50_000, learning_starts=0, gamma=0.99,
        target_update_interval=250, train_freq=4, gradient_steps=-1, exploration_fraction=0.12,
        exploration_final_eps=0.1, policy_kwargs=dict(net_arch=[256, 256]))},
}
SECTION = "## MountainCar-v0 and Acrobot-v1: dqnlab's tuned presets vs Stable-Baselines3 DQN (zoo hyperparameters)"


def one(lib: str, game: str, seed: int) -> dict:
    g = GAMES[game]
    if lib == "dqnlab":
        return peers.run_dqnlab(g["preset"], seed, [f"train.eval_every={EVAL_EVERY}",
                                                    f"train.eval_episodes={EVAL_EPISODES}"])
    return peers.run_sb3(game, seed, g["sb3"], g["sb3_steps"], EVAL_EVERY, EVAL_EPISODES)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--games", nargs="+", default=list(GAMES), choices=list(GAMES))
    ap.add_argument("--one", choices=["dqnlab", "sb3"], help=argparse.SUPPRESS)
    ap.add_argument("--game", help=argparse.SUPPRESS)
    ap.add_argument("--seed", type=int, default=0, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.one:
        print(json.dumps(one(args.one, args.game, args.seed)))
        return
    lines = [SECTION, "",
             f"Measured {time.strftime('%Y-%m-%d')} on {platform.machine()}, {platform.python_version()}, "
             f"{peers.cpu_count()} cores; `python benchmarks/classic_vs_sb3.py --seeds {args.seeds}`. Greedy "
             f"evaluation of {EVAL_EPISODES} episodes every {EVAL_EVERY:,} env steps, same evaluator and seeds "
             "for both, evaluation time not counted; seconds are training seconds (collecting and learning) "
             "until the first evaluation at the solved level; process seconds are the whole fresh process, "
             "evaluations included. SB3 runs its zoo budget, dqnlab its preset.", ""]
    for game in args.games:
        g = GAMES[game]
        table, results = peers.race(__file__, game, g["solved"], args.seeds)
        lines += [f"### {game} (solved: {g['solved']:.0f}; dqnlab preset `{g['preset']}`)", "", *table,
                  *peers.medians_table(results, args.seeds)]
    publish(SECTION, "\n".join(lines))


if __name__ == "__main__":
    main()
