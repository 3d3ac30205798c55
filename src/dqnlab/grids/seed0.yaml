name: seed0
description: "Study 000's three ways to put actions into the network (action in the input, one output per action, a hidden layer per action) on CartPole-v1, with 000's Monte-Carlo targets (gamma 0.9), 3 seeds each."
axes:
  network:
    seed0-in-input: {preset: seed0-in-input}
    seed0-in-output: {preset: seed0-in-output}
    seed0-heads: {preset: seed0-heads}
  seed: [0, 1, 2]
set:
  train.total_steps: 20000
table:
  rows: network
  metric: return
