"""What a run's start spends learning its environment: the spaces check and the action-mask probe, as a run made
them before (``check_env``, then ``masks.probe`` making and resetting a second copy) and as it makes them now
(``inspect_env`` asking the one copy it makes, ``masks.single_source``), side by side in one process, alternating.
Median of ``--repeats`` of each, per env. ``--publish`` writes the table to benchmarks/RESULTS.md.

    .venv/bin/python benchmarks/run_start.py [--repeats 20] [--publish]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from _results import publish  # noqa: E402

from dqnlab.config import load_config  # noqa: E402
from dqnlab.envs import check_env, inspect_env, make_vec_env  # noqa: E402
from dqnlab.envs.masks import probe, single_source  # noqa: E402

SECTION = "## A run's start: the environment checks, one copy against two"
PRESETS = ["cartpole", "lunarlander", "qwop", "crowdnav", "atari-pong"]


def _two(cfg, envs) -> float:
    t = time.perf_counter()
    check_env(cfg)
    probe(cfg, envs)
    return time.perf_counter() - t


def _one(cfg, envs) -> float:
    t = time.perf_counter()
    _, _, single = inspect_env(cfg, single_source)
    probe(cfg, envs, single)
    return time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=20)
    ap.add_argument("--publish", action="store_true")
    args = ap.parse_args()
    rows = []
    load = os.getloadavg()[0]
    for name in PRESETS:
        try:
            cfg = load_config(name).env
            envs = make_vec_env(cfg)
        except Exception as err:  # noqa: BLE001 - an extra that is not installed
            print(f"{name}: skipped ({type(err).__name__}: {err})")
            continue
        _two(cfg, envs), _one(cfg, envs)  # warm up
        two, one = [], []
        for _ in range(args.repeats):
            two.append(_two(cfg, envs))
            one.append(_one(cfg, envs))
        envs.close()
        a, b = statistics.median(two) * 1e3, statistics.median(one) * 1e3
        rows.append(f"| `{name}` | {cfg.id} | {a:.1f} | {b:.1f} | {a - b:.1f} |")
        print(rows[-1], flush=True)
    text = "\n".join([
        SECTION, "",
        f"Measured {time.strftime('%Y-%m-%d')} on {platform.machine()} ({os.cpu_count()} CPUs), load average "
        f"{load:.1f} before; `python benchmarks/run_start.py --repeats {args.repeats}`. Milliseconds, the median "
        "of the repeats, the two ways alternating in one process: before, `check_env` made one copy for the "
        "spaces and `masks.probe` made and reset a second to find the action masks; now `inspect_env` asks the "
        "copy it makes (`masks.single_source`). Envs whose vector env gives its own masks skip the second copy "
        "either way. What a user waits for at a run's start, once per run (and per population member).", "",
        "| preset | env | two copies (ms) | one copy (ms) | saved (ms) |", "|---|---|---|---|---|", *rows, ""])
    publish(SECTION, text, write=args.publish)


if __name__ == "__main__":
    main()
