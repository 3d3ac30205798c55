description: study 002's code on MountainCar-v0 (see study2code-cartpole); its speed reward, the time limit terminal, stop after 20 flags in a row
# Study 002's code (see study2code-cartpole) on MountainCar-v0: the reward of a step is |velocity| after it, 10
# in its place where the car reaches the flag (env.reward = study2-speed, as the text); the score the sum of that
# reward (002's score); the 200-step limit learned as terminal (old Gym's done); no -100 (that was CartPole's);
# stop once the last 20 training scores are all >= 10 (20 flags in a row).
extends: study2code-cartpole
env:
  id: MountainCar-v0
  reward: study2-speed
  terminal_reward: null
train:
  total_steps: 200000
  stop_metric: score
  stop_threshold: 10
  stop_strict: false
  stop_mean_episodes: null
  stop_after_episodes: 20
