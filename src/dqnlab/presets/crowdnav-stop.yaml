description: crowdnav-tuned with half-speed and stop actions and a small time cost, outside the constant-speed kinematics of the other crowdnav presets - the lowest median collision rate measured from the LIDAR on dqnlab/CrowdNav-v0 circle crossing; seeds 0-2 at 300k - 0.872 success (0.864-0.892) and 0.082 collision (0.074-0.108) over 500 test episodes with the final weights (medians), 14.6-16.0 s to the goal, crowdnav-tuned's 0.878 / 0.100
# Variant tuned-slow of benchmarks/crowdnav_agents.py (RESULTS.md "CrowdNav: DQN against its variants at one
# budget"): crowdnav-tuned with slow_down (each of the 21 turn rates at full speed, half speed and stop: 63
# actions) and step_cost 0.0025 (0.01 a second, 0.13 over a 13 s path), so that standing still is not free. Seed by
# seed its collisions were 0.108 / 0.074 / 0.082 against crowdnav-tuned's 0.098 / 0.100 / 0.160; it stood still in
# 6-13% of its test steps and went at half speed in 3-10%; its paths took longer (14.6-16.0 s against 13.8-14.7 s).
# Short of the goal set for a LIDAR agent with a stop action (0.93 success, 0.04 collision). Its C51 head has 3x
# the outputs (63 x 51), which makes its training about 1.9x slower per env step on one CPU thread.
# Trained on to 400k (variant tuned-slow-400k): one seed 0.924 success / 0.044 collision, the other two 0.858 and
# 0.836 / 0.102; median 0.858, no gain over 300k across the seeds.
extends: crowdnav-tuned
name: crowdnav-stop
env:
  kwargs:  # env.kwargs replace the parent's whole: crowdnav-tuned's, then the speeds and the time cost
    scenario: circle_crossing
    num_pedestrians: 5
    robot_visible: false
    reward_type: crowdnav
    slow_down: true
    angular_velocity_max_rad_s: 1.0
    lidar_range_m: 3.5
    collision_reward: -1.0
    discomfort_distance_m: 0.5
    step_cost: 0.0025
