description: study 001 on dqnlab/QWOP-v0 - pixels cropped to the lower torso and thighs, a small CNN, 1 per step alive, 16 actions, gamma 0.95, Adam 1e-4, epsilon x0.995 per episode, 500 actions, 1,000 episodes
# Study 001 ("Deep QWOP"), as it gives it: raw pixels cropped to the lower torso and thighs (pixel_view: crop,
# following the hips; grey), a CNN of two hidden relu layers with linear outputs (dqnlab's `small` CNN: two
# convolutions, one dense layer), the survive reward (1 per step alive), the 16 key combinations A..P, episodes
# of 500 actions, 1,000 episodes, gamma 0.95, lr 1e-4, epsilon 1.0 times 0.995 after every episode, a
# checkpoint every 10 episodes. Where 001 is silent, dqnlab's choices: a single frame (001 fed one screenshot),
# a 48x48 crop (84x84 makes the CNN's dense layer 3M weights and a step 3x slower on a CPU; the crop is small
# in 001 too), a 50k replay with batch 32, a gradient step every 4 actions from step 1,000 (the Nature DQN's
# cadence), a target copied every 1,000 gradient steps, plain DQN with MSE (001 describes no Double DQN), an
# epsilon floor of 0.01. Records per episode what 001 plotted: actions executed, action variability, the most
# common action (top_action: 0 = A ... 9 = J ... 15 = P), distance, fell (see dqnlab report), and the variability
# over the 9 key combinations that differ (combination_variability, top_combination: J and N count as one).
# The environment is the game's (001 played the game): its start pose, its fall rule (the head or an arm on the
# track; 001's "any section of the upper torso" is env.kwargs.fall_rule=torso), its hurdle at 50 m, keys held
# for the whole action (001 pressed keys through PyAutoGUI, so its J may have been a tap: env.kwargs.keys=tapped
# presses them for the first tap_steps physics steps of the action only). Measured (RESULTS.md, "how it feels
# against the game"): holding J falls back at 1.7 s of the game's clock with held keys, 8.0 s on the Flash track
# (env.kwargs.track=flash), and stands 200 s with tapped keys. Which reproduces 001's convergence to J in training
# is not measured yet.
seed: 0
env:
  id: dqnlab/QWOP-v0
  num_envs: 1
  kwargs:
    obs_type: pixels
    pixel_view: crop
    pixel_color: grey
    pixel_size: 48
    reward_type: survive
    num_actions: 16
    time_limit: 500
net:
  name: cnn
  cnn: small
agent:
  gamma: 0.95
  lr: 0.0001
  optimizer: adam
  loss: mse
  double: false
  target_update: hard
  target_update_interval: 1000
  max_grad_norm: 10.0
replay:
  capacity: 50000
  batch_size: 32
explore:
  schedule: per_episode
  start: 1.0
  end: 0.01
  decay: 0.995
train:
  total_steps: 500000
  learning_starts: 1000
  train_freq: 4
  gradient_steps: 1
  max_episodes: 1000
  eval_every: 0
  eval_episodes: 10
  checkpoint_every_episodes: 10
