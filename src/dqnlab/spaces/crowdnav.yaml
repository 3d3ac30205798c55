# A search for the crowdnav preset (dqnlab/CrowdNav-v0, circle crossing among 5 pedestrians): the learner's
# settings and how far the robot's LIDAR reaches, judged by the evaluation curve's mean return (area under it),
# so that a setting that learns early and holds is preferred. 2 seeds a trial, 300k env steps each.
#   dqnlab tune crowdnav --space crowdnav --trials 30 --workers 2 --out runs/tune-crowdnav
params:
  agent.lr: {type: float, low: 1.0e-4, high: 2.0e-3, log: true}
  agent.gamma: {type: float, low: 0.95, high: 0.995}
  net.hidden: {type: categorical, choices: [[128, 128], [256, 256], [256, 256, 128]]}
  agent.n_step: {type: int, low: 1, high: 5}
  agent.target_update_interval: {type: int, low: 200, high: 2000, log: true}
  explore.steps: {type: int, low: 50000, high: 200000, log: true}
  env.kwargs.lidar_range_m: {type: float, low: 2.5, high: 5.0}
objective:
  metric: auc
budget:
  total_steps: 300000
  seeds: 2
  eval_every: 25000
sampler: {name: tpe, seed: 0}
pruner: {name: median, startup_trials: 4, warmup_steps: 75000}
