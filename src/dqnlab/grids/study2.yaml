name: study2
description: "Study 002's Table 1 under its text's protocol (the study2-* presets): its three networks on CartPole-v1, MountainCar-v0 (speed reward, 002's score) and Acrobot-v1 (first experiment: better than -130 for 20 episodes), and the second Acrobot experiment (at least -100 for 20 episodes, over 1,000 episodes), 10 seeds each. The code's protocol is the study2code grid."
axes:
  game:
    CartPole-v1: {preset: study2-cartpole}
    MountainCar-v0: {preset: study2-mountaincar}
    Acrobot-v1: {preset: study2-acrobot}
    Acrobot-v1-strict: {preset: study2-acrobot-strict}
  net.name: [study2-a, study2-b, study2-c]
  seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
table:
  rows: game
  cols: net.name
  metric: score
  reference_label: "002"
  reference:
    CartPole-v1: {study2-a: 38.1, study2-b: 500, study2-c: 500}
    MountainCar-v0: {study2-a: 13.79, study2-b: 13.29, study2-c: 1.78}
    Acrobot-v1: {study2-a: -94, study2-b: -161, study2-c: -385}
    Acrobot-v1-strict: {study2-a: -108.7, study2-b: -100.2, study2-c: -97}
