"""What the CrowdNav reference planners reach when they see only as far as a LIDAR: ``clairvoyant`` and ``cv-mpc``
(``dqnlab.envs.crowdnav.planners``) with ``sensing_range_m`` (a pedestrian farther than that, body to the robot's
centre, is left out of the step's search) against the same planners seeing everyone, over the test episodes
``dqnlab eval`` plays for a run of seed 0, on the preset's task (circle crossing, 5 social-force pedestrians who
do not see the robot, 21 turn rates at a constant 1 m/s). The LIDAR presets' range is 3.5 m.

    .venv/bin/python benchmarks/crowdnav_sensing.py [--episodes 500] [--ranges none 6 5 3.5] [--publish]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

from dqnlab.envs.crowdnav import planners

sys.path.insert(0, str(Path(__file__).parent))
from _results import publish  # noqa: E402

SECTION = "## CrowdNav: the reference planners with a sensing range"


def _range(text: str) -> float | None:
    return None if text.lower() == "none" else float(text)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--episodes", type=int, default=500)
    ap.add_argument("--ranges", nargs="+", type=_range, default=[None, 6.0, 5.0, 3.5],
                    help="sensing ranges in metres; none: everyone")
    ap.add_argument("--planners", nargs="+", default=["clairvoyant", "cv-mpc"], choices=["clairvoyant", "cv-mpc"])
    ap.add_argument("--publish", action="store_true")
    ap.add_argument("--note", default="")
    args = ap.parse_args()
    rows = []
    for name in args.planners:
        for rng in args.ranges:
            t0 = time.perf_counter()
            r = planners.evaluate(name, episodes=args.episodes, planner_options={"sensing_range_m": rng})
            s = time.perf_counter() - t0
            ttg = r["mean_time_to_goal_s"]
            rows.append(f"| {name} | {'everyone' if rng is None else f'{rng:g} m'} | {r['success_rate']:.3f} | "
                        f"{r['collision_rate']:.3f} | {r['timeout_rate']:.3f} | "
                        f"{'-' if ttg is None else f'{ttg:.2f}'} | {s:.0f} |")
            print(rows[-1], flush=True)
    ranges = " ".join("none" if r is None else f"{r:g}" for r in args.ranges)
    text = "\n".join([
        SECTION, "",
        f"Measured {time.strftime('%Y-%m-%d')} on {platform.machine()} ({os.cpu_count()} CPUs); `python "
        f"benchmarks/crowdnav_sensing.py --episodes {args.episodes} --ranges {ranges} --publish`: the searching "
        f"planners over the {args.episodes} test episodes of seed 0 (seeds from {planners.TEST_SEED}), on the "
        "preset's task, each seeing everyone or only the pedestrians whose bodies are within the range of the "
        "robot (no occlusion: one body behind another is still seen); the LIDAR presets' range is 3.5 m. "
        "Seconds: the whole evaluation's, on a shared machine." + (f" {args.note}" if args.note else ""), "",
        "| planner | sees | success | collision | timeout | time to goal (s) | seconds |",
        "|---|---|---|---|---|---|---|", *rows, ""])
    publish(SECTION, text, write=args.publish)


if __name__ == "__main__":
    main()
