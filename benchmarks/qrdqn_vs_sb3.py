"""QR-DQN: dqnlab's `cartpole-qrdqn` and `lunarlander-qrdqn` presets against sb3-contrib's QR-DQN with the
rl-baselines3-zoo hyperparameters (hyperparams/qrdqn.yml), side by side in one run.

Both are evaluated the same way: 10 greedy episodes every ``EVAL_EVERY`` env steps by the same evaluator and seeds,
the evaluation time left out of the clock. Per seed: env steps and training seconds until an evaluation first
reaches the solved level (CartPole-v1 475, LunarLander-v3 200), the final evaluation, and the wall seconds of the
whole process (import, build, train, evaluate: what a user waits for). sb3-contrib runs its zoo budget; dqnlab its
preset (which stops once the level holds twice in a row). Runs alternate (dqnlab s0, sb3-contrib s0, dqnlab s1,
...), each in a fresh process. Results go to benchmarks/RESULTS.md.

    EXTRAS=bench ./setup.sh && .venv/bin/python benchmarks/qrdqn_vs_sb3.py [--seeds 5] [--games CartPole-v1]
        [--sb3-threads 1]

Each finished run is kept in benchmarks/data/qrdqn_vs_sb3-GAME.jsonl; a later call runs only the (library, seed)
pairs it lacks (LunarLander's sb3-contrib run alone is most of an hour on 2 shared cores).

sb3-contrib runs with torch's default intra-op threads (one per core) unless ``--sb3-threads`` says otherwise;
dqnlab's presets use one. On a machine that other work shares, torch's spinning threads slow the two-thread run
several times over (a CartPole run of 76 s took over 7 minutes beside two other jobs), so there both get one.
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

EVAL_EPISODES = 10


def _linear(start: float):
    """rl-zoo's ``lin_<value>``: the learning rate falls linearly from ``start`` to 0 over training."""
    return lambda progress_remaining: start * progress_remaining


# rl-baselines3-zoo hyperparams/qrdqn.yml (LunarLander-v2 there; v3 is the same task in Gymnasium 1.x)
GAMES = {
    "CartPole-v1": {"preset": "cartpole-qrdqn", "solved": 475.0, "eval_every": 1_000, "sb3_steps": 50_000,
                    "sb3": lambda: dict(
                        learning_rate=2.3e-3, batch_size=64, buffer_size=100_000, learning_starts=1_000, gamma=0.99,
                        target_update_interval=10, train_freq=256, gradient_steps=128, exploration_fraction=0.16,
                        exploration_final_eps=0.04, policy_kwargs=dict(net_arch=[256, 256], n_quantiles=10))},
    "LunarLander-v3": {"preset": "lunarlander-qrdqn", "solved": 200.0, "eval_every": 5_000, "sb3_steps": 100_000,
                       "sb3": lambda: dict(
                           learning_rate=_linear(1.5e-3), batch_size=128, buffer_size=100_000, learning_starts=10_000,
                           gamma=0.995, target_update_interval=1, train_freq=256, gradient_steps=-1,
                           exploration_fraction=0.24, exploration_final_eps=0.18,
                           policy_kwargs=dict(net_arch=[256, 256], n_quantiles=170))},
}
SECTION = "## QR-DQN on {game}: dqnlab's preset vs sb3-contrib's QR-DQN (zoo hyperparameters)"


def one(lib: str, game: str, seed: int, sb3_threads: int | None) -> dict:
    g = GAMES[game]
    if lib == "dqnlab":
        return peers.run_dqnlab(g["preset"], seed, [f"train.eval_every={g['eval_every']}",
                                                    f"train.eval_episodes={EVAL_EPISODES}"])
    return peers.run_sb3(game, seed, g["sb3"](), g["sb3_steps"], g["eval_every"], EVAL_EPISODES, algo="qrdqn",
                         threads=sb3_threads)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--games", nargs="+", default=list(GAMES), choices=list(GAMES))
    ap.add_argument("--sb3-threads", type=int, default=None, help="torch threads for sb3-contrib (default: torch's)")
    ap.add_argument("--note", default="", help="how the runs were made (what ran beside them), for the header")
    ap.add_argument("--one", choices=["dqnlab", "sb3"], help=argparse.SUPPRESS)
    ap.add_argument("--game", help=argparse.SUPPRESS)
    ap.add_argument("--seed", type=int, default=0, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.one:
        print(json.dumps(one(args.one, args.game, args.seed, args.sb3_threads)))
        return
    extra = [] if args.sb3_threads is None else ["--sb3-threads", str(args.sb3_threads)]
    threads_arg = "".join(" " + a for a in extra)
    for game in args.games:  # a section per game, so that one game can be rerun alone
        g = GAMES[game]
        heading = SECTION.format(game=game)
        lines = [heading, "",
                 f"Tabled {time.strftime('%Y-%m-%d')} on {platform.machine()}, {platform.python_version()}, "
                 f"{peers.cpu_count()} cores (each run's load average before it and its date in the table: runs "
                 f"kept in benchmarks/data/qrdqn_vs_sb3-{game}.jsonl may come from other sessions); `python "
                 f"benchmarks/qrdqn_vs_sb3.py --seeds {args.seeds} --games {game}{threads_arg}`. Greedy evaluation of "
                 f"{EVAL_EPISODES} episodes every {g['eval_every']:,} env steps, the "
                 "same evaluator and seeds for both, evaluation time not counted in the training seconds; the "
                 "process seconds are the whole fresh process, evaluations included. sb3-contrib runs its zoo "
                 f"budget ({g['sb3_steps']:,} steps), dqnlab its preset `{g['preset']}` (solved: "
                 f"{g['solved']:.0f})." + (f" {args.note}" if args.note else ""), ""]
        store = Path(__file__).parent / "data" / f"qrdqn_vs_sb3-{game}.jsonl"
        table, results = peers.race(__file__, game, g["solved"], args.seeds, peer="sb3-contrib", extra=extra,
                                    store=store)
        lines += [*table, *peers.medians_table(results, args.seeds, peer="sb3-contrib")]
        publish(heading, "\n".join(lines))


if __name__ == "__main__":
    main()
