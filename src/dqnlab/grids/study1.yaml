name: study1
description: "Study 001 (the study1-qwop preset: pixels, a small CNN, the survive reward, 16 actions, 500 actions an episode, 1,000 episodes) with its keys held for the whole action, as the preset does, and tapped (down for the first physics step of the action's two, then up), as a script pressing keys through PyAutoGUI may have done; 3 seeds each. Which of the two reproduces 001's convergence to J is what this grid measures."
base: study1-qwop
axes:
  keys:
    held: {env.kwargs.keys: held}
    tapped: {env.kwargs.keys: tapped, env.kwargs.tap_steps: 1}
  seed: [0, 1, 2]
table:
  rows: keys
  metric: return
