description: Rainbow on CartPole-v1 - C51 on a noisy dueling head, 3-step returns, prioritized replay, Double DQN, no epsilon - on the cartpole preset's other settings; stops once two greedy evaluations in a row hold >= 475
# Rainbow's six parts (Hessel et al. 2018), each a config choice, on the tuned cartpole preset (8 copies, bursts of
# 32 gradient steps every 64 env steps, gamma 0.98, Adam 2.3e-3, the target copied once per burst):
# - C51 (agent.distributional c51) on 21 atoms over [0, 55]: at gamma 0.98 a return is at most 1 / (1 - 0.98) = 50,
#   so the paper's [-10, 10] would clip every value past 10; 21 atoms learned as fast as 51 in the first trials;
# - noisy networks (net.noisy, sigma0 0.5) on a dueling head with a 64-unit layer per stream, and epsilon 0;
# - 3-step returns, Double DQN, prioritized replay with the paper's alpha 0.5 and beta 0.4 (annealed to 1);
# - the Huber-based losses replace the cartpole preset's MSE (C51 learns by the cross-entropy).
# Seeds 0-4, one run each (first evaluation >= 475): 11k, 12k, 38k, 11k, 17k env steps (the cartpole preset: 19k,
# 19k, 13k, 18k, 11k); a gradient step costs about 3x DQN's closed-form one, so it is slower in seconds.
# Measured over seeds in benchmarks/RESULTS.md (benchmarks/beyond_dqn.py cartpole).
extends: cartpole
net:
  name: mlp
  hidden: [64, 64]
  head: dueling
  head_hidden: [64]
  noisy: true
  noisy_sigma0: 0.5
agent:
  loss: huber
  distributional: c51
  atoms: 21
  v_min: 0.0
  v_max: 55.0
  target: nstep
  n_step: 3
  double: true
replay:
  kind: prioritized
  alpha: 0.5
  beta: 0.4
explore:
  start: 0.0
  end: 0.0
