name: seed2
description: "Study 002's Table 1: its three networks on CartPole-v1, MountainCar-v0 (speed-shaped reward, 002's score) and Acrobot-v1, with 002's protocol (the seed2-* presets), 3 seeds each."
axes:
  game:
    CartPole-v1: {preset: seed2-cartpole}
    MountainCar-v0: {preset: seed2-mountaincar}
    Acrobot-v1: {preset: seed2-acrobot}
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
