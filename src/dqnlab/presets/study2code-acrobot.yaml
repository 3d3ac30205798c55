description: study 002's code on Acrobot-v1 (see study2code-cartpole); stop after 20 episodes in a row of at least -100
# Study 002's code (see study2code-cartpole) on Acrobot-v1: the environment's own reward, the 500-step limit
# learned as terminal (old Gym's done), no -100 (that was CartPole's); the stop the code added with its Acrobot
# runs: the last 20 training scores all >= -100 (the text's second, stricter experiment; its first, better than
# -130, is not in the code: study2-acrobot).
extends: study2code-cartpole
env:
  id: Acrobot-v1
  terminal_reward: null
train:
  total_steps: 500000
  stop_threshold: -100
  stop_strict: false
  stop_mean_episodes: null
  stop_after_episodes: 20
