description: the cartpole preset with Munchausen DQN's target (Vieillard et al. 2020), alpha 0.9, l0 -1, tau 0.1
# The cartpole preset's settings with the Munchausen target in place of Double DQN's: the paper's alpha 0.9 and
# l0 -1, and an entropy temperature of 0.1 (the paper's 0.03 is the field's default). Over seeds 0-4, both
# temperatures reached 475 in two evaluations in a row and ended with a final evaluation of 500; 475 came first
# after 10k-16k env steps with tau 0.1 (median 12k), 12k-24k with tau 0.03 (median 16k), and no later for any
# seed with 0.1; the cartpole preset over the same seeds: 11k-19k, median 18k. A plain MLP keeps the closed-form
# gradients; the target adds a target-net pass over s.
extends: cartpole
name: cartpole-munchausen
agent:
  double: false
  munchausen: true
  munchausen_alpha: 0.9
  munchausen_tau: 0.1
  munchausen_clip: -1.0
