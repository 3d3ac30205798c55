description: Breakout through ale-py (ALE/Breakout-v5 without its frame skip), the Nature CNN with Double DQN and the Huber loss, 10M env steps, a lost life learned as terminal; made for a GPU (train.device auto)
# The DQN papers' Atari protocol. Preprocessing (env.atari, Gymnasium's AtariPreprocessing and FrameStackObservation):
# up to 30 no-op actions at each reset, each action repeated for 4 emulator frames with the last two max-pooled,
# 84x84 grey, 4 frames stacked, rewards clipped to their sign for learning (the logged return is the game's score),
# a lost life learned as a terminal (the game and its logged return go on to the real game over), and no sticky
# actions (repeat_action_probability 0, the Nature setting; Machado et al. 2018 recommend env.atari.sticky_actions=0.25 for evaluation that resists memorisation).
# Network: the Nature CNN (Mnih et al. 2015: 32 8x8/4, 64 4x4/2, 64 3x3/1, 512). Learning: Double DQN (van Hasselt
# et al. 2016) with the Huber loss, and the hyperparameters of Stable-Baselines3's rl-zoo Atari DQN (the Nature
# values with Adam): Adam 1e-4, gamma 0.99, batch 32, a gradient step every 4 env steps after 100,000 steps, the
# target copied every 1,000 gradient steps (4,000 env steps), epsilon 1.0 -> 0.01 over the first 10% (1M steps).
# Replay: 1,000,000 transitions (Nature's), kept as single frames (replay.frames): about 7 GB when full, where
# both 4x84x84 stacks of every transition would take 56 GB. Evaluations: 10 games every 250k steps at epsilon
# 0.05 (Nature's evaluation protocol; it also presses FIRE now and then, which a greedy Breakout agent that never
# learned to would otherwise wait for until the 108,000-frame limit; dqnlab record plays the same way).
# Breakout needs tens of millions of steps to reach the Nature scores (~400); this is a GPU budget.
seed: 0
env:
  id: ALE/Breakout-v5
  num_envs: 1
  atari:
    noop_max: 30
    frame_skip: 4
    screen_size: 84
    frame_stack: 4
    terminal_on_life_loss: true
    clip_rewards: true
    sticky_actions: 0.0
net:
  name: nature-cnn
agent:
  gamma: 0.99
  lr: 0.0001
  optimizer: adam
  loss: huber
  double: true
  target_update: hard
  target_update_interval: 1000
  max_grad_norm: 10.0
replay:
  capacity: 1000000
  batch_size: 32
explore:
  schedule: linear
  start: 1.0
  end: 0.01
  steps: 1000000
  eval_epsilon: 0.05
train:
  total_steps: 10000000
  learning_starts: 100000
  train_freq: 4
  gradient_steps: 1
  eval_every: 250000
  eval_episodes: 10
  checkpoint_every_episodes: 50
  device: auto
