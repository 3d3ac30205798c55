description: dqnlab/QWOP-v0 on its state and distance reward - Double DQN, dueling head, 3-step returns; on the game's world (its start, fall rule and 50 m hurdle) seed 0 first finished 100 m after 150k env steps and ran it in 47.7 s on the game's clock by 1M (the human record 45.53 s; ~52 min here beside other work)
# Why these numbers (a tuning pass of 200k-step runs, seeds 0-1, measured on the old start; benchmarks/TUNING-qwop.md,
# RESULTS.md). Retrained unchanged on the game's world (its start, fall rule and 50 m hurdle): RESULTS.md, "QWOP
# tuned preset (`qwop`) on the game's world".
# - state observations (64 floats: every part's position, angle and velocity, and the last keys) and the distance
#   reward (metres per second forward, a small cost per action, +100 at 100 m, -20 for a fall): the return is
#   about 12.5 per metre, and with gamma 0.99 the discounted value is about speed / (1 - gamma), so the greedy
#   policy is pushed to run faster, not only farther.
# - the 9 key combinations that differ (num_actions 9): the 16 of study 001 hold 7 duplicates, and with them the
#   first finish came later (130k vs 100k steps) and the runner was slower at 200k.
# - frame skip 2 (an action holds 0.08 s): frame skip 4 finishes sooner in env steps (50k) but with a coarser,
#   slower gait (78 s at 200k against 69 s).
# - Double DQN, a dueling head on a 256-256 MLP, Huber loss, 3-step returns: n = 5 finished 100 m only once in
#   200k steps. Adam 5e-4 (1e-3 finished later), a target copied every 1,000 gradient steps, gamma 0.99 (0.995:
#   no faster).
# - a gradient step every 2 env steps (2 every 4, batch 128): as good per env step at 200k as one every 4, and
#   more training episodes finish, and faster; it halves the env steps per second (~630-700 here).
# - epsilon 1.0 -> 0.05 over 50,000 env steps on 4 copies; a 300k buffer.
# - the start is the same every episode (reset_noise 0, as in the game), so every greedy episode of an evaluation
#   is the same one: one episode per evaluation, every 10,000 env steps. evals.csv records its distance, whether
#   it finished and its race time (finish_game_time on the game's clock, the clock of the 45.53 s human record;
#   finish_time in physics seconds).
seed: 0
env:
  id: dqnlab/QWOP-v0
  num_envs: 4
  kwargs:
    obs_type: state
    reward_type: distance
    num_actions: 9
    frame_skip: 2
net:
  name: mlp
  hidden: [256, 256]
  head: dueling
agent:
  gamma: 0.99
  lr: 0.0005
  optimizer: adam
  loss: huber
  double: true
  target: nstep
  n_step: 3
  target_update: hard
  target_update_interval: 1000
  max_grad_norm: 10.0
replay:
  capacity: 300000
  batch_size: 128
explore:
  schedule: linear
  start: 1.0
  end: 0.05
  steps: 50000
train:
  total_steps: 1000000
  learning_starts: 5000
  train_freq: 4
  gradient_steps: 2
  eval_every: 10000
  eval_episodes: 1
  checkpoint_every_episodes: 200
  torch_threads: 1
