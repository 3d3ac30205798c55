name: study2gamma
description: "Study 002's gamma (its text: 0.93, its code: 0.99) against its two protocols, on the cells where they part most: CartPole-v1 with network B and Acrobot-v1 with network A, 10 seeds each. The reference is 002's number for the cell (CartPole B: Table 1's 500; Acrobot A: Table 1's -94 under the text's stop, better than -130, and the second experiment's -108.7 under the code's, at least -100)."
axes:
  cell:
    CartPole-B-text: {preset: study2-cartpole, net.name: study2-b}
    CartPole-B-code: {preset: study2code-cartpole, net.name: study2code-b}
    Acrobot-A-text: {preset: study2-acrobot, net.name: study2-a}
    Acrobot-A-code: {preset: study2code-acrobot, net.name: study2code-a}
  agent.gamma: [0.93, 0.99]
  seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
table:
  rows: cell
  cols: agent.gamma
  metric: score
  reference_label: "002"
  reference:
    CartPole-B-text: {gamma=0.93: 500, gamma=0.99: 500}
    CartPole-B-code: {gamma=0.93: 500, gamma=0.99: 500}
    Acrobot-A-text: {gamma=0.93: -94, gamma=0.99: -94}
    Acrobot-A-code: {gamma=0.93: -108.7, gamma=0.99: -108.7}
