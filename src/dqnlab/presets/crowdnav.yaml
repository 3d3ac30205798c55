description: dqnlab/CrowdNav-v0 circle crossing, 5 pedestrians who do not see the robot, the crowdnav reward, from the LIDAR alone - 21 turn rates at 1 m/s, Double DQN with 3-step returns, 16 vector copies; stops once two 100-episode evaluations hold a return >= 1.45 (seeds 0-2 on the fixed world, 600k env steps, 500 test episodes - 0.73-0.77 success with the best weights)
# Why these numbers (a first tuning pass on seed 0, six short runs and two full ones: benchmarks/TUNING-crowdnav.md).
# Result on the world with its faults fixed (benchmarks/RESULTS.md, "CrowdNav: the crowdnav preset on the fixed
# world"): seeds 0-2, 600k env steps, 500 test episodes: success 0.41-0.73 with the final weights, 0.73-0.77 with
# the best (collision 0.14-0.20). Before the fix (pedestrians passing through each other, a collision keeping its
# progress reward), seed 0 gave: 0.816 success, 0.160 collision, 0.024 timeout, 14.5 s to the goal with the
# weights it ends with; 0.854 / 0.102 / 0.044, 15.6 s with `dqnlab eval RUN --best`. Short of the goal set for it
# (0.95 / 0.03 / 12 s): one LIDAR scan shows where pedestrians are, not where they go, and they do not give way.
# The task: the literature's circle-crossing benchmark, the robot at 1 m/s from (0, -4) to (0, 4), 25 s limit.
# - 21 angular velocities in [-1, 1] rad/s at the full 1 m/s, no slow_down: with the 63 speed x turn actions the
#   robot learned to stop (30-47% of its greedy steps at speed 0) and up to 78% of test episodes timed out
#   (t1-t3); at a constant speed it must steer round the crowd and timeouts fell to 0-9% with success 0.76-0.84
#   over 100 episodes (t4). A 2 rad/s range with a 5 m LIDAR did not help (t3). The LIDAR stays at the default 3.5 m.
# - 16 copies of the NumPy vector env (vectorization auto: its vector entry point) and a round of 4 gradient steps
#   every 16 env steps: the learner, not the env, is the cost (~1,200-1,600 env steps/s on the shared machine);
#   at 1 gradient step per 8 env steps and 100k steps (t1) the last weights mostly timed out.
# - an MLP 256-256 on the 105 inputs, Double DQN, 3-step returns (carry the goal's +1 and the collision's -0.25
#   back faster), gamma 0.99: gamma 0.95 made shorter paths (12.2 s to the goal) but raised collisions to 0.28-0.44
#   (t5).
# - Adam 5e-4, Huber, batch 128, a 200k replay, target copied every 500 gradient steps; lr 2.5e-4 with a copy every
#   2,000 steadied the evaluations a little but was no better on test episodes (t6).
# - epsilon 1.0 -> 0.02 over 150k env steps (a quarter of the 600k budget), learning from step 2,000.
# - the policy swings from one evaluation to the next (returns 0.4-1.56 after 300k steps), so evaluations of 100
#   episodes every 25k steps keep the best weights (`dqnlab eval RUN --best`) and stop the run once two in a row
#   hold a return >= 1.45 (a success is worth ~1.8: the +1 and 0.8 of progress reward; ~0.8 success). Without the
#   stop the same run went on to 600k steps and ended on weights with 0.57 success (full-a in the tuning log).
seed: 0
env:
  id: dqnlab/CrowdNav-v0
  num_envs: 16
  kwargs:
    scenario: circle_crossing
    num_pedestrians: 5
    robot_visible: false
    reward_type: crowdnav
    slow_down: false
    angular_velocity_max_rad_s: 1.0
    lidar_range_m: 3.5
net:
  name: mlp
  hidden: [256, 256]
  activation: relu
agent:
  gamma: 0.99
  lr: 0.0005
  optimizer: adam
  loss: huber
  double: true
  target: nstep
  n_step: 3
  target_update: hard
  target_update_interval: 500
  max_grad_norm: 10.0
replay:
  capacity: 200000
  batch_size: 128
explore:
  schedule: linear
  start: 1.0
  end: 0.02
  steps: 150000
train:
  total_steps: 600000
  learning_starts: 2000
  train_freq: 16
  gradient_steps: 4
  eval_every: 25000
  eval_episodes: 100
  stop_threshold: 1.45
  stop_after_evals: 2
  checkpoint_every_episodes: 2000  # besides the one at the end
  torch_threads: 1
