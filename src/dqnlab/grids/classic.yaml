name: classic
description: "Study 002's games and networks with dqnlab's own settings (the tuned cartpole, mountaincar and acrobot presets: Double DQN, n-step returns on MountainCar and Acrobot, vectorised copies, bursts of gradient steps), 3 seeds each; meant to beat 002's Table 1 in every cell. MountainCar trains on its plain reward and is judged by 002's score too."
axes:
  game:
    CartPole-v1: {preset: cartpole}
    MountainCar-v0: {preset: mountaincar}
    Acrobot-v1: {preset: acrobot}
  net.name: [seed2-a, seed2-b, seed2-c]
  seed: [0, 1, 2]
table:
  rows: game
  cols: net.name
  metric: score
  reference_label: "002"
  reference:
    CartPole-v1: {seed2-a: 38.1, seed2-b: 500, seed2-c: 500}
    MountainCar-v0: {seed2-a: 13.79, seed2-b: 13.29, seed2-c: 1.78}
    Acrobot-v1: {seed2-a: -94, seed2-b: -161, seed2-c: -385}
