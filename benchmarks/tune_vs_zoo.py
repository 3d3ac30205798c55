"""`dqnlab tune` against rl-baselines3-zoo's Optuna search (`python -m rl_zoo3.train -optimize`) for DQN, side by
side on this machine: the same env, number of trials, env steps a trial, evaluations a trial and episodes an
evaluation, both TPE with the median pruner (each after the same 5 random trials), one seed a trial, one process
each. Both objectives are the last evaluation's mean return (rl-zoo's, and dqnlab's `final`); each search's best
value and wall time go to benchmarks/RESULTS.md. The spaces differ (each tool's own: dqnlab's file, rl-zoo's
`sample_dqn_params`), so this compares two tools as a user runs them, not two samplers.

    .venv/bin/python benchmarks/tune_vs_zoo.py --trials 40 --steps 100000
    .venv/bin/python benchmarks/tune_vs_zoo.py --env CartPole-v1 --preset cartpole \\
        --space src/dqnlab/spaces/cartpole-tiny.yaml --trials 2 --steps 2000 --no-publish   # a check (seconds)

Needs rl_zoo3 (`pip install 'dqnlab[bench]'`: rl_zoo3, its stable-baselines3, and pandas for its report), here
or in the Python that --zoo-python names.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

sys.path.insert(0, str(Path(__file__).parent))
from _results import publish  # noqa: E402

# Random trials before TPE and before the median pruner acts, on both sides (rl-zoo's --n-startup-trials sets
# both; its default, 10, would leave a 10-trial search random and unpruned).
STARTUP = 5


def run_zoo(env: str, trials: int, steps: int, evaluations: int, episodes: int, root: Path, seed: int,
            python: str) -> dict:
    cmd = [python, "-m", "rl_zoo3.train", "--algo", "dqn", "--env", env, "-n", str(steps), "-optimize",
           "--n-trials", str(trials), "--n-jobs", "1", "--sampler", "tpe", "--pruner", "median",
           "--n-evaluations", str(evaluations), "--n-startup-trials", str(STARTUP),
           "--eval-episodes", str(episodes), "--seed", str(seed),
           "--num-threads", "1", "--device", "cpu", "-f", str(root / "zoo"), "--storage",
           f"sqlite:///{root / 'zoo.db'}", "--study-name", "zoo"]
    t0 = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if done.returncode != 0:
        raise SystemExit(f"rl_zoo3.train exited {done.returncode}:\n{done.stderr[-3000:]}")
    reports = sorted((root / "zoo").rglob("report_*.csv"))
    if not reports:
        raise SystemExit(f"rl_zoo3 left no report_*.csv under {root / 'zoo'}")
    with reports[-1].open(newline="") as f:
        rows = list(csv.DictReader(f))
    states = [r.get("state", "") for r in rows]
    values = [float(r["value"]) for r in rows if r.get("state") == "COMPLETE" and r.get("value")]
    return {"tool": "rl-zoo (rl_zoo3.train -optimize)", "wall_s": wall, "trials": len(rows),
            "complete": states.count("COMPLETE"), "pruned": states.count("PRUNED"),
            "best": max(values) if values else None}


def run_dqnlab(preset: str, space_file: str, trials: int, steps: int, evaluations: int, episodes: int,
               root: Path, seed: int) -> dict:
    space = yaml.safe_load(Path(space_file).read_text())
    space["objective"] = {"metric": "final"}
    space["budget"] = {"total_steps": steps, "seeds": 1, "eval_every": max(1, steps // evaluations)}
    space["sampler"] = {"name": "tpe", "seed": seed, "startup_trials": STARTUP}
    space["pruner"] = {"name": "median", "startup_trials": STARTUP}
    path = root / "space.yaml"
    path.write_text(yaml.safe_dump(space, sort_keys=False))
    cmd = [sys.executable, "-m", "dqnlab", "tune", preset, "--space", str(path), "--trials", str(trials),
           "--out", str(root / "dqnlab"), "--seed", str(seed), "--set", f"train.eval_episodes={episodes}",
           "--set", "train.stop_threshold=null", "--set", "train.stop_after_evals=null", "-q"]
    t0 = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if done.returncode != 0:
        raise SystemExit(f"dqnlab tune exited {done.returncode}:\n{done.stderr[-3000:]}")
    r = json.loads((root / "dqnlab" / "tune.json").read_text())["results"]
    return {"tool": "dqnlab tune", "wall_s": wall, "trials": r["trials"], "complete": r["counts"].get("complete", 0),
            "pruned": r["counts"].get("pruned", 0), "best": (r.get("best") or {}).get("value")}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--env", default="LunarLander-v3")
    ap.add_argument("--preset", default="lunarlander")
    ap.add_argument("--space", default="src/dqnlab/spaces/lunarlander.yaml")
    ap.add_argument("--trials", type=int, default=40)
    ap.add_argument("--steps", type=int, default=100_000, help="env steps a trial")
    ap.add_argument("--evaluations", type=int, default=10, help="evaluations a trial (what the pruners judge)")
    ap.add_argument("--episodes", type=int, default=10, help="episodes an evaluation")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--zoo-python", default=sys.executable,
                    help="the Python that runs rl_zoo3 (default this one); rl_zoo3 pins older pillow and dateutil "
                         "than dqnlab's dev tools take, so a separate environment keeps both as they are")
    ap.add_argument("--no-publish", action="store_true", help="print the section, leave RESULTS.md alone")
    args = ap.parse_args()
    found = subprocess.run([args.zoo_python, "-c", "import rl_zoo3"], capture_output=True).returncode == 0
    if not found:
        raise SystemExit(f"rl_zoo3 does not import in {args.zoo_python}: pip install 'dqnlab[bench]' (or pip "
                         "install rl_zoo3 'gymnasium[box2d]'), or name the Python that has it with --zoo-python")
    load = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        (root / "a").mkdir()
        (root / "b").mkdir()
        rows = [run_dqnlab(args.preset, args.space, args.trials, args.steps, args.evaluations, args.episodes,
                           root / "a", args.seed),
                run_zoo(args.env, args.trials, args.steps, args.evaluations, args.episodes, root / "b", args.seed,
                        args.zoo_python)]
    heading = f"## dqnlab tune against rl-zoo's Optuna search: DQN on {args.env}"
    lines = [heading, "",
             f"`python benchmarks/tune_vs_zoo.py --env {args.env} --preset {args.preset} --trials {args.trials} "
             f"--steps {args.steps} --evaluations {args.evaluations} --episodes {args.episodes}`", "",
             f"Both: TPE and the median pruner, {args.trials} trials of {args.steps:,} env steps and one seed, "
             f"{args.evaluations} evaluations of {args.episodes} episodes a trial, one process; the objective is the "
             f"last evaluation's mean return. Each its own space (dqnlab: {args.space}; rl-zoo: its "
             f"sample_dqn_params). {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, load "
             f"average {load:.1f} before the runs.", "",
             "| tool | trials | completed | pruned | best value | wall s |", "|---|---|---|---|---|---|"]
    for r in rows:
        best = "-" if r["best"] is None else f"{r['best']:.1f}"
        lines.append(f"| {r['tool']} | {r['trials']} | {r['complete']} | {r['pruned']} | {best} | {r['wall_s']:.0f} |")
    text = "\n".join(lines) + "\n"
    if args.no_publish:
        print(text)
    else:
        publish(heading, text)


if __name__ == "__main__":
    main()
