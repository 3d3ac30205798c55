description: the cartpole preset with Munchausen DQN's target (Vieillard et al. 2020) and the paper's alpha, tau and l0
# The cartpole preset's settings with the Munchausen target (alpha 0.9, tau 0.03, l0 -1, the paper's values) in
# place of Double DQN's. Over seeds 0-4 every run reached 475 in two evaluations in a row and ended with a final
# evaluation of 500: 475 first after 12k-24k env steps (median 16k; the cartpole preset over the same seeds:
# 11k-19k, median 18k). A plain MLP keeps the closed-form gradients; the target adds one target-net pass over s.
extends: cartpole
name: cartpole-munchausen
agent:
  double: false
  munchausen: true
  munchausen_alpha: 0.9
  munchausen_tau: 0.03
  munchausen_clip: -1.0
