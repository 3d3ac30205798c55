description: Rainbow on LunarLander-v3 - C51 on a noisy dueling head, 3-step returns, prioritized replay, Double DQN, no epsilon - on the lunarlander preset's other settings; stops once two evaluations in a row hold >= 200
# Rainbow's six parts (Hessel et al. 2018), each a config choice, on the lunarlander preset (8 copies, a 128-128
# MLP, 4 gradient steps every 8 env steps, gamma 0.99, Adam 1e-3, the target copied every 250 gradient steps):
# - C51 (agent.distributional c51) on 51 atoms over [-150, 300]: LunarLander's returns run from about -150 (a
#   crash) to about 300 (a landing with fuel left), far past the paper's [-10, 10] for clipped Atari rewards;
# - noisy networks (net.noisy, sigma0 0.5) on a dueling head with a 128-unit layer per stream, and epsilon 0;
# - the preset's 3-step returns and Double DQN; prioritized replay with the paper's alpha 0.5 and beta 0.4.
# Seed 0 in the first trial: the first evaluation >= 200 at 90k env steps (the lunarlander preset: a median of
# 75k over 5 seeds), at about a fifth of DQN's env steps per second on 2 CPU cores (the noisy dueling C51 head
# takes autograd; DQN's plain MLP the closed form). Needs the box2d extra.
extends: lunarlander
net:
  name: mlp
  hidden: [128, 128]
  head: dueling
  head_hidden: [128]
  noisy: true
  noisy_sigma0: 0.5
agent:
  distributional: c51
  atoms: 51
  v_min: -150.0
  v_max: 300.0
replay:
  kind: prioritized
  alpha: 0.5
  beta: 0.4
explore:
  start: 0.0
  end: 0.0
