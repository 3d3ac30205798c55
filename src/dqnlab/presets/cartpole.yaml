description: CartPole-v1, tuned for speed and stability; stops once greedy evaluation holds 500
seed: 0
env:
  id: CartPole-v1
  num_envs: 4
net:
  name: mlp
  hidden: [64, 64]
  activation: relu
agent:
  gamma: 0.99
  lr: 0.0023
  optimizer: adam
  loss: huber
  double: true
  target_update: hard
  target_update_interval: 100
  max_grad_norm: 10.0
replay:
  capacity: 50000
  batch_size: 64
explore:
  schedule: linear
  start: 1.0
  end: 0.04
  steps: 8000
train:
  total_steps: 50000
  learning_starts: 1000
  train_freq: 4
  gradient_steps: 1
  eval_every: 1000
  eval_episodes: 10
  stop_threshold: 475
  stop_after_evals: 1
  checkpoint_every_episodes: 100
