description: Acrobot-v1 to a greedy mean >= -100 (seeds 0-2, 12k env steps and a median of 2.8 s of training); stops once three evaluations in a row hold >= -90
# Why these numbers (tuned on seeds 0-2: benchmarks/TUNING-classic.md). Against SB3's rl-zoo DQN
# (benchmarks/classic_vs_sb3.py --seeds 3, benchmarks/RESULTS.md), medians over seeds 0-2: -100 after 12k env steps
# and 2.8 s of training (2.77-2.81 s); SB3 after 24k env steps and 44.1 s.
# - n-step returns (n = 8): the reward is -1 until the tip swings up, so the signal is the episode's end; a
#   window of 8 carries it back 8 states per update. One-step targets took 44k steps to a first -100 and did
#   not hold it; n = 4 solved as fast but ended lower (-94 over 100 episodes).
# - 4 copies of the env, 8 gradient steps every 16 env steps on a 64-64 net (a 128-128 one was no better and
#   costs twice as much per step), target copied every 200 gradient steps (500 was slower to a first -100).
# - lr 2e-3: 1e-3 with twice the gradient steps was slower in seconds and no better at the end.
# - epsilon 1.0 -> 0.02 over 5,000 steps: random swinging finds the goal within an episode, so a short
#   schedule suffices; the low floor keeps the n-step returns close to the greedy policy's.
# - the stop asks for three evaluations in a row at >= -90 (past the solved level of -100): Acrobot's greedy
#   policy wobbles between evaluations, and a stop on two at -85 ran on to the budget on one seed of three.
seed: 0
env:
  id: Acrobot-v1
  num_envs: 4
net:
  name: mlp
  hidden: [64, 64]
  activation: relu
agent:
  gamma: 0.99
  lr: 0.002
  optimizer: adam
  loss: huber
  double: true
  target: nstep
  n_step: 8
  target_update: hard
  target_update_interval: 200
  max_grad_norm: 10.0
replay:
  capacity: 50000
  batch_size: 64
explore:
  schedule: linear
  start: 1.0
  end: 0.02
  steps: 5000
train:
  total_steps: 60000
  learning_starts: 1000
  train_freq: 16
  gradient_steps: 8
  eval_every: 2000
  eval_episodes: 10
  stop_threshold: -90
  stop_after_evals: 3
  checkpoint_every_episodes: 100
