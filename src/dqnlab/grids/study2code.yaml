name: study2code
description: "Study 002's Table 1 under its code's protocol (the study2code-* presets: gamma 0.99, the target copied every episode, epsilon /1.0003 per env step, the time limit terminal, CartPole's -100 and its stop on the mean of the last 10 scores, network C as 24-36-48-36-24 without dropout, every first hidden layer linear), 10 seeds each. The code's Acrobot stop is the text's second experiment's (at least -100 for 20 episodes): its reference row is that experiment's, beside Table 1's."
axes:
  game:
    CartPole-v1: {preset: study2code-cartpole}
    MountainCar-v0: {preset: study2code-mountaincar}
    Acrobot-v1: {preset: study2code-acrobot}
  net.name: [study2code-a, study2code-b, study2code-c]
  seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
table:
  rows: game
  cols: net.name
  metric: score
  reference_label: "002"
  reference:
    CartPole-v1: {study2code-a: 38.1, study2code-b: 500, study2code-c: 500}
    MountainCar-v0: {study2code-a: 13.79, study2code-b: 13.29, study2code-c: 1.78}
    Acrobot-v1: {study2code-a: -108.7, study2code-b: -100.2, study2code-c: -97}
