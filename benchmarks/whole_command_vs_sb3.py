"""One seed as a user meets it: the whole `dqnlab train cartpole --seed S` process (from the shell, start to exit)
against Stable-Baselines3's training seconds to its first greedy evaluation >= 475 (rl-baselines3-zoo
hyperparameters, 10 greedy episodes every 1,000 env steps by dqnlab's evaluator, the evaluation time not counted).

For each seed, in turn: this tree's whole command, the same command from a second tree (``--base DIR``, a checkout
whose ``src/`` is put on PYTHONPATH instead of this one's; optional), a start-up-only command of each (the same run
stopped after 8 env steps: imports, the run folder, the first checkpoint, one evaluation), and SB3 where it is
importable (its run stops at that first evaluation >= 475, or at the zoo budget of 50,000 env steps). Each in a
fresh process. Prints the per-seed numbers, the medians and the ratio, and writes benchmarks/RESULTS.md.

    .venv/bin/python benchmarks/whole_command_vs_sb3.py [--seeds 1,2,3] [--base ../main]
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
import _peers as peers  # noqa: E402
from _results import publish  # noqa: E402
from cartpole_vs_sb3 import EVAL_EPISODES, EVAL_EVERY, SB3_STEPS, SB3_ZOO, THRESHOLD  # noqa: E402

SECTION = "## One seed as a user meets it: the whole `dqnlab train cartpole` process vs SB3's training time"
HERE = Path(__file__).resolve().parents[1]
STARTUP_STEPS = 8


def whole_command(tree: Path, seed: int, extra: list[str] = ()) -> dict:
    """Wall seconds of ``python -m dqnlab train cartpole --seed S`` run from ``tree``'s src, start to exit."""
    env = {**os.environ, "PYTHONPATH": str(tree / "src")}
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        cmd = [sys.executable, "-m", "dqnlab", "train", "cartpole", "--seed", str(seed), "--out", str(out), "-q",
               *extra]
        cpu0 = _children_cpu()
        t = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=tmp, check=False)
        wall = time.perf_counter() - t
        cpu = _children_cpu() - cpu0
        if proc.returncode != 0:
            sys.exit(f"{' '.join(cmd)} (PYTHONPATH={tree / 'src'}) failed:\n{proc.stderr}")
        s = json.loads((out / "summary.json").read_text())
    return {"wall_s": wall, "cpu_s": cpu, "solved_step": s.get("solved_at_step"), "env_steps": s["env_steps"],
            "run_wall_s": s["wall_s"], "final_eval": s["final_eval_mean"]}


