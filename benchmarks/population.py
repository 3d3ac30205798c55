"""Populations: what K members trained together in one process cost, against one seed and against K runs.

Three measurements, each written to its section of benchmarks/RESULTS.md:

    .venv/bin/python benchmarks/population.py seeds [--seeds 10] [--repeats 3]
        the whole `dqnlab train cartpole --seeds 0-9` command against the whole `dqnlab train cartpole --seed S`
        of single seeds, alternating in one session: wall time, and every member's steps to 475
    .venv/bin/python benchmarks/population.py throughput [--ks 1,4,16,64] [--env cartpole,lunarlander]
        env steps per second of the whole population (members x env steps) against K, for a fixed budget with
        learning on and evaluations off, in this process; with the share of time in acting, stepping the
        environments, and learning
    .venv/bin/python benchmarks/population.py distribution [--seeds 20]
        steps to the first greedy 475 on CartPole of 20 members of one population and of 20 separate runs (seeds
        0-19 each way), with a two-sample permutation test of their medians and the Kolmogorov-Smirnov distance

Ready to run on a GPU: `--device cuda` (throughput) sets train.device.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from _results import publish  # noqa: E402

DQNLAB = [sys.executable, "-m", "dqnlab"]


def machine() -> str:
    return (f"{platform.machine()}, Python {platform.python_version()}, {os.cpu_count()} cores, load average "
            f"{os.getloadavg()[0]:.2f} before")


def med_range(values: list[float], fmt: str = ".1f") -> str:
    if not values:
        return "-"
    return f"{format(statistics.median(values), fmt)} ({format(min(values), fmt)}-{format(max(values), fmt)})"


def timed(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} exited {done.returncode}:\n{done.stderr[-3000:]}")
    return wall


# ---------------------------------------------------------------- 10 seeds in one process against one seed


def seeds(args) -> None:
    k = args.seeds
    one_walls: list[float] = []
    pop_walls: list[float] = []
    solved: list[list[int | None]] = []
    finals: list[list[float | None]] = []
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.repeats):
            seed = r + 1
            out = Path(tmp) / f"one{r}"
            one_walls.append(timed([*DQNLAB, "train", args.preset, "--seed", str(seed), "--out", str(out), "-q"]))
            out = Path(tmp) / f"pop{r}"
            first = r * k
            pop_walls.append(timed([*DQNLAB, "train", args.preset, "--seeds", f"{first}-{first + k - 1}",
                                    "--out", str(out), "-q"]))
            sums = [json.loads((out / f"seed_{s}" / "summary.json").read_text()) for s in range(first, first + k)]
            solved.append([s.get("solved_at_step") for s in sums])
            finals.append([s.get("final_eval_mean") for s in sums])
    ratio = statistics.median(pop_walls) / statistics.median(one_walls)
    every = all(all(v is not None for v in row) for row in solved)
    lines = [f"## Populations: {k} seeds of `{args.preset}` in one process against one seed", "",
             f"Measured {time.strftime('%Y-%m-%d')} on {machine()}; `python benchmarks/population.py seeds "
             f"--seeds {k} --repeats {args.repeats}`. Alternating in one session: the whole `dqnlab train "
             f"{args.preset} --seed S` command (S = 1..{args.repeats}) and the whole `dqnlab train {args.preset} "
             f"--seeds A-B` command ({k} seeds, a new block of seeds each repeat).", "",
             "| | wall s, median (range) |", "|---|---|",
             f"| one seed | {med_range(one_walls, '.1f')} |",
             f"| {k} seeds, one population | {med_range(pop_walls, '.1f')} |",
             f"| ratio of the medians | {ratio:.2f} |", "",
             f"Members reaching 475: {sum(v is not None for row in solved for v in row)} of "
             f"{sum(len(row) for row in solved)}; env steps to it, median (range) over all members: "
             f"{med_range([v for row in solved for v in row if v is not None], '.0f')}; final evaluations: "
             f"{med_range([v for row in finals for v in row if v is not None], '.1f')}."
             + ("" if every else " Not every member reached it."), ""]
    publish(lines[0], "\n".join(lines))


# ---------------------------------------------------------------- throughput against K


ENVS = {"cartpole": "cartpole", "lunarlander": "lunarlander"}


def throughput_one(preset: str, k: int, steps: int, device: str) -> dict:
    from dqnlab.config import load_config
    from dqnlab.population import run as prun
    from dqnlab.population.members import with_seeds

    cfg = load_config(preset, [f"train.total_steps={steps}", "train.eval_every=0", "train.stop_threshold=null",
                               "train.stop_after_evals=null",
                               "train.checkpoint_every_episodes=0", "train.save_replay=false",
                               f"train.device={device}", "train.learning_starts=500"])
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        result = prun.train_population(with_seeds(cfg, list(range(k))), Path(tmp) / "pop", progress=False)
        wall = time.perf_counter() - t0
    env_steps = sum(m["summary"]["env_steps"] for m in result.members)
    updates = result.members[0]["summary"]["gradient_steps"]
    return {"k": k, "wall_s": wall, "env_steps": env_steps, "steps_per_s": env_steps / wall,
            "updates": updates, "member_updates_per_s": k * updates / wall}


def throughput(args) -> None:
    ks = [int(x) for x in args.ks.split(",")]
    lines = ["## Populations: throughput against the number of members K", "",
             f"Measured {time.strftime('%Y-%m-%d')} on {machine()}, device {args.device}; `python "
             f"benchmarks/population.py throughput --ks {args.ks} --env {args.env}`. Each population trains its "
             f"preset for a fixed budget of env steps per member (learning from step 500 on, no evaluations, "
             "no early stop, checkpoints only at the start and the end) in this process; the budget is the "
             "same for every K, so the times include start-up and the first checkpoint.", "",
             "| env | K | budget per member | wall s | env steps / s (all members) | member gradient steps / s "
             "| x K=1 |", "|---|---|---|---|---|---|---|"]
    for env in args.env.split(","):
        preset = ENVS[env]
        steps = args.steps or 6_000
        base = None
        for k in ks:
            r = throughput_one(preset, k, steps, args.device)
            base = base or r["steps_per_s"]
            print(env, r, flush=True)
            lines.append(f"| {env} | {k} | {steps:,} | {r['wall_s']:.1f} | {r['steps_per_s']:,.0f} | "
                         f"{r['member_updates_per_s']:,.0f} | {r['steps_per_s'] / base:.2f} |")
    publish(lines[0], "\n".join(lines + [""]))


# ---------------------------------------------------------------- members and separate runs, in distribution


def permutation_test(a: np.ndarray, b: np.ndarray, n: int = 20_000, seed: int = 0) -> float:
    """Two-sided p-value of the difference of medians under random relabelling of the pooled values."""
    rng = np.random.default_rng(seed)
    pooled = np.concatenate([a, b])
    observed = abs(np.median(a) - np.median(b))
    hits = 0
    for _ in range(n):
        rng.shuffle(pooled)
        hits += abs(np.median(pooled[:len(a)]) - np.median(pooled[len(a):])) >= observed - 1e-12
    return (hits + 1) / (n + 1)


def ks_distance(a: np.ndarray, b: np.ndarray) -> float:
    grid = np.sort(np.concatenate([a, b]))
    fa = np.searchsorted(np.sort(a), grid, side="right") / len(a)
    fb = np.searchsorted(np.sort(b), grid, side="right") / len(b)
    return float(np.max(np.abs(fa - fb)))


def distribution(args) -> None:
    k = args.seeds
    with tempfile.TemporaryDirectory() as tmp:
        pop = Path(tmp) / "pop"
        pop_wall = timed([*DQNLAB, "train", args.preset, "--seeds", f"0-{k - 1}", "--out", str(pop), "-q"])
        members = [json.loads((pop / f"seed_{s}" / "summary.json").read_text()).get("solved_at_step")
                   for s in range(k)]
        singles, single_walls = [], []
        for s in range(k):
            out = Path(tmp) / f"s{s}"
            single_walls.append(timed([*DQNLAB, "train", args.preset, "--seed", str(s), "--out", str(out), "-q"]))
            singles.append(json.loads((out / "summary.json").read_text()).get("solved_at_step"))
    a = np.array([v for v in members if v is not None], dtype=float)
    b = np.array([v for v in singles if v is not None], dtype=float)
    p = permutation_test(a, b) if len(a) and len(b) else float("nan")
    d = ks_distance(a, b) if len(a) and len(b) else float("nan")
    lines = [f"## Populations: members against separate runs ({k} seeds of `{args.preset}`)", "",
             f"Measured {time.strftime('%Y-%m-%d')} on {machine()}; `python benchmarks/population.py "
             f"distribution --seeds {k}`. Env steps to the first greedy evaluation >= 475 of seeds 0-{k - 1}, "
             "as members of one population and as separate runs.", "",
             "| | reached 475 | env steps to it, median (range) | wall s |", "|---|---|---|---|",
             f"| population members | {len(a)}/{k} | {med_range(a.tolist(), '.0f')} | {pop_wall:.1f} (all) |",
             f"| separate runs | {len(b)}/{k} | {med_range(b.tolist(), '.0f')} | {sum(single_walls):.1f} (sum); "
             f"{statistics.median(single_walls):.1f} median |", "",
             f"Permutation test of the medians (20,000 relabellings): p = {p:.3f}; Kolmogorov-Smirnov distance "
             f"{d:.2f}. A member is not its separate run step for step (the population times learning and "
             "evaluation by a shared clock, see docs/ARCHITECTURE.md), but it is the same in distribution where "
             "p is large.", ""]
    publish(lines[0], "\n".join(lines))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="what", required=True)
    s = sub.add_parser("seeds")
    s.add_argument("--preset", default="cartpole")
    s.add_argument("--seeds", type=int, default=10)
    s.add_argument("--repeats", type=int, default=3)
    t = sub.add_parser("throughput")
    t.add_argument("--ks", default="1,4,16,64")
    t.add_argument("--env", default="cartpole,lunarlander")
    t.add_argument("--steps", type=int, default=0)
    t.add_argument("--device", default="cpu")
    d = sub.add_parser("distribution")
    d.add_argument("--preset", default="cartpole")
    d.add_argument("--seeds", type=int, default=20)
    args = ap.parse_args()
    {"seeds": seeds, "throughput": throughput, "distribution": distribution}[args.what](args)


if __name__ == "__main__":
    main()
