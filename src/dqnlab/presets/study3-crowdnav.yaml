description: study 003 on dqnlab/CrowdNav-v0 - the room, the 100 LIDAR ranges alone as input, 21 angular velocities in [-0.3, 0.3] at 1 m/s, the (0.3 - w) x 15 reward, a 300-300 network with L2, gamma 0.99, lr 2.5e-4, epsilon x0.995 per episode, up to 1,000 episodes or 60k steps
# Study 003 ("Path Planning Amidst Moving Obstacles"), as it gives it: the room with moving pedestrians (the env's room:
# 10 m square, 3 boxes, 10 pedestrians by the social force), a LIDAR of 100 beams whose ranges are the whole input
# (observation: ranges; 003: "the input to the neural network will be 100 nodes"), a constant linear speed of 1 m/s
# (003: "the linear velocity of the turtlebot is set to 1"; the room's own default is 0.2 m/s, at which 1,000
# training episodes never reached the goal: benchmarks/RESULTS.md) and 21 angular velocities evenly over
# [-0.3, 0.3] rad/s, the reward (max_angular_velocity - w) x 15 per step with max 0.3, as 003 writes it (no
# absolute value: turning one way, w = -0.3, pays 9 a step, straight 4.5, the other way 0), -200 on a collision,
# +500 at the goal (reward_type study3), a [300, 300] relu network with weight regularisers (net study3-lidar:
# L2 1e-4), gamma 0.99, lr 0.00025, epsilon 1.0 times 0.995 after every episode, one gradient step per env step on
# a uniformly sampled minibatch (its Algorithm 1), plain DQN (003: "a single DQN model", no Double).
# 003 says the step equation "only applies while the steps are being taken" and the collision's reward "is set to
# -200": so reward_type study3 pays -200 and +500 alone on the collision and goal steps (not added to that step's
# (0.3 - w) x 15).
# 003 reports its curve over the first ~140 episodes and that "the curve looks essentially the same onward"; it
# gives no total. dqnlab's: 1,000 episodes (epsilon reaches its floor at episode ~600) or 60k env steps, whichever
# comes first.
# Where 003 is silent, dqnlab's choices: Adam (003 names no optimizer), MSE, a 100k replay with batch 64, learning
# from step 1,000, a target copied every 1,000 gradient steps, an epsilon floor of 0.05, no evaluations during
# training (003 had none; `dqnlab eval RUN --episodes 500` afterwards). Records per episode the most common action
# (top_action: 0 = -0.3 rad/s ... 10 = straight ... 20 = +0.3 rad/s), its share (variability), and success /
# collision / timeout (see dqnlab report).
seed: 0
env:
  id: dqnlab/CrowdNav-v0
  num_envs: 1
  kwargs:
    scenario: room
    reward_type: study3
    num_beams: 100
    num_angular: 21
    angular_velocity_max_rad_s: 0.3
    robot_speed_m_s: 1.0
    observation: ranges
net:
  name: study3-lidar
agent:
  gamma: 0.99
  lr: 0.00025
  optimizer: adam
  loss: mse
  double: false
  target_update: hard
  target_update_interval: 1000
  max_grad_norm: 10.0
replay:
  capacity: 100000
  batch_size: 64
explore:
  schedule: per_episode
  start: 1.0
  end: 0.05
  decay: 0.995
train:
  total_steps: 60000
  learning_starts: 1000
  train_freq: 1
  gradient_steps: 1
  max_episodes: 1000
  eval_every: 0
  eval_episodes: 10
  checkpoint_every_episodes: 100
  torch_threads: 1
