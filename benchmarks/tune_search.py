"""A hyperparameter search with `dqnlab tune`, as a user runs it (the whole command timed from the shell), and what
it found: the best value, the trials completed and pruned, the env steps pruning left unspent, the wall time.
Optionally the same search on a second backend (local processes against Ray with as many CPUs), and the best
config retrained at fresh seeds against the base preset at the same seeds (the env steps to the solved level).
Writes its section of benchmarks/RESULTS.md.

    .venv/bin/python benchmarks/tune_search.py lunarlander --space src/dqnlab/spaces/lunarlander.yaml \\
        --trials 40 --workers 2 --backend local --also ray --rerun-seeds 10
    .venv/bin/python benchmarks/tune_search.py cartpole --space src/dqnlab/spaces/cartpole-tiny.yaml \\
        --trials 3 --no-publish            # a check that the script works (seconds)

--set passes overrides to the base config (e.g. train.eval_episodes=3 for a quick check).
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

sys.path.insert(0, str(Path(__file__).parent))
from _results import publish  # noqa: E402

DQNLAB = [sys.executable, "-m", "dqnlab"]


def run_search(preset: str, space: str, trials: int, workers: int, backend: str, out: Path,
               overrides: list[str]) -> dict:
    cmd = [*DQNLAB, "tune", preset, "--space", space, "--trials", str(trials), "--workers", str(workers),
           "--backend", backend, "--out", str(out), "-q", *sum((["--set", o] for o in overrides), [])]
    t0 = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if done.returncode != 0:
        raise SystemExit(f"dqnlab tune ({backend}) exited {done.returncode}:\n{done.stderr[-3000:]}")
    results = json.loads((out / "tune.json").read_text())["results"]
    return {"backend": backend, "workers": workers, "wall_s": wall, **results}


def steps_to_solve(config: str, seeds: str, out: Path, overrides: list[str]) -> dict:
    """``dqnlab train CONFIG --seeds SEEDS`` (one population): each seed's first evaluation at the stop
    threshold (solved_at_step), and the wall time."""
    cmd = [*DQNLAB, "train", config, "--seeds", seeds, "--out", str(out), "-q",
           *sum((["--set", o] for o in overrides), [])]
    t0 = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode not in (0,):
        raise SystemExit(f"dqnlab train {config} exited {done.returncode}:\n{done.stderr[-3000:]}")
    steps, finals = [], []
    for member in sorted(out.glob("seed_*")):
        s = json.loads((member / "summary.json").read_text())
        steps.append(s.get("solved_at_step"))
        finals.append(s.get("final_eval_mean"))
    return {"solved_at_step": steps, "final_eval_mean": finals, "wall_s": time.perf_counter() - t0}


def med_range(values: list, fmt: str = ".0f") -> str:
    got = [v for v in values if v is not None]
    if not got:
        return "-"
    return f"{format(statistics.median(got), fmt)} ({format(min(got), fmt)}-{format(max(got), fmt)})"


def search_row(r: dict) -> str:
    c = r["counts"]
    best = r.get("best") or {}
    value = "-" if best.get("value") is None else f"{best['value']:.4g} (trial {best['number']})"
    spent, saved = r["env_steps"], r["steps_not_spent"]
    share = f"{100 * saved / (spent + saved):.0f}%" if spent + saved else "-"
    return (f"| {r['backend']} | {r['workers']} | {r['trials']} | {c.get('complete', 0)} | {c.get('pruned', 0)} | "
            f"{c.get('fail', 0)} | {value} | {spent:,} | {saved:,} ({share}) | {r['wall_s']:.0f} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("preset")
    ap.add_argument("--space", required=True)
    ap.add_argument("--trials", type=int, default=40)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--backend", default="local", choices=("local", "ray"))
    ap.add_argument("--also", choices=("local", "ray"), help="the same search again on this backend (timed)")
    ap.add_argument("--rerun-seeds", type=int, default=0, help="retrain best.yaml and the base at this many "
                    "fresh seeds (from 100 on) and compare the env steps to the solved level")
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    ap.add_argument("--out", type=Path, help="keep the tune folders here (default: a temporary folder)")
    ap.add_argument("--no-publish", action="store_true", help="print the section, leave RESULTS.md alone")
    args = ap.parse_args()

    load = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        root = args.out or Path(tmp)
        runs = [run_search(args.preset, args.space, args.trials, args.workers, args.backend,
                           root / f"tune-{args.backend}", args.overrides)]
        if args.also and args.also != args.backend:
            runs.append(run_search(args.preset, args.space, args.trials, args.workers, args.also,
                                   root / f"tune-{args.also}", args.overrides))
        rerun = None
        if args.rerun_seeds:
            seeds = f"100-{100 + args.rerun_seeds - 1}"
            best = root / f"tune-{args.backend}" / "best.yaml"
            rerun = {"seeds": seeds,
                     "tuned": steps_to_solve(str(best), seeds, root / "rerun-tuned", args.overrides),
                     "base": steps_to_solve(args.preset, seeds, root / "rerun-base", args.overrides)}
        first = json.loads((root / f"tune-{args.backend}" / "tune.json").read_text())

    space = first["space"]
    lines = [f"## dqnlab tune: {args.preset} search", "",
             f"`python benchmarks/tune_search.py {args.preset} --space {args.space} --trials {args.trials} "
             f"--workers {args.workers} --backend {args.backend}"
             + (f" --also {args.also}" if args.also else "")
             + (f" --rerun-seeds {args.rerun_seeds}" if args.rerun_seeds else "")
             + "".join(f" --set {o}" for o in args.overrides) + "`",
             "",
             f"Objective: {first['direction']} {first['metric']}"
             + (f" (threshold {space['objective']['threshold']:g})" if space["objective"].get("threshold") else "")
             + f", the IQM over {first['seeds']} seed(s) of {first['total_steps']:,} env steps each; sampler "
             f"{space['sampler']['name']}, pruner {space['pruner']['name']}; "
             f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, load average {load:.1f} before "
             "the runs. The whole `dqnlab tune` command is timed.", "",
             "| backend | workers | trials | completed | pruned | failed | best value | env steps spent | "
             "not spent (pruning) | wall s |",
             "|---|---|---|---|---|---|---|---|---|---|",
             *(search_row(r) for r in runs), ""]
    best = runs[0].get("best") or {}
    if best:
        lines += [f"Best params (trial {best['number']}): "
                  + ", ".join(f"`{k}` = {json.dumps(v)}" for k, v in best["params"].items()), ""]
    if rerun:
        t, b = rerun["tuned"], rerun["base"]
        solved_t = sum(s is not None for s in t["solved_at_step"])
        solved_b = sum(s is not None for s in b["solved_at_step"])
        lines += [f"Rerun at fresh seeds {rerun['seeds']} (`dqnlab train ... --seeds`, the base's own budget and "
                  "stop rule): env steps to the stop threshold, median (range) over the seeds that reached it.", "",
                  "| config | reached | env steps to it | final eval return | wall s |", "|---|---|---|---|---|",
                  f"| {args.preset} (base) | {solved_b} of {len(b['solved_at_step'])} | "
                  f"{med_range(b['solved_at_step'])} | {med_range(b['final_eval_mean'], '.1f')} | {b['wall_s']:.0f} |",
                  f"| best.yaml (tuned) | {solved_t} of {len(t['solved_at_step'])} | "
                  f"{med_range(t['solved_at_step'])} | {med_range(t['final_eval_mean'], '.1f')} | {t['wall_s']:.0f} |",
                  ""]
    text = "\n".join(lines)
    if args.no_publish:
        print(text)
    else:
        publish(lines[0], text)


if __name__ == "__main__":
    main()
