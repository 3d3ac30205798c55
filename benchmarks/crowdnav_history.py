"""What the LIDAR history costs dqnlab/CrowdNav-v0's vector env: env steps per second (circle_crossing, 5
pedestrians, 100 beams, random actions, resets included) with one scan, with k scans each in the robot's frame of
its own time (``lidar_history_frame="robot_then"``), and with the earlier ones re-expressed in the current frame
(``"current"``). Best of 3 runs. ``--publish`` writes the table to benchmarks/RESULTS.md.

    .venv/bin/python benchmarks/crowdnav_history.py [--steps 20000] [--copies 16] [--publish] [--note "..."]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import dqnlab.envs  # noqa: F401 - registers dqnlab/CrowdNav-v0

sys.path.insert(0, str(Path(__file__).parent))
from _results import publish  # noqa: E402
from crowdnav_speed import vector_steps_per_second  # noqa: E402

SECTION = "## dqnlab/CrowdNav-v0: the cost of the LIDAR history"
CASES = [(1, "robot_then"), (3, "robot_then"), (3, "current"), (4, "robot_then"), (4, "current")]


def steps_per_second(history: int, frame: str, copies: int, steps: int, seed: int = 0) -> float:
    """5 pedestrians, the scan history ``history`` in ``frame``: crowdnav_speed's measure."""
    return vector_steps_per_second(5, copies, steps, seed, lidar_history=history, lidar_history_frame=frame)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000, help="env steps per run (each of 3)")
    parser.add_argument("--copies", type=int, default=16, help="worlds in the vector env (the crowdnav preset's)")
    parser.add_argument("--publish", action="store_true", help="write the table to benchmarks/RESULTS.md")
    parser.add_argument("--note", default="", help="a line about the machine (e.g. that it was shared)")
    args = parser.parse_args()
    rows = [(k, frame, steps_per_second(k, frame, args.copies, args.steps)) for k, frame in CASES]
    base = rows[0][2]
    lines = [SECTION, "", f"Measured {time.strftime('%Y-%m-%d')} on {platform.machine()} ({os.cpu_count()} CPUs), "
             f"circle_crossing, 5 pedestrians, 100 beams, {args.copies} copies, random actions, best of 3 runs of "
             f"{args.steps:,} env steps; `python benchmarks/crowdnav_history.py --steps {args.steps} --copies "
             f"{args.copies}`." + (f" {args.note}" if args.note else ""), "",
             "| lidar_history | lidar_history_frame | env steps/s | vs one scan |", "|---|---|---|---|"]
    lines += [f"| {k} | {frame} | {v:,.0f} | {v / base:.2f}x |" for k, frame, v in rows]
    text = "\n".join(lines) + "\n"
    publish(SECTION, text, write=args.publish)


if __name__ == "__main__":
    main()
