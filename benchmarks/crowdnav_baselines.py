"""The CrowdNav reference planners (``dqnlab.envs.crowdnav.planners``: clairvoyant, cv-mpc, straight, stand) over
the test episodes ``dqnlab eval`` plays for a run of seed 0, for each scenario, pedestrian model and robot: the
preset's unicycle (21 turn rates at a constant 1 m/s; 0.2 m/s in the room) and CrowdNav's holonomic robot (81
actions: 5 speeds x 16 directions and a stop): success, collision and timeout rates, time to goal, and the
planner's cost per episode. Prints the table and writes it to benchmarks/RESULTS.md.

    .venv/bin/python benchmarks/crowdnav_baselines.py [--episodes 500] [--planners clairvoyant cv-mpc]
        [--cases circle_crossing/social_force square_crossing/orca] [--kinematics unicycle]
        [--note "shared machine"]
"""

from __future__ import annotations

import argparse
import itertools
import os
import platform
import sys
import time
from pathlib import Path

from dqnlab.envs.crowdnav import planners

sys.path.insert(0, str(Path(__file__).parent))
from _results import publish  # noqa: E402

SECTION = "## CrowdNav: reference planners"
# (scenario, pedestrian model): ORCA pedestrians avoid agents only, so the room (walls, boxes) is social force only.
# The room is not run by default: 400 steps an episode with walls cost the searching planners about 7 s an episode,
# and at its 0.2 m/s no planner gets far (20 episodes: 0.05 success for the clairvoyant, pedestrians who do not
# see the robot walk into it)
CASES = ("circle_crossing/social_force", "circle_crossing/orca", "square_crossing/social_force",
         "square_crossing/orca")
OTHER_CASES = ("room/social_force",)


def fmt(value: float | None, spec: str) -> str:
    return "-" if value is None else format(value, spec)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=500)
    ap.add_argument("--planners", nargs="+", default=list(planners.PLANNERS), choices=planners.PLANNERS)
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=CASES + OTHER_CASES)
    ap.add_argument("--kinematics", nargs="+", default=["unicycle", "holonomic"], choices=["unicycle", "holonomic"])
    ap.add_argument("--batch", type=int, default=100, help="worlds stepped together")
    ap.add_argument("--note", default="")
    args = ap.parse_args()
    rows = []
    for kin, case, name in itertools.product(args.kinematics, args.cases, args.planners):
        scenario, model = case.split("/")
        t0 = time.perf_counter()
        r = planners.evaluate(name, episodes=args.episodes, batch=args.batch, scenario=scenario,
                              pedestrian_model=model, kinematics=kin)
        ms = (time.perf_counter() - t0) / args.episodes * 1e3
        rows.append(f"| {kin} | {scenario} | {model} | {name} | {r['success_rate']:.3f} | "
                    f"{r['collision_rate']:.3f} | {r['timeout_rate']:.3f} | {fmt(r['mean_time_to_goal_s'], '.2f')} | "
                    f"{fmt(r['discomfort_frequency'], '.3f')} | {ms:.0f} |")
        print(rows[-1], flush=True)
    host = f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}"
    text = "\n".join([
        SECTION,
        "",
        f"`benchmarks/crowdnav_baselines.py --episodes {args.episodes}`: scripted planners on the world's true "
        f"state over the {args.episodes} test episodes `dqnlab eval` plays for a run of seed 0 (seeds from "
        f"{planners.TEST_SEED}), 5 pedestrians who do not see the robot; the preset's unicycle (21 turn rates "
        "at a constant 1 m/s, no stop) and CrowdNav's holonomic robot (5 speeds up to 1 m/s x 16 directions, "
        "and a stop). `clairvoyant` knows their true future (the ceiling); `cv-mpc` their true positions and "
        "velocities, predicted at constant velocity (0.1 m margin, 3 s horizon, a cost for passing within 1 m); "
        "`straight` heads for the goal; `stand` stops (holonomic) or circles at its tightest turn (the unicycle, "
        "which has no stop). Rates over the episodes; time to goal over the successes; ms per episode is the "
        "planner's and the world's cost together, one process "
        f"({host}{'; ' + args.note if args.note else ''}).",
        "",
        "| robot | scenario | pedestrians | planner | success | collision | timeout | time to goal (s) | "
        "discomfort | ms / episode |",
        "|---|---|---|---|---|---|---|---|---|---|",
        *rows,
    ])
    publish(SECTION, text)


if __name__ == "__main__":
    main()
