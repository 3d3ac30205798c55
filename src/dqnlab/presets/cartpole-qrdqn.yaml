description: QR-DQN on CartPole-v1 (25 quantiles, the quantile Huber loss) on the cartpole preset's other settings; stops once two greedy evaluations in a row hold >= 475
# QR-DQN (Dabney et al. 2018a): agent.distributional qr learns 25 quantiles of the return per action with the
# quantile Huber loss (kappa = agent.huber_delta = 1), the greedy action the argmax of their mean. The rest is the
# tuned cartpole preset (8 copies, bursts of 32 gradient steps every 64 env steps, Double DQN, gamma 0.98); the
# Huber-based loss replaces its MSE. 25 quantiles: sb3-contrib's zoo uses 10 for CartPole, the paper 200 for Atari;
# at 200 a gradient step costs about 3x one at 25 (benchmarks/learner_step.py) and CartPole gains nothing from them.
# Against sb3-contrib's QR-DQN with the zoo's values: benchmarks/qrdqn_vs_sb3.py, in benchmarks/RESULTS.md.
extends: cartpole
agent:
  loss: huber
  distributional: qr
  quantiles: 25
