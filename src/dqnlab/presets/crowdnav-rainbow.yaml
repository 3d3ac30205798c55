description: Rainbow on dqnlab/CrowdNav-v0 circle crossing from the LIDAR alone - C51 on a noisy dueling head, 3-step returns, prioritized replay, Double DQN, no epsilon - on the crowdnav preset's task, budget, evaluations and stop rule (seeds 0-2 at 300k - 0.77-0.87 success over 500 test episodes, DQN 0.63)
# Rainbow's six parts (Hessel et al. 2018), each a config choice, on the crowdnav preset (16 copies, 21 turn rates
# at 1 m/s, 4 gradient steps every 16 env steps, gamma 0.99, Adam 5e-4, batch 128, the target copied every 500
# gradient steps, the same 600k budget, evaluations and stop at two returns >= 1.45):
# - C51 (agent.distributional c51) on 51 atoms over [-1.5, 2.5]: an episode returns at most about 1.9 (the goal's
#   +1 and 0.1 per metre of progress from 8 m) and a collision -0.25 less the progress made so far (down to
#   about -1.1 near the goal, with the discomfort term), far inside the paper's [-10, 10] for clipped Atari rewards;
# - noisy networks (net.noisy, sigma0 0.5) on a dueling head: one 256-unit trunk layer, then a 256-unit layer per
#   stream (DQN's 256-256 MLP, the second layer split into the value and advantage streams), and epsilon 0;
# - the preset's 3-step returns and Double DQN; prioritized replay with the paper's alpha 0.5 and beta 0.4.
# These are Rainbow's parts on the crowdnav preset's values, not tuned for this task (one short trial, seed 0).
# Result (benchmarks/crowdnav_agents.py, RESULTS.md "CrowdNav: DQN against its variants at one budget"): seeds 0-2
# at a 300k budget all held the stop (at 175k-275k env steps; DQN held it on none in 300k or 600k); 500 test
# episodes with the final weights: success 0.770-0.874, collision 0.096-0.216 (DQN: 0.628-0.638 / 0.276-0.330).
# Among ORCA pedestrians (env.kwargs.pedestrian_model=orca) seed 0 stopped at 150k: 0.860 / 0.138 (best weights
# 0.896 / 0.104). About 8x DQN's seconds per env step on one CPU thread: the noisy dueling C51 learner's autograd.
extends: crowdnav
name: crowdnav-rainbow
net:
  name: mlp
  hidden: [256]
  head: dueling
  head_hidden: [256]
  noisy: true
  noisy_sigma0: 0.5
agent:
  distributional: c51
  atoms: 51
  v_min: -1.5
  v_max: 2.5
replay:
  kind: prioritized
  alpha: 0.5
  beta: 0.4
explore:
  start: 0.0
  end: 0.0
