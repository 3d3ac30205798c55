"""Study 002's Table 1 under its two protocols side by side: the `study2` grid (its text) and the `study2code` grid
(its code), each cell's final score as an interquartile mean with its 95% bootstrap interval over the seeds, and
the episode at which the stop fired, beside 002's numbers (Table 1, and the episodes its text and figures give).

    .venv/bin/python benchmarks/study2_protocols.py [--workers 2] [--text DIR] [--code DIR]
    .venv/bin/python benchmarks/study2_protocols.py --tiny        # 1 seed, 3 episodes a trial: proves it runs

A grid folder given that already holds its finished trials is tabled as it is (run_grid skips finished trials).
"Inside" says whether 002's number lies in the cell's interval: a mechanical comparison, not a verdict on why. The
code's Acrobot runs stop as the text's second Acrobot experiment does (at least -100 for 20 episodes), so they sit
in that row, beside its numbers (C -97, B -100.2, A -108.7); the code has no run of the first (-130) experiment.
"""

from __future__ import annotations

import argparse
import platform
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import yaml

sys.path.insert(0, str(Path(__file__).parent))
import _peers as peers  # noqa: E402
from _results import publish  # noqa: E402

from dqnlab.experiments import load_grid  # noqa: E402
from dqnlab.experiments.backends import make_backend  # noqa: E402
from dqnlab.experiments.runner import run_grid  # noqa: E402
from dqnlab.experiments.table import trial_rows  # noqa: E402
from dqnlab.report.stats import summarize  # noqa: E402

GAMES = ["CartPole-v1", "MountainCar-v0", "Acrobot-v1", "Acrobot-v1-strict"]
NETS = ["a", "b", "c"]
# 002's Table 1 (and its second Acrobot experiment), by game and network
SCORE_002 = {"CartPole-v1": (38.1, 500, 500), "MountainCar-v0": (13.79, 13.29, 1.78),
             "Acrobot-v1": (-94, -161, -385), "Acrobot-v1-strict": (-108.7, -100.2, -97)}
# the episode at which 002's stop fired: its text (CartPole B ~100, C ~250; MountainCar A ~175, B ~65; Acrobot A
# 126, B 177) and its figures; None where it gives none (CartPole A and MountainCar C ran all 1,000 episodes)
STOP_002 = {"CartPole-v1": (None, 100, 250), "MountainCar-v0": (175, 65, None), "Acrobot-v1": (126, 177, None),
            "Acrobot-v1-strict": (None, None, None)}


def tiny_grid(name: str, folder: Path) -> Path:
    """The shipped grid with one seed and at most 3 episodes a trial (a check that the script runs)."""
    spec = yaml.safe_load((Path(__file__).parents[1] / "src" / "dqnlab" / "grids" / f"{name}.yaml").read_text())
    spec["axes"]["seed"] = [0]
    spec["set"] = {**spec.get("set", {}), "train.max_episodes": 3}
    path = folder / f"{name}.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    return path


def run(grid: str | Path, out: Path, workers: int) -> float:
    t0 = time.perf_counter()
    result = run_grid(load_grid(grid), out, make_backend("local", workers),
                      on_event=lambda kind, trial, rec: print(f"  {kind}: {trial.id}", flush=True))
    if result.counts.get("finished", 0) != len(result.trials):
        print(f"warning: {result.counts}", flush=True)
    return time.perf_counter() - t0


def cells(grid_dir: Path, rows_as: dict[str, str] | None = None) -> dict[tuple[str, str], dict[str, Any]]:
    """(table row, network letter) -> the IQM and interval of the final score, and the stop episodes; a grid's
    game label is its table row unless ``rows_as`` maps it to another."""
    _, rows = trial_rows(grid_dir)
    out: dict[tuple[str, str], dict[str, Any]] = {}
    for game in GAMES:
        for letter in NETS:
            done = [r for r in rows if r["labels"].get("game") == game and r["status"] == "finished"
                    and r["labels"]["net.name"].endswith(f"-{letter}") and r["final_score"] is not None]
            if not done:
                continue
            episodes = sorted(r["episodes"] for r in done)
            stopped = sum(not str(r["stop_reason"]).startswith("reached train.") for r in done)
            row = (rows_as or {}).get(game, game)
            out[(row, letter)] = {**summarize([r["final_score"] for r in done]), "episodes": episodes,
                                  "stopped": stopped, "trials": len(done)}
    return out


def _fmt(x: float) -> str:
    return f"{x:.2f}" if abs(x) < 1000 else f"{x:,.0f}"


def cell_text(c: dict[str, Any] | None, ref: float) -> str:
    if c is None:
        return "-"
    inside = "yes" if c["ci_low"] <= ref <= c["ci_high"] else "no"
    ep = c["episodes"]
    median = ep[len(ep) // 2] if len(ep) % 2 else (ep[len(ep) // 2 - 1] + ep[len(ep) // 2]) / 2
    return (f"{_fmt(c['iqm'])} [{_fmt(c['ci_low'])}, {_fmt(c['ci_high'])}] (n = {c['n']}), inside: {inside}; "
            f"stop at episode {median:g} [{ep[0]}-{ep[-1]}], {c['stopped']} of {c['trials']} stopped")


def table(text: dict, code: dict) -> list[str]:
    lines = ["| game | net | 002 score | 002 stop episode | text protocol (`study2`) | code protocol (`study2code`) |",
             "|---|---|---|---|---|---|"]
    for game in GAMES:
        for i, letter in enumerate(NETS):
            ref, stop = SCORE_002[game][i], STOP_002[game][i]
            if (game, letter) not in text and (game, letter) not in code:
                continue
            lines.append(f"| {game} | {letter.upper()} | {ref:g} | {'-' if stop is None else f'~{stop}'} | "
                         f"{cell_text(text.get((game, letter)), ref)} | {cell_text(code.get((game, letter)), ref)} |")
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--text", type=Path, help="the study2 grid's folder (default: a temporary one)")
    ap.add_argument("--code", type=Path, help="the study2code grid's folder (default: a temporary one)")
    ap.add_argument("--tiny", action="store_true", help="1 seed, 3 episodes a trial; prints, writes no RESULTS.md")
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="dqnlab-study2-protocols-"))
    walls = {}
    for name, out in (("study2", args.text or tmp / "study2"), ("study2code", args.code or tmp / "study2code")):
        walls[name] = (run(tiny_grid(name, tmp) if args.tiny else name, out, args.workers), out)
    # the code's Acrobot stop (at least -100 for 20 episodes) is the text's second experiment's: compared there
    text, code = cells(walls["study2"][1]), cells(walls["study2code"][1], {"Acrobot-v1": "Acrobot-v1-strict"})
    heading = "## Study 002's two protocols"
    lines = [heading, "",
             f"Measured {time.strftime('%Y-%m-%d')} on {platform.machine()}, {platform.python_version()}, "
             f"{peers.cpu_count()} cores; `python benchmarks/study2_protocols.py --workers {args.workers}`; wall "
             f"time {walls['study2'][0]:.0f} s (text) + {walls['study2code'][0]:.0f} s (code). Each cell: the IQM "
             "of the final score [95% bootstrap interval] over the seeds, whether 002's number lies inside it, and "
             "the training episode at which the run stopped (median [range]; a run that never met its stop rule "
             "ends at episode 1,000). The code's Acrobot runs stop as the text's second experiment does (at least "
             "-100 for 20 episodes): they sit in that row.", "", *table(text, code), ""]
    if args.tiny:
        print("\n".join(lines))
        return
    publish(heading, "\n".join(lines))


if __name__ == "__main__":
    main()
