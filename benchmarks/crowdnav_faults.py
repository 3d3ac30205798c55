"""The three CrowdNav faults measured on dqnlab's own world code, before and after their fixes: how often a
pedestrian starts within 0.8 m of another agent's start or goal, how close pedestrians come to each other (the
median over episodes of the least centre distance between two pedestrians, radius 0.3 m each), and what a
collision 1 m from the goal returns beside a safe timeout.

    PYTHONPATH=src python benchmarks/crowdnav_faults.py [--episodes 300] [--seconds 25]

The pedestrians do not see the robot (the default), so they are simulated alone for ``--seconds`` from each
seed's start (seeds 0 .. episodes - 1).
"""

from __future__ import annotations

import argparse

import numpy as np
from gymnasium.utils import seeding

from dqnlab.envs.crowdnav import social_force
from dqnlab.envs.crowdnav.world import CrowdWorld, settings


def starts_near_goals(w: CrowdWorld, gap: float = 0.8) -> bool:
    """Whether a pedestrian's start is within ``gap`` of another agent's start or goal (the robot's included)."""
    starts = np.concatenate([w.robot[:1], w.ped[0]])
    goals = np.concatenate([w.goal[:1], w.ped_goal[0]])
    d_start = np.hypot(*(starts[1:, None] - starts[None]).transpose(2, 0, 1))
    d_goal = np.hypot(*(starts[1:, None] - goals[None]).transpose(2, 0, 1))
    for k in range(len(starts) - 1):
        d_start[k, k + 1] = d_goal[k, k + 1] = np.inf  # itself and its own goal
    return bool(min(d_start.min(), d_goal.min()) < gap)


def closest_pedestrians(w: CrowdWorld, seconds: float) -> float:
    """The least centre distance between two pedestrians over ``seconds`` of walking."""
    s = w.s
    p = s.num_pedestrians
    iu = np.triu_indices(p, 1)
    least = np.inf
    for _ in range(int(round(seconds / s.time_step_s))):
        social_force.integrate(w.ped, w.ped_vel, w.ped_goal, w.ped_v0, w.ped_walking, s.time_step_s, s.substeps)
        d = np.hypot(*(w.ped[0][:, None] - w.ped[0][None]).transpose(2, 0, 1))[iu]
        least = min(least, float(d.min()))
        off = w.ped_goal[0] - w.ped[0]
        w.ped_walking[0] &= np.hypot(off[:, 0], off[:, 1]) >= 0.3
    return least


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=300)
    ap.add_argument("--seconds", type=float, default=25.0)
    ap.add_argument("--num-pedestrians", type=int, default=5)
    args = ap.parse_args()
    s = settings(num_pedestrians=args.num_pedestrians)
    near, least = 0, []
    for seed in range(args.episodes):
        w = CrowdWorld(s, 1)
        w.reset_world(0, seeding.np_random(seed)[0])
        near += starts_near_goals(w)
        least.append(closest_pedestrians(w, args.seconds))
    least = np.array(least)
    print(f"{args.episodes} episodes, {args.num_pedestrians} pedestrians")
    print(f"  a pedestrian starts within 0.8 m of another start or goal: {near / args.episodes:.3f}")
    print(f"  least pedestrian centre distance: median {np.median(least):.3f} m, 10th percentile "
          f"{np.percentile(least, 10):.3f} m, below 0.6 m (overlap) in {np.mean(least < 0.6):.3f}")
    # the robot straight to its goal through the crowd (seeds 0 .. episodes - 1): how the episodes end
    env = CrowdWorld(s, 1)
    ends = {"success": 0, "collision": 0, "timeout": 0}
    returns = []
    for seed in range(args.episodes):
        rng = seeding.np_random(seed)[0]
        env.reset_world(0, rng)
        total = 0.0
        for _ in range(s.max_steps):
            r, term, trunc = env.step(np.array([s.num_angular // 2]), np.ones(1, bool), (rng,))
            total += float(r[0])
            if term[0] or trunc[0]:
                break
        returns.append(total)
        for k in ends:
            ends[k] += bool(getattr(env, k)[0])
    print("  straight to the goal: " + ", ".join(f"{k} {v / args.episodes:.3f}" for k, v in ends.items())
          + f", mean return {np.mean(returns):+.3f}")
    # a collision 1 m short of the goal against a safe timeout (the robot alone, the reward only)
    w = CrowdWorld(settings(num_pedestrians=1), 1)
    rng = seeding.np_random(0)[0]
    w.reset_world(0, rng)
    w.ped[0, 0], w.ped_goal[0, 0], w.ped_walking[0] = (0.0, 3.3), (0.0, 3.3), False  # stands 0.7 m before the goal
    total = 0.0
    for _ in range(100):
        r, term, trunc = w.step(np.array([10]), np.ones(1, bool), (rng,))
        total += float(r[0])
        if term[0] or trunc[0]:
            break
    print(f"  straight into a pedestrian just before the goal: return {total:+.3f}, collision {bool(w.collision[0])}, "
          f"{float(w.goal_distance[0]):.2f} m from the goal")
    w = CrowdWorld(settings(num_pedestrians=0), 1)
    w.reset_world(0, rng)
    total = 0.0
    for _ in range(100):
        r, term, trunc = w.step(np.array([0]), np.ones(1, bool), (rng,))  # circling on the spot until the clock ends
        total += float(r[0])
        if term[0] or trunc[0]:
            break
    print(f"  circling until the timeout: return {total:+.3f}, timeout {bool(w.timeout[0])}")


if __name__ == "__main__":
    main()
