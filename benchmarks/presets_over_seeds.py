"""A shipped preset over several seeds, as a user runs it: the whole `dqnlab train PRESET --seed N` command timed
from the shell, and what the run folder says (steps and training seconds to the solved level, the stop, the final
greedy evaluation). Prints medians with the range over seeds and writes them to benchmarks/RESULTS.md.

    .venv/bin/python benchmarks/presets_over_seeds.py cartpole --seeds 10
    .venv/bin/python benchmarks/presets_over_seeds.py lunarlander --seeds 5 --workers 2

With --workers 2 two seeds train at once (one per core), so the wall times are those of a loaded machine; the
section says how many ran at once and the load average before the runs.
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
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from _results import publish  # noqa: E402

DQNLAB = [sys.executable, "-m", "dqnlab"]


def one_seed(preset: str, seed: int, root: Path) -> dict:
    out = root / f"s{seed}"
    t0 = time.perf_counter()
    done = subprocess.run([*DQNLAB, "train", preset, "--seed", str(seed), "--out", str(out), "-q"],
                          capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if done.returncode != 0:
        raise SystemExit(f"seed {seed}: dqnlab train exited {done.returncode}:\n{done.stderr[-2000:]}")
    s = json.loads((out / "summary.json").read_text())
    return {"seed": seed, "command_s": wall, "solved_at_step": s.get("solved_at_step"),
            "solved_at_train_s": s.get("solved_at_train_s"), "env_steps": s["env_steps"],
            "train_wall_s": s.get("train_wall_s"), "final_eval_mean": s.get("final_eval_mean"),
            "stop_reason": s.get("stop_reason")}


def med_range(values: list[float], fmt: str) -> str:
    if not values:
        return "-"
    return f"{format(statistics.median(values), fmt)} ({format(min(values), fmt)}-{format(max(values), fmt)})"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("preset")
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--workers", type=int, default=1)
    args = ap.parse_args()
    load = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp, ThreadPoolExecutor(args.workers) as pool:
        rows = list(pool.map(lambda s: one_seed(args.preset, s, Path(tmp)), range(args.seeds)))
    solved = [r for r in rows if r["solved_at_step"] is not None]
    lines = [f"## Preset `{args.preset}` over {args.seeds} seeds (the whole `dqnlab train` command)", "",
             f"Measured {time.strftime('%Y-%m-%d')} on {platform.machine()}, Python {platform.python_version()}, "
             f"{os.cpu_count()} cores, {args.workers} seed(s) at a time, load average {load:.1f} before the runs; "
             f"`python benchmarks/presets_over_seeds.py {args.preset} --seeds {args.seeds} --workers "
             f"{args.workers}`. Medians with the range over seeds in brackets.", "",
             "| seeds solved | env steps to solved | training s to solved | env steps in all | whole command s | "
             "final greedy mean |", "|---|---|---|---|---|---|",
             f"| {len(solved)} of {len(rows)} | {med_range([r['solved_at_step'] for r in solved], ',.0f')} | "
             f"{med_range([r['solved_at_train_s'] for r in solved if r['solved_at_train_s'] is not None], '.1f')} | "
             f"{med_range([r['env_steps'] for r in rows], ',.0f')} | "
             f"{med_range([r['command_s'] for r in rows], '.1f')} | "
             f"{med_range([r['final_eval_mean'] for r in rows if r['final_eval_mean'] is not None], '.1f')} |", "",
             "| seed | solved at step | training s | env steps | command s | final mean | stop |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        t = r["solved_at_train_s"]
        lines.append(f"| {r['seed']} | {r['solved_at_step'] if r['solved_at_step'] is not None else '-'} | "
                     f"{'-' if t is None else f'{t:.1f}'} | {r['env_steps']:,} | {r['command_s']:.1f} | "
                     f"{r['final_eval_mean']:.1f} | {r['stop_reason']} |")
    publish(lines[0], "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
