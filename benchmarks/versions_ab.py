"""Two versions of dqnlab side by side: whole `dqnlab train cartpole` commands of an older revision (checked out
into a temporary git worktree) and of this tree, run in turn A B A B..., and how long a bad `--set` takes to be
refused. Ratios are taken pair by pair, so the machine's drift cancels. Writes benchmarks/RESULTS.md.

    .venv/bin/python benchmarks/versions_ab.py --base 684d82c --pairs 4
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from _results import publish  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def timed(src: Path, args: list[str]) -> float:
    env = {**os.environ, "PYTHONPATH": str(src)}
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "dqnlab", *args], env=env, capture_output=True, check=False)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", required=True, help="the older revision (A)")
    ap.add_argument("--pairs", type=int, default=4)
    args = ap.parse_args()
    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                          text=True, check=True).stdout.strip()
    with tempfile.TemporaryDirectory() as tmp:
        old = Path(tmp) / "base"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "-q", "--detach", str(old), args.base], check=True)
        try:
            trees = {"A": old / "src", "B": ROOT / "src"}
            train = {k: ["train", "cartpole", "--out", str(Path(tmp) / k), "--overwrite", "-q"] for k in trees}
            bad = ["train", "cartpole", "--set", "agent.lr=abc"]
            for k in trees:  # warm-up: file caches, compiled bytecode
                timed(trees[k], train[k])
            runs: dict[str, list[float]] = {"A": [], "B": []}
            refuse: dict[str, list[float]] = {"A": [], "B": []}
            for _ in range(args.pairs):
                for k in trees:
                    runs[k].append(timed(trees[k], train[k]))
                    refuse[k].append(timed(trees[k], bad))
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(old)], check=False)
    ratio = [a / b for a, b in zip(runs["A"], runs["B"], strict=True)]

    def mr(v: list[float], fmt: str = ".2f") -> str:
        return f"{statistics.median(v):{fmt}} ({min(v):{fmt}}-{max(v):{fmt}})"

    text = "\n".join([
        "## Before and after: the whole `dqnlab train cartpole` command, two revisions side by side", "",
        f"Measured {time.strftime('%Y-%m-%d')}, {os.cpu_count()} cores; `python benchmarks/versions_ab.py --base "
        f"{args.base} --pairs {args.pairs}` (A = {args.base}, B = {head}, run in turn, {args.pairs} pairs after a "
        "warm-up; medians with the range).", "",
        "| | A | B | A / B pair by pair |", "|---|---|---|---|",
        f"| `dqnlab train cartpole` wall s | {mr(runs['A'])} | {mr(runs['B'])} | {mr(ratio)} |",
        f"| a bad `--set` refused, wall s | {mr(refuse['A'])} | {mr(refuse['B'])} | "
        f"{mr([a / b for a, b in zip(refuse['A'], refuse['B'], strict=True)])} |", ""])
    publish(text.splitlines()[0], text)


if __name__ == "__main__":
    main()
