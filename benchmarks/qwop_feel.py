"""How dqnlab/QWOP-v0 feels to play, measured: how long holding no keys stands, how soon holding Q+P falls, how
soon random keys fall (median over seeds), and how far a simple alternating gait runs. Times on the game's clock
(physics time / 1.2) where the env reports it (``info["game_time"]``), else physics time / 1.2 computed here.

    .venv/bin/python benchmarks/qwop_feel.py [--seeds 20] [--cap 120] [--set start=blended ...]
    .venv/bin/python benchmarks/qwop_feel.py --publish [--seeds 20] [--cap 200]   (every setting, to RESULTS.md)

``--set key=value`` passes env options (the value read as YAML: ``hurdle=none``, ``settle_steps=10``).
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Iterable

import gymnasium as gym
import numpy as np
import yaml

import dqnlab.envs  # noqa: F401 - registers dqnlab/QWOP-v0

ENV_ID = "dqnlab/QWOP-v0"
A, J = 0, 9  # no keys; Q+P
# 16-action indices of single key combinations (bits Q, W, O, P)
Q, W, O, P = 8, 4, 2, 1  # noqa: E741 - the keys' names


def game_time(info: dict) -> float:
    return float(info["game_time"]) if "game_time" in info else float(info["time"]) / 1.2


def play(env: gym.Env, policy: Callable[[int], int], cap_s: float, seed: int = 0) -> tuple[float, bool, float]:
    """(game seconds until the episode ended or the cap, whether it fell, metres run) for ``policy(t)``: a run
    that finished 100 m ends neither fallen nor at the cap."""
    _, info = env.reset(seed=seed)
    t = 0
    while game_time(info) < cap_s:
        _, _, term, trunc, info = env.step(policy(t))
        t += 1
        if term or trunc:
            break
    return game_time(info), bool(info["fell"]), float(info["distance"])


def gait(phases: Iterable[tuple[int, int]]) -> Callable[[int], int]:
    """A periodic policy: each (action, actions held) in turn."""
    seq = [a for a, n in phases for _ in range(n)]
    return lambda t: seq[t % len(seq)]


def measure(kwargs: dict, seeds: int, cap_s: float) -> dict:
    env = gym.make(ENV_ID, time_limit=None, **kwargs)
    out = {}
    out["no_keys"] = play(env, lambda t: A, cap_s)
    out["q_p"] = play(env, lambda t: J, cap_s)
    falls = []
    for s in range(seeds):
        acts = np.random.default_rng(s).integers(16, size=100_000)
        t, fell, _ = play(env, lambda i, acts=acts: int(acts[i]), cap_s, seed=s)
        falls.append(t if fell else np.inf)
    out["random_median"] = float(np.median(falls))
    out["random_fell"] = int(np.isfinite(falls).sum())
    out["gait"] = play(env, GAIT, cap_s)
    env.close()
    return out


# A simple alternating gait found by a search over two-phase gaits (Q, Q+O or Q+P for n actions, then W, W+O
# or W+P for m, n and m from 2 to 12): Q+P for 3 actions, then W+P for 10, P held throughout. From the game's
# start it runs 100 m, through the hurdle.
GAIT = gait([(Q | P, 3), (W | P, 10)])
GAIT_NAME = "Q+P x3, W+P x10"


# The settings --publish compares: the game (the default), dqnlab's first environment, and 001's candidates.
SETTINGS = (
    ("the game (defaults)", {}),
    ("dqnlab's first env (`start=blended fall_rule=torso hurdle=none`)",
     {"start": "blended", "fall_rule": "torso", "hurdle": "none"}),
    ("the Flash track (`track=flash`)", {"track": "flash"}),
    ("tapped keys (`keys=tapped`, down 1 of 2 physics steps)", {"keys": "tapped"}),
    ("tapped keys on the Flash track", {"keys": "tapped", "track": "flash"}),
)
SECTION = "## dqnlab/QWOP-v0: how it feels against the game"


def episode(r: tuple[float, bool, float], cap_s: float) -> str:
    end = "fell" if r[1] else "up" if r[0] >= cap_s else "finished"
    return f"{end} at {r[0]:.1f} s, {r[2]:.1f} m"


def publish_table(seeds: int, cap_s: float) -> None:
    import platform
    import sys
    from datetime import date
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent))
    from _results import publish

    lines = [SECTION, "",
             f"Measured {date.today()} on {platform.machine()}; `python benchmarks/qwop_feel.py --publish --seeds "
             f"{seeds} --cap {cap_s:g}`. Times on the game's clock (physics time / 1.2), each episode capped at "
             f"{cap_s:g} s; random keys: the median over {seeds} seeds of the time to the fall (uniform over the 16 "
             f"actions, frame skip 2). The gait: {GAIT_NAME}. The re-creations built from the game's code: no keys "
             "stands for minutes, Q+P falls back within about 2 s of physics (1.7 s on the game's clock), random "
             "keys fall after a median of 2.9 s of physics (2.4 s).", "",
             "| env | no keys | Q+P held | random keys: median fall (fell) | gait |", "|---|---|---|---|---|"]
    for name, kwargs in SETTINGS:
        m = measure(kwargs, seeds, cap_s)
        lines.append(f"| {name} | {episode(m['no_keys'], cap_s)} | {episode(m['q_p'], cap_s)} | "
                     f"{m['random_median']:.2f} s ({m['random_fell']}/{seeds}) | {episode(m['gait'], cap_s)} |")
    publish(SECTION, "\n".join(lines) + "\n")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--cap", type=float, default=120.0, help="game seconds at most per episode")
    parser.add_argument("--set", action="append", default=[], help="env option key=value")
    parser.add_argument("--publish", action="store_true", help="measure every setting of SETTINGS and write the "
                        "table to benchmarks/RESULTS.md")
    args = parser.parse_args()
    if args.publish:
        publish_table(args.seeds, args.cap)
        return
    kwargs = {k: yaml.safe_load(v) for k, v in (s.split("=", 1) for s in args.set)}
    m = measure(kwargs, args.seeds, args.cap)
    print(f"env options: {kwargs or 'defaults'}; cap {args.cap:g} s game time")
    print(f"no keys: {episode(m['no_keys'], args.cap)}")
    print(f"Q+P held: {episode(m['q_p'], args.cap)}")
    print(f"random keys: median fall at {m['random_median']:.2f} s game time ({m['random_fell']}/{args.seeds} fell)")
    print(f"gait {GAIT_NAME}: {episode(m['gait'], args.cap)}")


if __name__ == "__main__":
    main()
