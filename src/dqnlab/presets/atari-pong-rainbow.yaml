description: Rainbow (Hessel et al. 2018) on Pong through ale-py, with the paper's hyperparameters on the atari-pong preset's preprocessing; made for a GPU (train.device auto)
# Rainbow combines six extensions of DQN, each a config choice here, with the values of the paper's Table 1:
# - distributional values: C51 (agent.distributional c51), 51 atoms on [-10, 10];
# - noisy networks (net.noisy, sigma0 0.5) instead of epsilon-greedy: explore.start = end = 0;
# - dueling head (net.head dueling) on the Nature CNN; the paper's two streams each have a noisy 512-unit layer,
#   here the Nature CNN's 512-unit dense layer (noisy too) is shared by the two streams' noisy output layers;
# - 3-step returns, Double DQN (the online net picks the next action by its mean value);
# - prioritized replay, proportional, alpha 0.5, beta 0.4 annealed to 1, priorities from the cross-entropy;
# - Adam, lr 6.25e-5, eps 1.5e-4; batch 32; gamma 0.99; a 1M-transition replay kept as single frames;
# - learning from 80k frames (20k agent steps), a gradient step every 4 agent steps, the target copied every 32k
#   frames (8k agent steps = 2,000 gradient steps); no gradient clipping (the paper has none).
# Evaluation: greedy on the mean weights (no noise) at epsilon 0.001, Dopamine's Rainbow value (Castro et al.
# 2018), which keeps a greedy agent that never learned FIRE from waiting out the 108,000-frame limit.
# The paper trains 200M frames (50M agent steps); this preset's budget is the atari-pong preset's 10M agent steps.
extends: atari-pong
net:
  name: nature-cnn
  head: dueling
  noisy: true
  noisy_sigma0: 0.5
agent:
  gamma: 0.99
  lr: 0.0000625
  adam_eps: 0.00015
  double: true
  target: nstep
  n_step: 3
  distributional: c51
  atoms: 51
  v_min: -10.0
  v_max: 10.0
  target_update: hard
  target_update_interval: 2000
  max_grad_norm: null
replay:
  capacity: 1000000
  batch_size: 32
  kind: prioritized
  alpha: 0.5
  beta: 0.4
explore:
  schedule: linear
  start: 0.0
  end: 0.0
  steps: 1
  eval_epsilon: 0.001
train:
  learning_starts: 20000
  train_freq: 4
  gradient_steps: 1
