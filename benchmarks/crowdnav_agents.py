"""CrowdNav agents side by side at one budget: `crowdnav`'s DQN against its variants (Rainbow, demonstrations,
the motion-aware input), each over the same seeds, each scored over 500 test episodes with the weights it ends
with and with its best-evaluated ones (``dqnlab eval RUN --episodes 500 [--best] --json``: the same test seeds
for every variant of a seed).

    .venv/bin/python benchmarks/crowdnav_agents.py train --variants dqn rainbow --seeds 0-2 --steps 300000 \\
        --out runs/crowdnav-agents
    .venv/bin/python benchmarks/crowdnav_agents.py table --out runs/crowdnav-agents [--episodes 500] [--publish]

Each variant's seeds go into OUT/VARIANT/seed_S: one population (``dqnlab train PRESET --seeds``) where the
stacked learner takes the variant, a run per seed otherwise (Rainbow's noisy C51 head; conv networks, which are
slower stacked on a CPU). ``train`` skips a variant whose folder is there. ``table`` evaluates every finished run
(each evaluation kept in OUT/VARIANT/seed_S/test-{final,best}.json, so a second call only evaluates what is new)
and writes the table; ``--publish`` puts it in benchmarks/RESULTS.md.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from _results import publish  # noqa: E402

SECTION = "## CrowdNav: DQN against its variants at one budget"
DQNLAB = [sys.executable, "-m", "dqnlab"]
# the motion-aware input on an MLP: the last 3 scans, the two earlier ones moved into the robot's current frame
HISTORY = ["env.kwargs.lidar_history=3", "env.kwargs.lidar_history_frame=current"]
# variant -> (preset, overrides, trains as a population)
VARIANTS: dict[str, tuple[str, list[str], bool]] = {
    "dqn": ("crowdnav", [], True),
    "rainbow": ("crowdnav-rainbow", [], False),
    "demos": ("crowdnav", ["replay.demonstrations=500"], True),
    "demos-margin": ("crowdnav", ["replay.demonstrations=500", "agent.demo_margin=1.0"], False),
    "conv": ("crowdnav-conv", [], False),
    "rainbow-orca": ("crowdnav-rainbow", ["env.kwargs.pedestrian_model=orca"], False),
    "history": ("crowdnav", HISTORY, True),
    "rainbow-safety": ("crowdnav-tuned", [], False),
    "rainbow-history": ("crowdnav-rainbow", HISTORY, False),
}
WHAT = {
    "dqn": "the `crowdnav` preset",
    "rainbow": "preset `crowdnav-rainbow`: C51 on a noisy dueling head, prioritized replay, epsilon 0",
    "demos": "`crowdnav` with 500 episodes of the clairvoyant planner in the replay before the first step "
             "(`replay.demonstrations=500`)",
    "demos-margin": "the same demonstrations and DQfD's large-margin loss on them (`agent.demo_margin=1.0`, "
                    "margin 0.8)",
    "conv": "preset `crowdnav-conv`: the last 3 scans in the current frame, a circular 1D convolution",
    "rainbow-orca": "`crowdnav-rainbow` among ORCA pedestrians (`env.kwargs.pedestrian_model=orca`), trained and "
                    "tested there",
    "history": "`crowdnav` on the last 3 scans, the earlier two in the current frame (`env.kwargs.lidar_history=3`, "
               "`lidar_history_frame=current`), the same MLP on 305 inputs",
    "rainbow-safety": "preset `crowdnav-tuned`: `crowdnav-rainbow` with a collision penalty as large as the goal's "
                      "reward and the proximity term from 0.5 m (`env.kwargs.collision_reward=-1.0`, "
                      "`discomfort_distance_m=0.5`)",
    "rainbow-history": "`crowdnav-rainbow` on the same 3-scan history as `history`",
}


def _seeds(text: str) -> list[int]:
    from dqnlab.population.members import parse_seeds

    return parse_seeds(text)


def train(variants: list[str], seeds: list[int], steps: int, out: Path) -> None:
    for v in variants:
        preset, overrides, stacked = VARIANTS[v]
        sets = [a for o in [*overrides, f"train.total_steps={steps}"] for a in ("--set", o)]
        folder = out / v
        if folder.exists():
            print(f"{v}: {folder} is there; skipped")
            continue
        t0 = time.perf_counter()
        if stacked:
            cmds = [[*DQNLAB, "train", preset, "--seeds", ",".join(map(str, seeds)), "--out", str(folder), "-q",
                     *sets]]
        else:
            cmds = [[*DQNLAB, "train", preset, "--seed", str(s), "--out", str(folder / f"seed_{s}"), "-q", *sets]
                    for s in seeds]
        for cmd in cmds:
            subprocess.run(cmd, check=True)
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


def table(out: Path, episodes: int) -> tuple[list[str], list[str]]:
    rows, means = [], []
    for v in VARIANTS:
        runs = sorted((out / v).glob("seed_*"), key=lambda p: int(p.name.split("_")[1])) if (out / v).exists() else []
        got = []
        for run in runs:
            try:
                summary = json.loads((run / "summary.json").read_text())
            except (OSError, ValueError):
                continue
            if summary.get("status") != "finished":
                continue
            final, best = _evaluate(run, False, episodes), _evaluate(run, True, episodes)
            got.append((final, best))
            rows.append(f"| {v} | {summary['seed']} | {summary['env_steps']:,} | {summary['train_wall_s']:.0f} | "
                        f"{_rates(final)} | {_ttg(final)} | {best.get('step', 0):,} | {_rates(best)} | {_ttg(best)} |")
        if got:
            fs = [f["success_rate"] for f, _ in got]
            bs = [b["success_rate"] for _, b in got]
            fc = [f["collision_rate"] for f, _ in got]
            bc = [b["collision_rate"] for _, b in got]
            means.append(f"| {v} | {WHAT[v]} | {len(got)} | {np.mean(fs):.3f} ({min(fs):.3f}-{max(fs):.3f}) | "
                         f"{np.mean(fc):.3f} ({min(fc):.3f}-{max(fc):.3f}) | "
                         f"{np.mean(bs):.3f} ({min(bs):.3f}-{max(bs):.3f}) | "
                         f"{np.mean(bc):.3f} ({min(bc):.3f}-{max(bc):.3f}) |")
    return rows, means


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    t = sub.add_parser("train")
    t.add_argument("--variants", nargs="+", default=["dqn", "rainbow"], choices=list(VARIANTS))
    t.add_argument("--seeds", default="0-2")
    t.add_argument("--steps", type=int, default=300_000)
    t.add_argument("--out", type=Path, default=Path("runs/crowdnav-agents"))
    b = sub.add_parser("table")
    b.add_argument("--out", type=Path, default=Path("runs/crowdnav-agents"))
    b.add_argument("--episodes", type=int, default=500)
    b.add_argument("--publish", action="store_true")
    b.add_argument("--note", default="", help="how the runs were made, for the section's first paragraph")
    args = ap.parse_args()
    if args.cmd == "train":
        train(args.variants, _seeds(args.seeds), args.steps, args.out)
        return
    rows, means = table(args.out, args.episodes)
    text = "\n".join([
        SECTION, "",
        f"Tabled {time.strftime('%Y-%m-%d')} on {platform.machine()} ({os.cpu_count()} CPUs); `python "
        f"benchmarks/crowdnav_agents.py table --out {args.out} --episodes {args.episodes}`, the runs made by its "
        "`train` command (circle crossing, 5 pedestrians who do not see the robot, social-force ones but where the "
        "variant says ORCA, 21 turn rates at 1 m/s, the LIDAR alone). Each run scored over "
        f"{args.episodes} test episodes (`dqnlab eval`'s seeds for its seed, the same for every variant) with "
        "its final weights and with its best-evaluated ones (`--best`: the best of its 100-episode evaluations "
        "every 25k env steps)." + (f" {args.note}" if args.note else ""), "",
        "| variant | what | seeds | success, final weights: mean (range) | collision, final | success, best "
        "weights | collision, best |", "|---|---|---|---|---|---|---|", *means, "",
        "| variant | seed | env steps | train s | final: success / collision / timeout | time to goal s | best "
        "weights at step | best: success / collision / timeout | time to goal s |",
        "|---|---|---|---|---|---|---|---|---|", *rows, ""])
    publish(SECTION, text, write=args.publish)


if __name__ == "__main__":
    main()
