"""Where a CrowdNav agent's collisions come from: each collision of a trained run over the test episodes that
``dqnlab eval RUN --episodes N`` plays (the same seeds, the same greedy policy), by where the pedestrian it hit was
(ahead, beside, behind the robot's heading), who closed the gap (the robot's own speed toward the pedestrian
against the pedestrian's toward the robot), whether the robot was already turning at its limit, and when.

    .venv/bin/python benchmarks/crowdnav_collisions.py RUN [RUN ...] [--episodes 500] [--best] [--publish]

What it tells: a collision from behind or from the side by a pedestrian who closed the gap is one a robot at a
constant 1 m/s can only escape by an early turn; one ahead while the robot turned at its limit came too late for
its turning circle; one ahead at a small turn rate is a decision the agent could have made otherwise.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from _results import publish  # noqa: E402

from dqnlab.training.evaluate import evaluate_run  # noqa: E402

SECTION = "## CrowdNav: where the agents' collisions come from"
KINDS = ("ahead", "beside", "behind")


def collisions(run: Path, episodes: int, best: bool) -> dict:
    """The run's test episodes as `dqnlab eval` plays them (``evaluate_run``), with each collision's geometry read
    from the world at contact, after the step that ended the episode and before the next resets it."""
    found: list[dict] = []

    def at_contact(envs, index, stepped) -> None:
        world = envs.unwrapped.world
        for i in np.flatnonzero(stepped & world.collision & (index < episodes)):
            found.append(_geometry(world, int(i)))

    result = evaluate_run(run, episodes=episodes, best=best, after_step=at_contact)
    if len(found) != int(np.sum(result.infos["collision"])):  # the same episodes as the evaluation's, or a fault
        raise RuntimeError(f"{run}: {len(found)} collisions seen at contact, the evaluation counts "
                           f"{int(np.sum(result.infos['collision']))}")
    return {"run": str(run), "weights": "best" if best else "final", "step": result.step, "episodes": episodes,
            "eval_collision_rate": float(np.mean(result.infos["collision"])), "collisions": found}


def _geometry(world, i: int) -> dict:
    d = world.ped[i] - world.robot[i]
    k = int(np.argmin(np.hypot(d[:, 0], d[:, 1])))
    dist = float(np.hypot(*d[k]))
    u = d[k] / max(dist, 1e-9)
    h = world.heading[i]
    v_robot = world.lin_vel[i] * np.array([np.cos(h), np.sin(h)])
    bearing = float(np.degrees(np.remainder(np.arctan2(u[1], u[0]) - h + np.pi, 2 * np.pi) - np.pi))
    return {"bearing_deg": bearing, "robot_closing": float(v_robot @ u),
            "ped_closing": float(-(world.ped_vel[i, k] @ u)),
            "at_turn_limit": bool(abs(world.ang_vel[i]) >= world.s.angular_velocity_max_rad_s - 1e-6),
            "t_s": float(world.steps[i] * world.s.time_step_s)}


def _kind(bearing: float) -> str:
    b = abs(bearing)
    return "ahead" if b <= 45 else "beside" if b <= 135 else "behind"


def line(name: str, data: dict) -> str:
    cs, n = data["collisions"], data["episodes"]
    kinds = [_kind(c["bearing_deg"]) for c in cs]
    by_ped = sum(c["ped_closing"] > c["robot_closing"] for c in cs)
    limit = sum(c["at_turn_limit"] for c in cs)
    ahead_free = sum(k == "ahead" and not c["at_turn_limit"] for k, c in zip(kinds, cs, strict=True))
    early = sum(c["t_s"] < 3.0 for c in cs)
    share = (lambda x: f"{x / len(cs):.2f}") if cs else (lambda x: "-")
    return (f"| {name} | {data['weights']} ({data['step']:,}) | {len(cs) / n:.3f} | "
            + " | ".join(share(kinds.count(k)) for k in KINDS)
            + f" | {share(by_ped)} | {share(limit)} | {share(ahead_free)} | {share(early)} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+", type=Path, help="run folders (e.g. runs/crowdnav-agents/rainbow/seed_0)")
    ap.add_argument("--episodes", type=int, default=500)
    ap.add_argument("--best", action="store_true", help="the best-evaluated weights, not the final ones")
    ap.add_argument("--publish", action="store_true")
    ap.add_argument("--note", default="", help="for the section's first paragraph")
    args = ap.parse_args()
    lines = []
    for run in args.runs:
        kept = run / f"collisions-{'best' if args.best else 'final'}.json"
        data = json.loads(kept.read_text()) if kept.exists() else None
        if data is None or data["episodes"] != args.episodes:
            data = collisions(run, args.episodes, args.best)
            kept.write_text(json.dumps(data) + "\n")
        name = f"{run.parent.name} seed {run.name.split('_')[-1]}" if run.name.startswith("seed_") else run.name
        lines.append(line(name, data))
        print(lines[-1], flush=True)
    text = "\n".join([
        SECTION, "",
        f"Measured {time.strftime('%Y-%m-%d')}; `python benchmarks/crowdnav_collisions.py "
        f"{' '.join(map(str, args.runs))} --episodes {args.episodes}{' --best' if args.best else ''}`: "
        "every collision of each run over the test episodes "
        "`dqnlab eval` plays for it, at contact: where the pedestrian hit was against the robot's heading "
        "(ahead within 45 degrees, behind within 45 degrees of the back, beside between), the share where the "
        "pedestrian's speed toward the robot exceeded the robot's toward the pedestrian (closed by the "
        "pedestrian), the share where the robot was turning at its limit, the share ahead while it was not (a "
        "turn it could still have made), and the share in an episode's first 3 s." + (f" {args.note}" if args.note
                                                                                       else ""), "",
        "| run | weights (step) | collision rate | ahead | beside | behind | closed by the pedestrian | at the "
        "turn limit | ahead, not at the limit | in the first 3 s |",
        "|---|---|---|---|---|---|---|---|---|---|", *lines, ""])
    publish(SECTION, text, write=args.publish)


if __name__ == "__main__":
    main()
