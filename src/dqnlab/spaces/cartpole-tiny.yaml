# A tiny search on CartPole for tests and a first try: a few thousand env steps a trial.
#   dqnlab tune cartpole --space cartpole-tiny --trials 4 --out runs/tune-tiny
params:
  agent.lr: {type: float, low: 3.0e-4, high: 1.0e-2, log: true}
  agent.target: {type: categorical, choices: [td, nstep]}
  agent.n_step: {type: int, low: 2, high: 4, when: {agent.target: nstep}}
objective: {metric: best}
budget: {total_steps: 3000, seeds: 1, eval_every: 1000}
sampler: {name: tpe, seed: 0}
pruner: {name: median, startup_trials: 2, warmup_steps: 2000}
