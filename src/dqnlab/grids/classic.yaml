name: classic
description: "Study 002's games and networks with dqnlab's own settings (the tuned cartpole, mountaincar and acrobot presets: Double DQN, n-step returns on MountainCar and Acrobot, vectorised copies, bursts of gradient steps), 3 seeds each; meant to beat 002's Table 1 in every cell. MountainCar trains on its plain reward and is judged by 002's score too."
axes:
  game:
    CartPole-v1: {preset: cartpole}
    MountainCar-v0: {preset: mountaincar}
    Acrobot-v1: {preset: acrobot}
  net.name: [study2-a, study2-b, study2-c]
  seed: [0, 1, 2]
# 002's widths with relu on every hidden layer, as this grid was measured (the named networks' per-layer
# activations, the first layer linear, are 002's own protocols': the study2 and study2code grids)
set:
  net.activations: null
# Per-cell settings where study 002's small networks need other ones than the presets' (tuned on 128-128 /
# 64-64 nets); found on seed 0 (see benchmarks/RESULTS.md, "Grid classic"), the grid itself checks all 3 seeds.
where:
  - match: {game: MountainCar-v0, net.name: study2-a}   # a quicker target (every 100 gradient steps): the one
    set: {agent.target_update_interval: 100}          # setting that found the flag with 24 units on seed 0
  - match: {game: MountainCar-v0, net.name: study2-b}   # MSE: 002's score 14.4 on seed 0 against Huber's 1.4
    set: {agent.loss: mse}                            # (measured when the score was the mean of 200 |v| + 10)
  - match: {game: Acrobot-v1, net.name: study2-b}       # lr 1e-3: 2e-3 collapses the 24-24 net to -500
    set: {agent.lr: 0.001}
table:
  rows: game
  cols: net.name
  metric: score
  reference_label: "002"
  reference:
    CartPole-v1: {study2-a: 38.1, study2-b: 500, study2-c: 500}
    MountainCar-v0: {study2-a: 13.79, study2-b: 13.29, study2-c: 1.78}
    Acrobot-v1: {study2-a: -94, study2-b: -161, study2-c: -385}
