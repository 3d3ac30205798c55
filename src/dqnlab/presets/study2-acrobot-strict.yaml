description: study 002's text on Acrobot-v1, its second experiment; stop after 20 episodes in a row of at least -100, over at most 1,000 episodes
# Study 002's text (see study2-cartpole), its second Acrobot experiment: "over 1000 epochs due to strengthen
# conditions, the agent must maintain a score of at least -100 for 20 epochs" (C -97, B -100.2, A -108.7: the
# mean of 10 greedy episodes of the weights at the stop, or after episode 1,000). Everything else as
# study2-acrobot.
extends: study2-acrobot
train:
  stop_threshold: -100
  max_episodes: 1000
