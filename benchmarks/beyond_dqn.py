"""Each of dqnlab's DQN extensions against the plain preset it extends, over seeds: the `cartpole` and
`lunarlander` presets' DQN, then the same preset with one choice changed (a distributional head, noisy nets,
Munchausen, Rainbow's combination). Each run is the whole `dqnlab train PRESET --set ... --seed N` command; per
variant the IQM over seeds, with its 95% bootstrap interval, of the env steps and the training seconds to the
first greedy evaluation at the solved level (runs that never reach it count at their whole budget, marked), and of
the final greedy evaluation. Writes its section of benchmarks/RESULTS.md.

Each finished run is appended to benchmarks/data/beyond_dqn-PRESET.jsonl (when it ran, the load before it); a
later call runs only the (variant, seed) pairs that file lacks and tabulates them all, so a long measurement can
be spread over sessions or resumed after an interruption (``--fresh`` starts the file over).

    .venv/bin/python benchmarks/beyond_dqn.py cartpole --seeds 5 --workers 2
    .venv/bin/python benchmarks/beyond_dqn.py lunarlander --seeds 5 --workers 2 [--variants dqn qr-dqn]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from _results import publish  # noqa: E402

from dqnlab.config import load_config  # noqa: E402
from dqnlab.report.stats import summarize  # noqa: E402

DQNLAB = [sys.executable, "-m", "dqnlab"]
# What each variant changes in the preset (the rest is the preset's; a variant naming a preset runs that preset).
# The distributional losses replace the cartpole preset's MSE by their own (C51: the cross-entropy; QR-DQN, IQN:
# the quantile Huber loss), and C51's support covers each game's returns. Munchausen is one-step without Double
# DQN (the lunarlander preset's 3-step returns become one-step there).
HUBER = ["agent.loss=huber"]
VARIANTS: dict[str, dict[str, dict]] = {
    "cartpole": {
        "dqn": {"overrides": []},
        "c51": {"overrides": ["agent.distributional=c51", *HUBER, "agent.atoms=21", "agent.v_min=0",
                              "agent.v_max=55"]},
        "qr-dqn": {"preset": "cartpole-qrdqn", "overrides": []},
        "iqn": {"overrides": ["agent.distributional=iqn", *HUBER, "agent.iqn_taus=8", "agent.iqn_target_taus=8",
                              "agent.iqn_act_taus=8", "agent.lr=0.001"]},
        "noisy": {"preset": "cartpole-noisy", "overrides": []},
        "munchausen": {"preset": "cartpole-munchausen", "overrides": []},
        "rainbow": {"preset": "cartpole-rainbow", "overrides": []},
    },
    "lunarlander": {
        "dqn": {"overrides": []},
        "c51": {"overrides": ["agent.distributional=c51", "agent.atoms=51", "agent.v_min=-150", "agent.v_max=300"]},
        "qr-dqn": {"preset": "lunarlander-qrdqn", "overrides": []},
        "iqn": {"overrides": ["agent.distributional=iqn", "agent.iqn_taus=8", "agent.iqn_target_taus=8",
                              "agent.iqn_act_taus=8"]},
        "noisy": {"overrides": ["net.noisy=true", "explore.start=0", "explore.end=0"]},
        "munchausen": {"overrides": ["agent.munchausen=true", "agent.double=false", "agent.target=td",
                                     "agent.munchausen_tau=0.1"]},
        "rainbow": {"preset": "lunarlander-rainbow", "overrides": []},
    },
}
DATA = Path(__file__).parent / "data"
ALL = sorted({v for vs in VARIANTS.values() for v in vs}, key=list(VARIANTS["cartpole"]).index)


def one(preset: str, variant: str, seed: int, root: Path) -> dict:
    v = VARIANTS[preset][variant]
    source = str(v.get("preset", preset))
    out = root / f"{variant}-s{seed}"
    sets = [a for o in v["overrides"] for a in ("--set", o)]
    t0 = time.perf_counter()
    done = subprocess.run([*DQNLAB, "train", source, *sets, "--seed", str(seed), "--out", str(out), "-q"],
                          capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if done.returncode != 0:
        raise SystemExit(f"{variant} seed {seed}: dqnlab train exited {done.returncode}:\n{done.stderr[-2000:]}")
    s = json.loads((out / "summary.json").read_text())
    cfg = load_config(source, list(v["overrides"]), seed)
    return {"variant": variant, "seed": seed, "measured": time.strftime("%Y-%m-%d %H:%M"), "command_s": wall,
            "solved_at_step": s.get("solved_at_step"),
            "solved_at_train_s": s.get("solved_at_train_s"), "env_steps": s["env_steps"],
            "train_wall_s": s.get("train_wall_s") or 0.0, "final": s.get("final_eval_mean"),
            "budget": cfg.train.total_steps}


def _cell(values: list[float], fmt: str) -> str:
    s = summarize(values)
    mark = " (few)" if s["few"] else ""
    return f"{format(s['iqm'], fmt)} [{format(s['ci_low'], fmt)}, {format(s['ci_high'], fmt)}]{mark}"


def _load(path: Path) -> list[dict]:
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("preset", choices=["cartpole", "lunarlander"])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--variants", nargs="+", default=ALL, choices=ALL)
    ap.add_argument("--fresh", action="store_true", help="forget the runs kept from earlier calls")
    ap.add_argument("--no-run", action="store_true", help="only tabulate the runs kept (up to --seeds)")
    ap.add_argument("--note", default="", help="how the runs kept were made (how many at a time, what else ran)")
    args = ap.parse_args()
    store = DATA / f"beyond_dqn-{args.preset}.jsonl"
    if args.fresh and store.exists():
        store.unlink()
    kept = _load(store)
    have = {(r["variant"], r["seed"]) for r in kept}
    # seeds outermost: variants share the hour's machine speed
    jobs = [] if args.no_run else [(v, s) for s in range(args.seeds) for v in args.variants if (v, s) not in have]
    print(f"{len(have)} runs kept in {store}; {len(jobs)} to run", flush=True)
    lock = threading.Lock()

    def run_and_keep(job: tuple[str, int], tmp: Path) -> dict:
        load = os.getloadavg()[0]
        r = one(args.preset, job[0], job[1], tmp)
        r["load_before"] = round(load, 1)
        with lock:
            store.parent.mkdir(exist_ok=True)
            with store.open("a") as f:
                f.write(json.dumps(r) + "\n")
        print(f"{r['variant']:10s} seed {r['seed']}: solved at {r['solved_at_step']}, final {r['final']}, "
              f"{r['command_s']:.1f} s", flush=True)
        return r

    with tempfile.TemporaryDirectory() as tmp, ThreadPoolExecutor(args.workers) as pool:
        list(pool.map(lambda j: run_and_keep(j, Path(tmp)), jobs))
    rows = [r for r in _load(store) if r["variant"] in args.variants and r["seed"] < args.seeds]
    rows.sort(key=lambda r: (r["seed"], ALL.index(r["variant"])))
    dates = sorted({r["measured"][:10] for r in rows})
    loads = [r["load_before"] for r in rows if r.get("load_before") is not None]
    heading = f"## Beyond DQN on `{args.preset}`: each extension against the preset's DQN"
    lines = [heading, "",
             f"Measured {', '.join(dates)} on {platform.machine()}, Python {platform.python_version()}, "
             f"{os.cpu_count()} cores, load average before each run "
             f"{min(loads, default=0):.1f}-{max(loads, default=0):.1f} (per run in benchmarks/data/{store.name}); "
             f"`python benchmarks/beyond_dqn.py {args.preset} --seeds {args.seeds} --workers {args.workers}"
             f"{'' if args.variants == ALL else ' --variants ' + ' '.join(args.variants)}`. "
             "IQM over seeds with its 95% bootstrap interval in brackets. Steps and seconds are to the first "
             "greedy evaluation at the solved level; a run that never reached it counts at its whole budget "
             "(its env steps and training seconds), and the solved column says how many did."
             + (f" {args.note}" if args.note else ""), "",
             "| variant | what changes | solved | env steps to solved | training s to solved | final greedy mean | "
             "whole command s |", "|---|---|---|---|---|---|---|"]
    for variant in args.variants:
        rs = [r for r in rows if r["variant"] == variant]
        v = VARIANTS[args.preset][variant]
        what = ", ".join(f"`{o}`" for o in v["overrides"]) or (
            f"preset `{v['preset']}`" if "preset" in v else "the preset")
        steps = [r["solved_at_step"] if r["solved_at_step"] is not None else r["env_steps"] for r in rs]
        secs = [r["solved_at_train_s"] if r["solved_at_train_s"] is not None else r["train_wall_s"] for r in rs]
        finals = [r["final"] for r in rs if r["final"] is not None]
        solved = sum(r["solved_at_step"] is not None for r in rs)
        lines.append(f"| {variant} | {what} | {solved} of {len(rs)} | {_cell(steps, ',.0f')} | {_cell(secs, '.1f')} | "
                     f"{_cell(finals, '.1f') if finals else '-'} | {_cell([r['command_s'] for r in rs], '.1f')} |")
    lines += ["", "| variant | seed | solved at step | training s | final greedy mean | command s | load before |",
              "|---|---|---|---|---|---|---|"]
    for r in rows:
        t, final = r["solved_at_train_s"], r["final"]
        lines.append(f"| {r['variant']} | {r['seed']} | {r['solved_at_step'] if r['solved_at_step'] else '-'} | "
                     f"{'-' if t is None else f'{t:.1f}'} | {'-' if final is None else f'{final:.1f}'} | "
                     f"{r['command_s']:.1f} | {r.get('load_before', '-')} |")
    publish(heading, "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
