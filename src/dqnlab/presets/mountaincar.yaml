description: MountainCar-v0 (plain -1 reward) to a greedy mean >= -110 (seeds 0-2, median 24k env steps and 10 s of training); stops once two evaluations in a row hold it
# Why these numbers (tuned on seeds 0-2: benchmarks/TUNING-classic.md). Against SB3's rl-zoo DQN
# (benchmarks/classic_vs_sb3.py --seeds 3, benchmarks/RESULTS.md), medians over seeds 0-2: -110 after 24k env steps
# (16k-26k) and 10.0 s of training (6.5-11.0 s); SB3 after 94k env steps and 91.3 s.
# - n-step returns (n = 16) are what makes it fast: MountainCar's only signal is the episode ending at the flag,
#   and a 16-step window carries it back 16 states per update. With one-step targets (the rl-zoo recipe on a
#   64-64 net) no training episode reached the flag in 120k steps; n = 8 solved but one seed took 62k steps;
#   n = 32 finds the flag within 4k steps but its returns are too biased by the early policy to get below -120.
# - epsilon 1.0 -> 0.0 over only 4,000 steps: exploration here comes from the greedy policy of a changing Q-net,
#   whose actions are correlated along a trajectory and so build up momentum; per-step random actions do not.
# - one environment copy: with 4 or 8 copies the policy changes 4-8x more within each episode and the flag was
#   found later or not at all (same gradient steps per env step).
# - a 128-128 network: 64-64 solves as fast but its greedy policy wobbles between -100 and -130 from one
#   evaluation to the next; 128-128 ended at -104..-106 over 100 fresh episodes on all three seeds.
# - lr 4e-3 (rl-zoo's): 2e-3 solved only one seed of three in 60k steps. gamma 0.99: a horizon longer than the
#   ~100 steps a good episode lasts. Batch 64 instead of rl-zoo's 128: as good, cheaper per gradient step.
# - 8 gradient steps every 16 env steps and a target copied every 300 gradient steps (rl-zoo's 600 env steps);
#   a 10k buffer (rl-zoo's) keeps the data close to the current policy, as the n-step returns need.
# - stop once two evaluations in a row hold >= -110, so the run ends with a policy that scored it.
seed: 0
env:
  id: MountainCar-v0
  num_envs: 1
net:
  name: mlp
  hidden: [128, 128]
  activation: relu
agent:
  gamma: 0.99
  lr: 0.004
  optimizer: adam
  loss: huber
  double: true
  target: nstep
  n_step: 16
  target_update: hard
  target_update_interval: 300
  max_grad_norm: 10.0
replay:
  capacity: 10000
  batch_size: 64
explore:
  schedule: linear
  start: 1.0
  end: 0.0
  steps: 4000
train:
  total_steps: 100000
  learning_starts: 1000
  train_freq: 16
  gradient_steps: 8
  eval_every: 2000
  eval_episodes: 10
  stop_threshold: -110
  stop_after_evals: 2
  checkpoint_every_episodes: 100
