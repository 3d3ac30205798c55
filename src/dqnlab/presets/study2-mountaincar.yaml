description: study 002's text on MountainCar-v0 with its speed reward (|v| per step, 10 for the flag step); stop after 20 flags in a row; judged by 002's score
# Study 002's text (see study2-cartpole) on MountainCar-v0, trained on 002's speed reward (env.reward =
# study2-speed: the car's |velocity| after each step, and 10 in its place on the step that reaches the flag: the
# flag outweighs a whole game's speed, 002's argument) and judged by 002's score (the episode's summed |velocity|
# plus 10 for the flag: the sum of that reward, in metrics.csv and evals.csv beside the plain return; at most
# about 14 without the flag, so a score >= 10 is the flag). A win is reaching the flag; 20 in a row stop the run.
extends: study2-cartpole
env:
  id: MountainCar-v0
  reward: study2-speed
train:
  total_steps: 200000
  stop_metric: score
  stop_threshold: 10
