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
    continued = (out / "tune.json").exists()
    t0 = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if done.returncode != 0:
        raise SystemExit(f"dqnlab tune ({backend}) exited {done.returncode}:\n{done.stderr[-3000:]}")
    results = json.loads((out / "tune.json").read_text())["results"]
    if continued:  # this command only finished the study: time the trials themselves, across the interruptions
        wall = busy_span(out / "tune.db")
    return {"backend": backend, "workers": workers, "wall_s": wall, "continued": continued, **results}


def busy_span(db: Path) -> float:
    """Seconds in which at least one trial of the study in ``db`` was running: the union of the trials' start to
    end, so the hours between an interrupted search and the command that continued it do not count. Failed
    trials are left out: a trial whose process died is marked failed when the next command starts, so its end
    would bridge the pause."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    spans = []
    for name in optuna.get_all_study_names(f"sqlite:///{db}"):
        for t in optuna.load_study(study_name=name, storage=f"sqlite:///{db}").trials:
            if t.datetime_start and t.datetime_complete and t.state != optuna.trial.TrialState.FAIL:
                spans.append((t.datetime_start.timestamp(), t.datetime_complete.timestamp()))
    total, end = 0.0, float("-inf")
    for a, b in sorted(spans):
        if b > end:
            total += b - max(a, end)
            end = b
    return total


def steps_to_solve(config: str, seeds: str, out: Path, overrides: list[str]) -> dict:
    """``dqnlab train CONFIG --seeds SEEDS`` (one population): each seed's first evaluation at the stop
    threshold (solved_at_step), and the wall time of the command. A population already in ``out`` (this script
    run before, and interrupted) is continued with ``dqnlab resume``, which does nothing to a finished one; its wall
    time is then the longest member's ``wall_s``, which sums the run's parts, and ``resumed`` counts the members
    that were continued."""
    again = (out / "population.json").exists()
    if again:
        cmd = [*DQNLAB, "resume", str(out), "-q"]
    else:
        cmd = [*DQNLAB, "train", config, "--seeds", seeds, "--out", str(out), "-q",
               *sum((["--set", o] for o in overrides), [])]
    t0 = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if done.returncode not in (0,):
        raise SystemExit(f"{' '.join(cmd[2:4])} {config} exited {done.returncode}:\n{done.stderr[-3000:]}")
    steps, finals, walls, resumed = [], [], [], 0
    for member in sorted(out.glob("seed_*")):
        s = json.loads((member / "summary.json").read_text())
        steps.append(s.get("solved_at_step"))
        finals.append(s.get("final_eval_mean"))
        walls.append(s.get("wall_s") or 0.0)
        resumed += bool(s.get("resumes"))
    return {"solved_at_step": steps, "final_eval_mean": finals, "wall_s": max(walls, default=0.0) if again else wall,
            "resumed": resumed}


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
             "the runs. The whole `dqnlab tune` command is timed"
             + ("; a study this command only continued is timed by its trials instead (the union of their start "
                "to end), so the pauses between its parts do not count." if any(r["continued"] for r in runs)
                else "."), "",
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
        for name, r in (("base", b), ("tuned", t)):
            if r["resumed"]:
                lines += [f"The {name} population was interrupted and resumed ({r['resumed']} members continued "
                          "from their last checkpoint; an environment whose state dqnlab cannot save, such as "
                          "Box2D's, starts fresh episodes there, so those members are not step for step the "
                          "uninterrupted run). Its wall time sums the parts.", ""]
    text = "\n".join(lines)
    if args.no_publish:
        print(text)
    else:
        publish(lines[0], text)


if __name__ == "__main__":
    main()
