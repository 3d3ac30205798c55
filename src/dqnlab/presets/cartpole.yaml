description: CartPole-v1 tuned for speed and stability; stops once two greedy evaluations in a row reach 475
# Why these numbers (tuned over 16-28 seeds per variant; that tuning log is not kept in the repo). The preset over
# 10 seeds (benchmarks/cartpole_vs_sb3.py --seeds 10, benchmarks/RESULTS.md): 475 after a median of 14.5k env
# steps (11k-19k) and 2.4 s of training (1.8-3.2 s); all 10 end with a final evaluation >= 475.
# - 8 copies through CartPole's own NumPy vector env: one forward pass acts for all of them (same env steps
#   to solve as 4 copies, less time per step).
# - bursts of 32 gradient steps every 64 env steps on a target net copied once per burst (fitted-Q style, as the
#   rl-zoo's 128-every-256), but 4x more often: the value estimate moves sooner, so fewer env steps are needed.
#   Copying more often than that (every 16 steps) diverges at this learning rate.
# - gamma 0.98 instead of 0.99: with 0.99, 2 of 20 seeds diverged and never solved; with 0.98, 28 of 28 solved.
# - MSE loss and epsilon down to 0.01 over 5,000 steps: median env steps to 475 from 16.5k to 14k, 16 of 16
#   tuning seeds solved; how many then hold >= 475 over 50 fresh episodes varied between reruns (14-16 of 16).
# - a 64-64 network: on a CPU a gradient step costs a quarter of a 256-256 one, and CartPole needs no more.
# - the run stops when two evaluations in a row hold >= 475, so the policy it ends with is one that scored it.
seed: 0
env:
  id: CartPole-v1
  num_envs: 8
net:
  name: mlp
  hidden: [64, 64]
  activation: relu
agent:
  gamma: 0.98
  lr: 0.0023
  optimizer: adam
  loss: mse
  double: true
  target_update: hard
  target_update_interval: 32
  max_grad_norm: 10.0
replay:
  capacity: 100000
  batch_size: 64
explore:
  schedule: linear
  start: 1.0
  end: 0.01
  steps: 5000
train:
  total_steps: 100000
  learning_starts: 1000
  train_freq: 64
  gradient_steps: 32
  eval_every: 1000
  eval_episodes: 10
  stop_threshold: 475
  stop_after_evals: 2
  checkpoint_every_episodes: 100
