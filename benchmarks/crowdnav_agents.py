"""CrowdNav agents side by side at one budget: `crowdnav`'s DQN against its variants (Rainbow, demonstrations,
the motion-aware input), each over the same seeds, each scored over 500 test episodes with the weights it ends
with and with its best-evaluated ones (``dqnlab eval RUN --episodes 500 [--best] --json``: the same test seeds
for every variant of a seed).

    .venv/bin/python benchmarks/crowdnav_agents.py train --variants dqn rainbow --seeds 0-2 --steps 300000 \\
        --out runs/crowdnav-agents [--jobs 3]
    .venv/bin/python benchmarks/crowdnav_agents.py table --out runs/crowdnav-agents [--episodes 500] [--publish]

Each variant's seeds go into OUT/VARIANT/seed_S: one population (``dqnlab train PRESET --seeds``) where the
stacked learner takes the variant, a run per seed otherwise (Rainbow's noisy C51 head; conv networks, which are
slower stacked on a CPU), ``--jobs`` of them at once. ``train`` skips a variant whose folder is there. ``table``
evaluates every finished run (each evaluation kept in OUT/VARIANT/seed_S/test-{final,best}.json, so a second call
only evaluates what is new), keeps each run's line in benchmarks/data/crowdnav_agents.jsonl (``--store``), and
writes the table from that store: a run folder that is there replaces its line, one that is gone (another machine,
another session) keeps it, so a table built over sessions loses no run. How the runs were made (machine load,
stops, resumes) is in benchmarks/data/crowdnav_agents-note.md, edited by hand and put under the table's heading.
``--publish`` puts it in benchmarks/RESULTS.md.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from _results import note_lines, publish  # noqa: E402

SECTION = "## CrowdNav: DQN against its variants at one budget"
STORE = Path(__file__).parent / "data" / "crowdnav_agents.jsonl"
# how the stored runs were made, by hand: a paragraph the table carries under its first
NOTE = Path(__file__).parent / "data" / "crowdnav_agents-note.md"
DQNLAB = [sys.executable, "-m", "dqnlab"]
# the motion-aware input on an MLP: the last 3 scans, the two earlier ones moved into the robot's current frame
HISTORY = ["env.kwargs.lidar_history=3", "env.kwargs.lidar_history_frame=current"]
# a longer memory: the last 8 scans (1.75 s at 0.25 s a step, against the 3 scans' 0.5 s), all in the current frame
HISTORY8 = ["env.kwargs.lidar_history=8", "env.kwargs.lidar_history_frame=current"]
# speed levels: full, half and stop at each of the 21 turn rates (63 actions), with a small price on time so that
# stopping is not free (0.0025 a 0.25 s step: 0.01 a second, 0.13 over a 13 s path)
SLOW = ["env.kwargs.slow_down=true", "env.kwargs.step_cost=0.0025"]
# variant -> (preset, overrides, trains as a population)
VARIANTS: dict[str, tuple[str, list[str], bool]] = {
    "dqn": ("crowdnav", [], True),
    "rainbow": ("crowdnav-rainbow", [], False),
    "demos": ("crowdnav", ["replay.demonstrations=500"], True),
    "demos-margin": ("crowdnav", ["replay.demonstrations=500", "agent.demo_margin=1.0"], False),
    "conv": ("crowdnav-conv", [], False),
    "conv-long": ("crowdnav-conv", ["net.name=lidar-conv1d-long"], False),
    "rainbow-orca": ("crowdnav-rainbow", ["env.kwargs.pedestrian_model=orca"], False),
    "history": ("crowdnav", HISTORY, True),
    "rainbow-safety": ("crowdnav-tuned", [], False),
    "rainbow-history": ("crowdnav-rainbow", HISTORY, False),
    "tuned-history": ("crowdnav-tuned", HISTORY, False),
    "tuned-history-500k": ("crowdnav-tuned", HISTORY, False),
    "tuned-history8": ("crowdnav-tuned", HISTORY8, False),
    "tuned-slow": ("crowdnav-tuned", SLOW, False),
    "tuned-slow-400k": ("crowdnav-tuned", SLOW, False),
    "tuned-orca": ("crowdnav-tuned", ["env.kwargs.pedestrian_model=orca"], False),
}
# variants made by training another variant's finished runs longer: variant -> (that variant, env steps in all),
# by `dqnlab resume RUN --set train.total_steps=STEPS` on a copy of each of its seeds' folders
LONGER: dict[str, tuple[str, int]] = {"tuned-history-500k": ("tuned-history", 500_000),
                                      "tuned-slow-400k": ("tuned-slow", 400_000)}
WHAT = {
    "dqn": "the `crowdnav` preset",
    "rainbow": "preset `crowdnav-rainbow`: C51 on a noisy dueling head, prioritized replay, epsilon 0",
    "demos": "`crowdnav` with 500 episodes of the clairvoyant planner in the replay before the first step "
             "(`replay.demonstrations=500`)",
    "demos-margin": "the same demonstrations and DQfD's large-margin loss on them (`agent.demo_margin=1.0`, "
                    "margin 0.8)",
    "conv": "preset `crowdnav-conv`: the last 3 scans in the current frame, a circular 1D convolution",
    "conv-long": "`crowdnav-conv` on Long et al. 2018's whole network (`net.name=lidar-conv1d-long`): 256 units on "
                 "the convolutions' features before the goal and velocity join them, then 128",
    "rainbow-orca": "`crowdnav-rainbow` among ORCA pedestrians (`env.kwargs.pedestrian_model=orca`), trained and "
                    "tested there",
    "history": "`crowdnav` on the last 3 scans, the earlier two in the current frame (`env.kwargs.lidar_history=3`, "
               "`lidar_history_frame=current`), the same MLP on 305 inputs",
    "rainbow-safety": "preset `crowdnav-tuned`: `crowdnav-rainbow` with a collision penalty as large as the goal's "
                      "reward and the proximity term from 0.5 m (`env.kwargs.collision_reward=-1.0`, "
                      "`discomfort_distance_m=0.5`)",
    "rainbow-history": "`crowdnav-rainbow` on the same 3-scan history as `history`",
    "tuned-history": "preset `crowdnav-tuned` on the same 3-scan history as `history`",
    "tuned-history-500k": "tuned-history's runs trained on to 500k env steps (`dqnlab resume RUN --set "
                          "train.total_steps=500000`; prioritized replay's beta then anneals over the longer run)",
    "tuned-history8": "preset `crowdnav-tuned` on the last 8 scans (1.75 s), the earlier seven in the current frame "
                      "(`env.kwargs.lidar_history=8`, `lidar_history_frame=current`; 805 inputs)",
    "tuned-slow": "preset `crowdnav-tuned` with the half-speed and stop actions (`env.kwargs.slow_down=true`, 63 "
                  "actions) and a time cost (`env.kwargs.step_cost=0.0025`, 0.01 a second)",
    "tuned-slow-400k": "tuned-slow's runs (preset `crowdnav-stop`) trained on to 400k env steps (`dqnlab resume RUN "
                       "--set train.total_steps=400000`)",
    "tuned-orca": "preset `crowdnav-tuned` among ORCA pedestrians (`env.kwargs.pedestrian_model=orca`), trained and "
                  "tested there",
}


def _seeds(text: str) -> list[int]:
    from dqnlab.population.members import parse_seeds

    return parse_seeds(text)


def _run_all(cmds: list[list[str]], jobs: int) -> None:
    """Run ``cmds``, at most ``jobs`` at a time; a command that fails stops the rest (those running are waited
    for, their checkpoints kept) and raises CalledProcessError."""
    waiting, running, failed = list(cmds), [], None
    while waiting or running:
        while waiting and len(running) < jobs and failed is None:
            running.append(subprocess.Popen(waiting.pop(0)))
        done = [p for p in running if p.poll() is not None]
        for p in done:
            running.remove(p)
            if p.returncode != 0 and failed is None:
                failed = p
        if failed is not None and not running:
            raise subprocess.CalledProcessError(failed.returncode, failed.args)
        if failed is not None:
            waiting.clear()
        if not done:
            time.sleep(0.5)


def train(variants: list[str], seeds: list[int], steps: int, out: Path, jobs: int = 1) -> None:
    for v in variants:
        preset, overrides, stacked = VARIANTS[v]
        sets = [a for o in [*overrides, f"train.total_steps={steps}"] for a in ("--set", o)]
        folder = out / v
        if folder.exists():
            print(f"{v}: {folder} is there; skipped")
            continue
        t0 = time.perf_counter()
        if v in LONGER:
            source, total = LONGER[v]
            for s in seeds:
                shutil.copytree(out / source / f"seed_{s}", folder / f"seed_{s}")
                for kept in [*(folder / f"seed_{s}").glob("test-*.json"),
                             *(folder / f"seed_{s}").glob("collisions-*.json")]:
                    kept.unlink()  # the source's evaluations, not this run's
            cmds = [[*DQNLAB, "resume", str(folder / f"seed_{s}"), "-q", "--set", f"train.total_steps={total}"]
                    for s in seeds]
        elif stacked:
            cmds = [[*DQNLAB, "train", preset, "--seeds", ",".join(map(str, seeds)), "--out", str(folder), "-q",
                     *sets]]
        else:
            cmds = [[*DQNLAB, "train", preset, "--seed", str(s), "--out", str(folder / f"seed_{s}"), "-q", *sets]
                    for s in seeds]
        _run_all(cmds, jobs)
        print(f"{v}: {time.perf_counter() - t0:.0f} s")


def _evaluate(run: Path, best: bool, episodes: int) -> dict:
    kept = run / f"test-{'best' if best else 'final'}.json"
    if kept.exists():
        data = json.loads(kept.read_text())
        if data.get("episodes") == episodes:
            return data
    cmd = [*DQNLAB, "eval", str(run), "--episodes", str(episodes), "--json", *(["--best"] if best else [])]
    done = subprocess.run(cmd, check=True, capture_output=True, text=True)
    data = json.loads(done.stdout)
    data.pop("returns", None)
    kept.write_text(json.dumps(data, indent=2) + "\n")
    return data


def _rates(d: dict) -> str:
    return f"{d['success_rate']:.3f} / {d['collision_rate']:.3f} / {d['timeout_rate']:.3f}"


def _ttg(d: dict) -> str:
    t = d.get("mean_time_to_goal_s")
    return "-" if t is None or not np.isfinite(t) else f"{t:.1f}"


def _summary(evaluation: dict) -> dict:
    """An evaluation's numbers without its per-episode lists (those stay in the run folder's test-*.json)."""
    return {k: x for k, x in evaluation.items() if not isinstance(x, (list, dict))}


def _record(v: str, run: Path, episodes: int) -> dict | None:
    """A finished run's line for the store, its evaluations made (or read back) first; None while it runs."""
    try:
        summary = json.loads((run / "summary.json").read_text())
    except (OSError, ValueError):
        return None
    if summary.get("status") != "finished":
        return None
    return {"variant": v, "seed": summary["seed"], "env_steps": summary["env_steps"],
            "train_wall_s": summary["train_wall_s"], "final": _summary(_evaluate(run, False, episodes)),
            "best": _summary(_evaluate(run, True, episodes)), "tabled": time.strftime("%Y-%m-%d")}


