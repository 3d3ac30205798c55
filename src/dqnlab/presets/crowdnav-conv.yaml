description: dqnlab/CrowdNav-v0 circle crossing from the LIDAR alone - the crowdnav preset with the last 3 scans re-expressed in the robot's current frame and a 1D convolution over the beams (lidar-conv1d); measured and not kept - seeds 0-2 at 300k, 0.028 success (0.004-0.094) over 500 test episodes with the final weights, most episodes timing out, where the same scans on crowdnav's MLP reach 0.640
# Measured (benchmarks/crowdnav_agents.py, variant conv; RESULTS.md "CrowdNav: DQN against its variants at one
# budget"): seeds 0-2 at 300k, 500 test episodes, final weights 0.028 (0.004-0.094) success, 0.390 (0.334-0.460)
# collision, 0.45-0.64 timeouts; the best weights came at 50k-75k (0.164-0.338 success), after which the greedy
# policy wandered. Long et al.'s whole network (--set net.name=lidar-conv1d-long, variant conv-long) took the same
# course over its first 128k-138k env steps. Kept as a preset, so the result can be reproduced and the lever
# tried on.
# The motion-aware input (Long et al. 2018 stack the last 3 scans into a 1D convolution):
# - lidar_history 3 with lidar_history_frame "current": the two earlier scans are moved into the robot's current
#   frame (each hit point to the world with the pose of its time, then into the current frame, the nearest point
#   per nearest beam), so a static wall reads the same in all three and what differs between them is the
#   pedestrians' own motion, not the robot's turn and advance. The 0.25 s step puts the oldest scan 0.5 s back.
# - net lidar-conv1d: the 3 scans as the channels of a 1D convolution over the 100 beams (32 kernel 5 stride 2,
#   32 kernel 3 stride 2, relu, circular padding: the scan goes all the way round), flattened (32 x 25), joined
#   with the 5 goal and velocity features, 256 relu, 21 outputs.
# - everything else is the crowdnav preset's (Double DQN, 3-step returns, Adam 5e-4, 16 copies, the same budget,
#   evaluations and stop rule), so a comparison with it changes the input and the network only.
# - cost: a gradient step of this network (autograd) takes about 9x the crowdnav MLP's closed-form step on one CPU
#   thread (37 vs 4.3 ms at batch 128, shared machine), so training runs at about 100-200 env steps/s here against
#   the MLP's 1,200-1,600; a GPU (train.device=cuda) or net.conv1d_layers=[[16,5,2],[16,3,2]] (half) cut it.
extends: crowdnav
name: crowdnav-conv
env:
  kwargs:  # env.kwargs replace the parent's whole: the crowdnav preset's, then the history
    scenario: circle_crossing
    num_pedestrians: 5
    robot_visible: false
    reward_type: crowdnav
    slow_down: false
    angular_velocity_max_rad_s: 1.0
    lidar_range_m: 3.5
    lidar_history: 3
    lidar_history_frame: current
net:
  name: lidar-conv1d
  conv1d_beams: 100
  conv1d_scans: 3
  conv1d_extra: 5
