description: study 002's text on Acrobot-v1, its first experiment; stop after 20 episodes in a row better than -130
# Study 002's text (see study2-cartpole) on Acrobot-v1, its first experiment (Table 1: A -94 in 126 episodes,
# B -161 in 177, C -385). A win is an episode better than -130 (returns are whole numbers, so >= -129); 20 in a
# row stop the run. The second, stricter experiment is study2-acrobot-strict.
extends: study2-cartpole
env:
  id: Acrobot-v1
train:
  total_steps: 500000
  stop_threshold: -129