def load_store(store: Path) -> dict[tuple[str, int], dict]:
    kept: dict[tuple[str, int], dict] = {}
    if store.exists():
        for line in store.read_text().splitlines():
            if line.strip():
                r = json.loads(line)
                r["final"], r["best"] = _summary(r["final"]), _summary(r["best"])
                kept[(r["variant"], r["seed"])] = r
    return kept


def ordered(records) -> list[dict]:
    """Store lines in VARIANTS' order (variants it no longer names last), then by seed."""
    order = {v: i for i, v in enumerate(VARIANTS)}
    return sorted(records, key=lambda r: (order.get(r["variant"], len(order)), r["variant"], r["seed"]))


def gather(out: Path, episodes: int, store: Path) -> list[dict]:
    """The store's lines with every finished run under ``out`` put in (written back), in VARIANTS' order, then by
    seed; lines scored over another number of test episodes are left out of the table, not of the store."""
    kept = load_store(store)
    for v in VARIANTS:
        for run in sorted((out / v).glob("seed_*")) if (out / v).exists() else []:
            r = _record(v, run, episodes)
            if r is not None:
                old = kept.get((v, r["seed"]))
                if old is not None and old.get("final") == r["final"] and old.get("best") == r["best"]:
                    r["tabled"] = old["tabled"]  # the same run, tabled again
                kept[(v, r["seed"])] = r
    lines = ordered(kept.values())
    store.parent.mkdir(exist_ok=True)
    store.write_text("".join(json.dumps(r) + "\n" for r in lines))
    return [r for r in lines if r["variant"] in VARIANTS and r["final"].get("episodes") == episodes
            and r["best"].get("episodes") == episodes]


