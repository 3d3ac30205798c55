description: study 002's protocol on MountainCar-v0 with its speed-shaped reward; stop after 20 flags in a row; judged by 002's score
# Study 002's protocol (see study2-cartpole) on MountainCar-v0, trained on 002's speed-shaped reward
# (env.reward = study2-speed: 200 |velocity| per step, plus 10 on the flag) and judged by 002's score (the mean
# scaled speed over the episode plus 10 for the flag, in metrics.csv and evals.csv beside the plain return).
# A win is reaching the flag: a score >= 10 (the speed part never reaches 10), 20 in a row stop the run.
extends: study2-cartpole
env:
  id: MountainCar-v0
  reward: study2-speed
train:
  total_steps: 200000
  stop_metric: score
  stop_threshold: 10
