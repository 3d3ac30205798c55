description: the best final weights measured from the LIDAR on dqnlab/CrowdNav-v0 circle crossing at the constant 1 m/s (crowdnav-stop adds half speed and stop) - crowdnav-rainbow with a costlier collision (as much as the goal pays) and the proximity term from 0.5 m; seeds 0-2 at 300k - 0.88 success (0.82-0.88) and 0.10 collision (0.10-0.16) over 500 test episodes with the final weights (medians), crowdnav-rainbow's 0.84 / 0.15; trained and tested among ORCA pedestrians 0.89 / 0.10
# The levers tried for a LIDAR agent, each measured over 3 seeds at a 300k budget and 500 test episodes
# (benchmarks/crowdnav_agents.py, RESULTS.md "CrowdNav: DQN against its variants at one budget"; medians over the
# seeds, with the range); the two kept:
# - Rainbow's combination (crowdnav-rainbow: C51 on a noisy dueling head, prioritized replay, epsilon 0) against
#   crowdnav's DQN: success 0.836 against 0.632 with the final weights, collision 0.152 against 0.302;
# - the reward economics on it (variant rainbow-safety, this preset's values): collision_reward -1.0, as large as
#   the goal's +1 (the literature's -0.25), and the discomfort term from 0.5 m instead of 0.2 m
#   ((gap - 0.5) x 0.5 x dt: a pull away from a pedestrian before contact, at most 0.0625 a step):
#   success 0.878 (0.816-0.880), collision 0.100 (0.098-0.160), timeouts 0.022-0.024, 13.8-14.7 s to the goal,
#   against crowdnav-rainbow's 0.836 (0.770-0.874) / 0.152 (0.096-0.216), 12.6-14.6 s: seed by seed
#   0.098 / 0.100 / 0.160 collisions against 0.096 / 0.216 / 0.152, so the gain is seed 1's, inside the seeds'
#   spread; with the best-evaluated weights none (0.828 against 0.820). Short of the goal set for a LIDAR agent
#   (0.90 success, 0.06 collision, 13 s to the goal).
# The C51 support [-1.5, 2.5] still holds every return: a collision returns -1 less at most about 0.2 of
#   discomfort (its progress taken back), a success at most about 1.9. The stop (two 100-episode evaluations in a
#   row >= 1.45) is on these returns, so it asks for more success than crowdnav-rainbow's (a collision costs 1, not
#   0.25).
# Among ORCA pedestrians (variant tuned-orca, trained and tested there): 0.892 (0.890-0.906) / 0.100
#   (0.090-0.106), 12.3 s to the goal; the clairvoyant planner 0.944, cv-mpc 0.726 there.
# Tried and not kept: demonstrations from the clairvoyant planner (no gain: 0.676, 0.328-0.712), DQfD's margin on
# them (0.518, 0.500-0.798), the 3-scan current-frame history on DQN's MLP (best weights 0.762 against 0.682,
# final weights no better), and the same history on this preset (variant tuned-history: 0.828 (0.764-0.890)
# success, 0.122 (0.086-0.232) collision with the final weights at 300k; shorter paths, 12.6-13.1 s, but no fewer
# collisions over 3 seeds; trained on to 500k: 0.850 (0.828-0.876) / 0.112 (0.110-0.148), level with this preset);
# a longer memory, the last 8 scans (variant tuned-history8, 1.75 s): 0.660 (0.440-0.786) / 0.164 (0.128-0.320).
extends: crowdnav-rainbow
name: crowdnav-tuned
env:
  kwargs:  # env.kwargs replace the parent's whole: the crowdnav preset's, then the reward terms
    scenario: circle_crossing
    num_pedestrians: 5
    robot_visible: false
    reward_type: crowdnav
    slow_down: false
    angular_velocity_max_rad_s: 1.0
    lidar_range_m: 3.5
    collision_reward: -1.0
    discomfort_distance_m: 0.5