def _children_cpu() -> float:
    """User + system CPU seconds of the finished child processes so far (steadier than wall time on a shared
    machine: another process's load stretches the wall clock, not the work done)."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def sb3_one(seed: int) -> dict:
    return peers.run_sb3("CartPole-v1", seed, SB3_ZOO, SB3_STEPS, EVAL_EVERY, EVAL_EPISODES,
                         stop_threshold=THRESHOLD, stop_after=1)


def has_sb3() -> bool:
    return importlib.util.find_spec("stable_baselines3") is not None


def _load() -> str:
    return f"{os.getloadavg()[0]:.1f}" if hasattr(os, "getloadavg") else "?"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", default="1,2,3", help="comma-separated seeds (default 1,2,3)")
    ap.add_argument("--base", type=Path, help="a second checkout to time beside this one (its src/ is used)")
    ap.add_argument("--one", choices=["sb3"], help=argparse.SUPPRESS)
    ap.add_argument("--seed", type=int, default=0, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.one:
        print(json.dumps(sb3_one(args.seed)))
        return
    seeds = [int(s) for s in args.seeds.split(",")]
    trees = {"this": HERE, **({"base": args.base.resolve()} if args.base else {})}
    sb3 = has_sb3()
    load_before = _load()
    rows: list[dict] = []
    for i, seed in enumerate(seeds):
        row: dict = {"seed": seed}
        order = list(trees) if i % 2 == 0 else list(reversed(trees))  # alternate which goes first
        for name in order:
            row[name] = whole_command(trees[name], seed)
            row[f"{name}_startup"] = whole_command(trees[name], seed, ["--set", f"train.total_steps={STARTUP_STEPS}"])
            print(f"seed {seed} {name:4s}: whole command {row[name]['wall_s']:.2f} s ({row[name]['cpu_s']:.2f} CPU s; "
                  f"solved at step "
                  f"{row[name]['solved_step']}, {row[name]['env_steps']} env steps, final {row[name]['final_eval']})"
                  f"; start-up only {row[f'{name}_startup']['wall_s']:.2f} s", flush=True)
        if sb3:
            r = peers.run_in_subprocess(__file__, ["--one", "sb3", "--seed", str(seed)])
            row["sb3_step"], row["sb3_s"] = peers.first_solved(r["evals"], THRESHOLD)
            print(f"seed {seed} sb3 : first >= {THRESHOLD:.0f} at step {row['sb3_step']} after "
                  f"{row['sb3_s'] and round(row['sb3_s'], 2)} training s", flush=True)
        rows.append(row)

    med = {name: peers.median([r[name]["wall_s"] for r in rows]) for name in trees}
    med_cpu = {name: peers.median([r[name]["cpu_s"] for r in rows]) for name in trees}
    med_start = {name: peers.median([r[f"{name}_startup"]["wall_s"] for r in rows]) for name in trees}
    load_after = _load()
    med_sb3 = peers.median([r.get("sb3_s") for r in rows]) if sb3 else None
    cmd = "python benchmarks/whole_command_vs_sb3.py --seeds " + args.seeds + (" --base BASE" if args.base else "")
    lines = [SECTION, "",
             f"Measured {time.strftime('%Y-%m-%d')} on {platform.machine()}, Python {platform.python_version()}, "
             f"{peers.cpu_count()} cores, load average {load_before} before the runs and {load_after} after; "
             f"`{cmd}`. Each number is one fresh process, the runs in turn seed by seed. *Whole command*: "
             "`dqnlab train cartpole --seed S` from the shell to its exit (imports, training, every evaluation, "
             "checkpoints), wall seconds and the process's CPU seconds (user + system; less stretched by other "
             "load on a shared machine). *Start-up*: the same command stopped after "
             f"{STARTUP_STEPS} env steps (imports, the run folder, checkpoints, one evaluation). SB3: zoo "
             "hyperparameters, training seconds to its first greedy evaluation >= 475 (evaluations not counted)."
             + ("" if sb3 else " **Stable-Baselines3 is not installed in this environment**, so no SB3 column "
                               "and no ratio were measured in this run."),
             ""]
    head = "| seed |" + "".join(f" {n}: whole command s | {n}: CPU s | {n}: solved at step | {n}: start-up s |"
                                for n in trees)
    head += " SB3 training s to >= 475 |" if sb3 else ""
    lines += [head, "|" + "---|" * (1 + 4 * len(trees) + (1 if sb3 else 0))]
    for r in rows:
        cells = "".join(f" {r[n]['wall_s']:.2f} | {r[n]['cpu_s']:.2f} | {r[n]['solved_step']} | "
                        f"{r[f'{n}_startup']['wall_s']:.2f} |" for n in trees)
        cells += f" {peers.fmt(r.get('sb3_s'), 2)} |" if sb3 else ""
        lines.append(f"| {r['seed']} |{cells}")
    lines += ["", "| median | " + " | ".join(trees) + (" | SB3 |" if sb3 else " |"),
              "|---|" + "---|" * (len(trees) + (1 if sb3 else 0)),
              "| whole command s | " + " | ".join(f"{med[n]:.2f}" for n in trees) + (
                  f" | {peers.fmt(med_sb3, 2)} |" if sb3 else " |"),
              "| whole command CPU s | " + " | ".join(f"{med_cpu[n]:.2f}" for n in trees) + (" | |" if sb3 else " |"),
              "| start-up s | " + " | ".join(f"{med_start[n]:.2f}" for n in trees) + (" | |" if sb3 else " |")]
    if "base" in trees:
        lines.append(f"\nthis / base, whole command: {med['this'] / med['base']:.3f} (wall), "
                     f"{med_cpu['this'] / med_cpu['base']:.3f} (CPU); start-up saved: "
                     f"{med_start['base'] - med_start['this']:.2f} s (medians).")
    if sb3:
        lines.append(f"\nwhole command / SB3 training to >= 475 (medians): {peers.ratio(med['this'], med_sb3)} "
                     "(the goal: at most 0.2).")
    publish(SECTION, "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