def _span(xs: list[float], digits: int = 3) -> str:
    """Median (range) over seeds."""
    xs = [x for x in xs if x is not None and np.isfinite(x)]
    return "-" if not xs else f"{np.median(xs):.{digits}f} ({min(xs):.{digits}f}-{max(xs):.{digits}f})"


def table(records: list[dict]) -> tuple[list[str], list[str]]:
    rows, means = [], []
    for v in VARIANTS:
        got = [r for r in records if r["variant"] == v]
        for r in got:
            final, best = r["final"], r["best"]
            rows.append(f"| {v} | {r['seed']} | {r['env_steps']:,} | {r['train_wall_s']:.0f} | "
                        f"{_rates(final)} | {_ttg(final)} | {best.get('step', 0):,} | {_rates(best)} | {_ttg(best)} |")
        if got:
            means.append(f"| {v} | {WHAT[v]} | {len(got)} | "
                         + " | ".join(_span([r[w][k] for r in got]) for w, k in (
                             ("final", "success_rate"), ("final", "collision_rate"), ("best", "success_rate"),
                             ("best", "collision_rate")))
                         + f" | {_span([r['final'].get('mean_time_to_goal_s') for r in got], 1)} |")
    return rows, means


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    t = sub.add_parser("train")
    t.add_argument("--variants", nargs="+", default=["dqn", "rainbow"], choices=list(VARIANTS))
    t.add_argument("--seeds", default="0-2")
    t.add_argument("--steps", type=int, default=300_000)
    t.add_argument("--out", type=Path, default=Path("runs/crowdnav-agents"))
    t.add_argument("--jobs", type=int, default=1,
                   help="seeds trained at once, each its own process (a variant trained as one population is one)")
    b = sub.add_parser("table")
    b.add_argument("--out", type=Path, default=Path("runs/crowdnav-agents"))
    b.add_argument("--episodes", type=int, default=500)
    b.add_argument("--publish", action="store_true")
    b.add_argument("--store", type=Path, default=STORE, help="the JSON-lines file of tabled runs (default %(default)s)")
    b.add_argument("--note", type=Path, default=NOTE,
                   help="how the runs were made, a paragraph put under the heading's first (default %(default)s)")
    args = ap.parse_args()
    if args.cmd == "train":
        if args.jobs < 1:
            ap.error(f"--jobs = {args.jobs}: must be at least 1")
        train(args.variants, _seeds(args.seeds), args.steps, args.out, args.jobs)
        return
    if args.note != NOTE and not args.note.is_file():
        ap.error(f"--note {args.note}: no such file")
    rows, means = table(gather(args.out, args.episodes, args.store))
    text = "\n".join([
        SECTION, "",
        f"Tabled {time.strftime('%Y-%m-%d')} on {platform.machine()} ({os.cpu_count()} CPUs); `python "
        f"benchmarks/crowdnav_agents.py table --out {args.out} --episodes {args.episodes}`, the runs made by its "
        "`train` command (circle crossing, 5 pedestrians who do not see the robot, social-force ones but where the "
        "variant says ORCA, 21 turn rates at 1 m/s but where it says half speed and stop, the LIDAR alone). Each run "
        "scored over "
        f"{args.episodes} test episodes (`dqnlab eval`'s seeds for its seed, the same for every variant) with "
        "its final weights and with its best-evaluated ones (`--best`: the best of its 100-episode evaluations "
        "every 25k env steps). Over a variant's seeds: the median (the range).", "",
        *note_lines(args.note),
        "| variant | what | seeds | success, final weights | collision, final | success, best weights | collision, "
        "best | time to goal s, final |", "|---|---|---|---|---|---|---|---|", *means, "",
        "| variant | seed | env steps | train s | final: success / collision / timeout | time to goal s | best "
        "weights at step | best: success / collision / timeout | time to goal s |",
        "|---|---|---|---|---|---|---|---|---|", *rows, ""])
    publish(SECTION, text, write=args.publish)


if __name__ == "__main__":
    main()
