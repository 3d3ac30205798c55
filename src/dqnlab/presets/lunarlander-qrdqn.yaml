description: QR-DQN on LunarLander-v3 (25 quantiles, the quantile Huber loss) on the lunarlander preset's other settings; stops once two evaluations in a row hold >= 200
# QR-DQN (Dabney et al. 2018a): agent.distributional qr learns 25 quantiles of the return per action with the
# quantile Huber loss (kappa = agent.huber_delta = 1), the greedy action the argmax of their mean. The rest is the
# lunarlander preset (8 copies, a 128-128 MLP, 3-step returns, Double DQN, 4 gradient steps every 8 env steps).
# sb3-contrib's zoo uses 170 quantiles on a 256-256 network; at 25 a gradient step costs about a third of one at
# 200 (benchmarks/learner_step.py). Seed 0 in the first trial: the first evaluation >= 200 at 60k env steps, the
# stop (two in a row) at 115k. Needs the box2d extra. Against sb3-contrib's QR-DQN with the zoo's values:
# benchmarks/qrdqn_vs_sb3.py, in benchmarks/RESULTS.md.
extends: lunarlander
agent:
  distributional: qr
  quantiles: 25
