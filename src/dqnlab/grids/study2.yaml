name: study2
description: "Study 002's Table 1: its three networks on CartPole-v1, MountainCar-v0 (speed-shaped reward, 002's score) and Acrobot-v1, with 002's protocol (the study2-* presets), 3 seeds each."
axes:
  game:
    CartPole-v1: {preset: study2-cartpole}
    MountainCar-v0: {preset: study2-mountaincar}
    Acrobot-v1: {preset: study2-acrobot}
  net.name: [study2-a, study2-b, study2-c]
  seed: [0, 1, 2]
table:
  rows: game
  cols: net.name
  metric: score
  reference_label: "002"
  reference:
    CartPole-v1: {study2-a: 38.1, study2-b: 500, study2-c: 500}
    MountainCar-v0: {study2-a: 13.79, study2-b: 13.29, study2-c: 1.78}
    Acrobot-v1: {study2-a: -94, study2-b: -161, study2-c: -385}
