name: study0
description: "Study 000's three ways to put actions into the network (action in the input, one output per action, a hidden layer per action) on CartPole-v0, in 000's regime: Monte-Carlo targets (gamma 0.9) of whole episodes, 10 epochs over the last 200 triplets after each episode; 3 seeds each."
axes:
  network:
    study0-in-input: {preset: study0-in-input}
    study0-in-output: {preset: study0-in-output}
    study0-heads: {preset: study0-heads}
  seed: [0, 1, 2]
set:
  train.total_steps: 20000
table:
  rows: network
  metric: return
