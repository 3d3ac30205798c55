# A search for the lunarlander preset: which learning rate, network, exploration, target and cadence reach a
# greedy mean of 200 in the fewest env steps. Each trial trains 3 seeds (one population) for up to 200k env steps;
# a seed that stops on the preset's rule (two evaluations in a row >= 200) stops early, and from 40k env steps on
# a trial that is further from 200 (or later to reach it) than the median earlier trial at the same step is pruned.
#   dqnlab tune lunarlander --space lunarlander --trials 40 --workers 2 --out runs/tune-lunarlander
params:
  agent.lr: {type: float, low: 2.0e-4, high: 3.0e-3, log: true}
  agent.gamma: {type: float, low: 0.98, high: 0.999}
  net.hidden: {type: categorical, choices: [[64, 64], [128, 128], [256, 256], [256, 128]]}
  agent.target: {type: categorical, choices: [td, nstep]}
  agent.n_step: {type: int, low: 2, high: 5, when: {agent.target: nstep}}
  agent.target_update_interval: {type: int, low: 100, high: 1000, log: true}
  explore.steps: {type: int, low: 5000, high: 50000, log: true}
  explore.end: {type: float, low: 0.01, high: 0.1, log: true}
  replay.batch_size: {type: categorical, choices: [64, 128, 256]}
  train.gradient_steps: {type: categorical, choices: [2, 4, 8]}
objective:
  metric: steps_to
  threshold: 200
budget:
  total_steps: 200000
  seeds: 3
  eval_every: 10000
sampler: {name: tpe, seed: 0, startup_trials: 10}
pruner: {name: median, startup_trials: 5, warmup_steps: 40000}
