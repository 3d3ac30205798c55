description: study 002's protocol on Acrobot-v1; stop after 20 episodes in a row better than -130
# Study 002's protocol (see study2-cartpole) on Acrobot-v1. A win is an episode better than -130 (002's first
# condition; returns are whole numbers, so >= -129); 20 in a row stop the run.
extends: study2-cartpole
env:
  id: Acrobot-v1
train:
  total_steps: 500000
  stop_threshold: -129
