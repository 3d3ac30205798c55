description: LunarLander-v3 to a greedy mean >= 200 (Gymnasium's solved level); stops once two evaluations in a row hold it
# Why these numbers (a first tuning pass, seeds 0-2; benchmarks/TUNING-classic.md). Needs Box2D and pygame
# (gymnasium[box2d]). Over 5 seeds (benchmarks/presets_over_seeds.py lunarlander --seeds 5, in
# benchmarks/RESULTS.md) the first evaluation >= 200 came after a median of 75k env steps (60k-105k); 4 of 5
# stopped on two in a row (80k-285k env steps); seed 2 never held 200 twice within 300k (final 202.6).
# - 8 copies of the env act in one forward pass; Box2D stepping is a large part of the time, the learner the rest.
# - a 128-128 network and lr 1e-3: the 8-dimensional state and the shaped reward need more than CartPole's 64-64,
#   and at 4 gradient steps every 8 env steps a gradient step is still under half a millisecond.
# - n-step returns (n = 3) carry the landing bonus (+100) and the crash penalty back faster than one-step targets,
#   without the bias longer windows take from an exploring policy.
# - epsilon 1.0 -> 0.02 over 20,000 env steps: the lander learns to hover first (returns near 0 from ~25k to ~95k
#   steps), then to land; a low floor keeps the hover from being broken by random thrusts.
# - target copied every 250 gradient steps (rl-zoo's value), a 100k buffer, batch 128, gamma 0.99.
# - evaluations of 10 episodes every 5,000 steps; the run stops when two in a row hold >= 200.
seed: 0
env:
  id: LunarLander-v3
  num_envs: 8
net:
  name: mlp
  hidden: [128, 128]
  activation: relu
agent:
  gamma: 0.99
  lr: 0.001
  optimizer: adam
  loss: huber
  double: true
  target: nstep
  n_step: 3
  target_update: hard
  target_update_interval: 250
  max_grad_norm: 10.0
replay:
  capacity: 100000
  batch_size: 128
explore:
  schedule: linear
  start: 1.0
  end: 0.02
  steps: 20000
train:
  total_steps: 300000
  learning_starts: 2000
  train_freq: 8
  gradient_steps: 4
  eval_every: 5000
  eval_episodes: 10
  stop_threshold: 200
  stop_after_evals: 2
  checkpoint_every_episodes: 100
