description: the cartpole preset with a noisy head (Fortunato et al. 2018) and no epsilon; exploration by the noise alone
# The cartpole preset's settings, with the output layer noisy (factorised Gaussian, sigma0 0.5 as in the paper)
# and epsilon 0 from the first step. Over seeds 0-4 every run reached 475 in two evaluations in a row and ended with
# a final evaluation of 500: 475 first after 16k-31k env steps (median 17k; the cartpole preset over the same
# seeds: 11k-19k, median 18k). sigma0 0.25 was slower on the seeds tried (36k and 23k for seeds 0 and 1).
extends: cartpole
name: cartpole-noisy
net:
  noisy: true
  noisy_sigma0: 0.5
explore:
  start: 0.0
  end: 0.0
