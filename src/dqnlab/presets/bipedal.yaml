description: BipedalWalker-v3 (study 001's wish for bipedal walking) with its 4 motor torques discretized to 3 levels each (81 actions); a starting point, not tuned (after 200k env steps its greedy mean was -28.5)
# BipedalWalker's action is 4 torques in [-1, 1]; env.discretize = 3 gives every combination of -1, 0, +1
# (81 actions). Settings are dqnlab's defaults for a harder control task (a 256-256 MLP, Double DQN, Huber,
# 3-step returns, bursts of gradient steps on 4 copies); measured once for 200k of its 1M env steps (RESULTS.md:
# greedy mean -28.5 at 200k, up from -103, the first training episodes walking forward), so treat them as a
# starting point. Gymnasium calls BipedalWalker solved at 300.
seed: 0
env:
  id: BipedalWalker-v3
  num_envs: 4
  discretize: 3
net:
  name: mlp
  hidden: [256, 256]
agent:
  gamma: 0.99
  lr: 0.0005
  loss: huber
  double: true
  target: nstep
  n_step: 3
  target_update: hard
  target_update_interval: 1000
replay:
  capacity: 300000
  batch_size: 128
explore:
  schedule: linear
  start: 1.0
  end: 0.05
  steps: 100000
train:
  total_steps: 1000000
  learning_starts: 10000
  train_freq: 8
  gradient_steps: 4
  eval_every: 20000
  eval_episodes: 5
  stop_threshold: 300
  stop_after_evals: 2
  checkpoint_every_episodes: 50
