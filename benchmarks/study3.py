"""Study 003's course on the ``study3-crowdnav`` preset (the room, 1 m/s, the 100 ranges alone, 003's reward).

003 reports: total reward per episode rising for about 140 episodes, the goal reached "on several episodes" then,
and afterwards a collapse to staying near the start, around -180 per episode. Three modes:

* ``fixed``: fixed policies on the preset's env (always -0.3 rad/s, straight, always +0.3 rad/s, uniformly random
  turns), each over ``--episodes`` seeded episodes: mean return, success / collision / timeout rates, steps, and how
  far the robot got from its start (the farthest and the final distance). What the reward pays for, before any
  learning.
* ``train``: trains the preset for each ``--seeds`` seed into ``--out``/s<seed> (1,000 episodes or 60k env steps
  each: about 10 minutes a seed on one core), then summarizes each run as ``summarize`` does.
* ``summarize RUN ...``: from each run's metrics.csv, per ``--block`` (20) episodes: mean return, mean steps,
  successes, collisions, timeouts; then 003's pattern: the episode where the trailing mean return (over a block)
  peaks, the successes up to it, and the mean return over the last 100 episodes.

Writes the section of benchmarks/RESULTS.md for the mode run (``fixed`` or ``train``).

    .venv/bin/python benchmarks/study3.py fixed [--episodes 300]
    .venv/bin/python benchmarks/study3.py train [--seeds 0 1 2] [--out runs/study3] [--set train.max_episodes=500]
    .venv/bin/python benchmarks/study3.py summarize runs/study3/s0 [runs/study3/s1 ...] [--block 100] [--publish]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from _results import publish  # noqa: E402

import dqnlab.envs  # noqa: E402,F401 - registers dqnlab/CrowdNav-v0
from dqnlab.config import load_config  # noqa: E402
from dqnlab.training.log import read_csv  # noqa: E402
from dqnlab.training.run import run  # noqa: E402

PRESET = "study3-crowdnav"
FIXED_SECTION = "## Study 003: fixed policies on study3-crowdnav's room"
TRAIN_SECTION = "## Study 003: the course of study3-crowdnav's training"
FIXED_SEED = 1_000_000  # episodes seeded apart from training's and the evaluations'


def fixed_policies(episodes: int) -> list[str]:
    """One line per policy: each of ``episodes`` worlds plays its first episode (the vector env, one pass)."""
    cfg = load_config(PRESET)
    kwargs = cfg.env.kwargs
    n_actions = int(kwargs.get("num_angular", 21))
    policies = {"always -0.3 rad/s": lambda n, rng: np.zeros(n, dtype=np.int64),
                "straight": lambda n, rng: np.full(n, n_actions // 2, dtype=np.int64),
                "always +0.3 rad/s": lambda n, rng: np.full(n, n_actions - 1, dtype=np.int64),
                "uniform random": lambda n, rng: rng.integers(n_actions, size=n)}
    lines = []
    for name, act in policies.items():
        env = gym.make_vec(cfg.env.id, num_envs=episodes, vectorization_mode="vector_entry_point", **kwargs)
        env.reset(seed=FIXED_SEED)
        world = env.unwrapped.world if hasattr(env, "unwrapped") else env.world
        start = world.robot.copy()
        rng = np.random.default_rng(0)
        ret, steps = np.zeros(episodes), np.zeros(episodes, dtype=np.int64)
        farthest, final = np.zeros(episodes), np.zeros(episodes)
        ends = {k: np.zeros(episodes, dtype=bool) for k in ("success", "collision", "timeout")}
        running = np.ones(episodes, dtype=bool)
        while running.any():
            _, reward, term, trunc, info = env.step(act(episodes, rng))
            away = np.hypot(*(world.robot - start).T)
            ret[running] += reward[running]
            steps[running] += 1
            farthest[running] = np.maximum(farthest[running], away[running])
            ended = running & (term | trunc)
            final[ended] = away[ended]
            for k in ends:
                ends[k][ended] = info[k][ended]
            running &= ~ended
        env.close()
        lines.append(f"| {name} | {ret.mean():.1f} | {ends['success'].mean():.3f} | {ends['collision'].mean():.3f} | "
                     f"{ends['timeout'].mean():.3f} | {steps.mean():.1f} | {farthest.mean():.2f} m | "
                     f"{final.mean():.2f} m |")
        print(lines[-1], flush=True)
    return lines


def summarize(run_dir: Path, block: int) -> list[str]:
    """The per-block table and 003's pattern for one run folder, as lines of text."""
    rows = read_csv(Path(run_dir) / "metrics.csv")
    if not rows:
        return [f"{run_dir}: no episodes in metrics.csv"]
    ret = np.array([float(r["return"]) for r in rows])
    length = np.array([int(r["length"]) for r in rows])
    flag = {k: np.array([r.get(k) in ("1", "True", "true") for r in rows]) for k in ("success", "collision",
                                                                                     "timeout")}
    out = [f"{run_dir}: {len(rows)} episodes, {int(length.sum())} env steps", "",
           "| episodes | mean return | mean steps | successes | collisions | timeouts |", "|---|---|---|---|---|---|"]
    for a in range(0, len(rows), block):
        sl = slice(a, a + block)
        out.append(f"| {a + 1}-{min(a + block, len(rows))} | {ret[sl].mean():.1f} | {length[sl].mean():.1f} | "
                   f"{int(flag['success'][sl].sum())} | {int(flag['collision'][sl].sum())} | "
                   f"{int(flag['timeout'][sl].sum())} |")
    trailing = np.convolve(ret, np.ones(block) / block, mode="valid") if len(ret) >= block else ret
    peak = int(np.argmax(trailing)) + (block if len(ret) >= block else 1)  # the episode the best window ends at
    out += ["", f"trailing mean return ({block} episodes) peaks at {trailing.max():.1f} at episode {peak}; "
            f"successes up to it: {int(flag['success'][:peak].sum())}, after it: "
            f"{int(flag['success'][peak:].sum())}; mean return of the last 100 episodes: {ret[-100:].mean():.1f} "
            f"(003: a rise for ~140 episodes with the goal reached on several, then about -180)"]
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("mode", choices=["fixed", "train", "summarize"])
    ap.add_argument("runs", nargs="*", type=Path, help="summarize: run folders")
    ap.add_argument("--episodes", type=int, default=300, help="fixed: episodes per policy")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2], help="train: the seeds")
    ap.add_argument("--out", type=Path, default=Path("runs/study3"), help="train: the runs' parent folder")
    ap.add_argument("--set", dest="overrides", action="append", default=[], help="train: a config override")
    ap.add_argument("--block", type=int, default=20, help="episodes per row of the summary")
    ap.add_argument("--publish", action="store_true", help="summarize: also write the runs' section of RESULTS.md")
    args = ap.parse_args()
    when = time.strftime("%Y-%m-%d")
    if args.mode == "fixed":
        lines = fixed_policies(args.episodes)
        publish(FIXED_SECTION, "\n".join([
            FIXED_SECTION, "", f"Measured {when} with `python benchmarks/study3.py fixed --episodes {args.episodes}`: "
            "each policy over the same seeded episodes of the preset's env (the room, 10 pedestrians, 1 m/s, "
            "003's reward).", "",
            "| policy | mean return | success | collision | timeout | steps | farthest from start | final |",
            "|---|---|---|---|---|---|---|---|", *lines, ""]))
        return
    if args.mode == "summarize":
        texts = []
        for d in args.runs:
            lines = summarize(d, args.block)
            print("\n".join(lines) + "\n")
            texts += [*lines, ""]
        if args.publish:
            publish(TRAIN_SECTION, "\n".join([
                TRAIN_SECTION, "", f"Measured {when} with `python benchmarks/study3.py summarize "
                f"{' '.join(map(str, args.runs))} --block {args.block} --publish`: training runs of the preset, "
                "each summarized from its metrics.csv.", "", *texts]))
        return
    texts = []
    for seed in args.seeds:
        d = args.out / f"s{seed}"
        t0 = time.perf_counter()
        run(load_config(PRESET, args.overrides, seed), d, progress=False, overwrite=True)
        texts += [*summarize(d, args.block), f"(trained in {time.perf_counter() - t0:.0f} s)", ""]
        print("\n".join(texts[-3:]), flush=True)
    sets = "".join(f" --set {o}" for o in args.overrides)
    publish(TRAIN_SECTION, "\n".join([
        TRAIN_SECTION, "", f"Measured {when} with `python benchmarks/study3.py train --seeds "
        f"{' '.join(map(str, args.seeds))} --out {args.out}{sets}`.", "", *texts]))


if __name__ == "__main__":
    main()
