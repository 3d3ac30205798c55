description: study 002's text on CartPole-v1 (replay 2,000, batch 10, gamma 0.93, eps x0.9997 per update, first hidden layer linear, stop after 20 wins of 500 steps)
# Study 002 ("Assessing DQN models"), as its text gives it: a replay deque of 2,000; a batch of min(10, stored)
# (learning starts after 1,000 steps, so it is always 10); gamma 0.93; Adam 1e-3; epsilon 1.0 decayed by .9997,
# the factor of the settings list of section V.A ("with these, the networks performed the best"), once per
# minibatch, the unit of section IV.C (one minibatch per env step once learning starts; once per game would keep
# epsilon above 0.74 through all 1,000 games, 0.9997 ** 1000 = 0.741). Section IV.C itself says
# "dividing epsilon by 1.0005 across every minibatch" (x0.99950025): the text contradicts itself, and this preset
# follows the settings list (002's code divides by 1.0003 = x0.99970 on every env step from the first: the
# study2code-* presets). A target network copied every tau steps; at most 1,000 games; stop once the game is
# beaten 20 times in a row (CartPole: all 500 steps); the final score is the mean of 10 greedy episodes of the
# weights it stopped with. The networks are the text's: relu is named from the second hidden layer on, so the
# first is linear (net.activations; network A, of one hidden layer, is then linear in the state), and C has
# dropout 0.2 after each hidden layer.
# Where 002's text is silent, dqnlab's choices: tau = 100 env steps (002 names tau but gives no value; its code
# copies at the end of every episode), MSE loss (Keras' "mse"), no gradient clipping, plain (not Double) DQN as
# 002 had, an epsilon floor of 0.01 (its code's), PyTorch's default initialisation, and the time limit
# bootstrapped (Gymnasium's truncation; 002's old Gym did not: env.time_limit_terminal). The network is
# study2-b by default; the study2 grid swaps in study2-a, study2-b and study2-c.
seed: 0
env:
  id: CartPole-v1
  num_envs: 1
net:
  name: study2-b
agent:
  gamma: 0.93
  lr: 0.001
  optimizer: adam
  loss: mse
  double: false
  target: td
  target_update: hard
  target_update_interval: 100
  max_grad_norm: null
replay:
  capacity: 2000
  batch_size: 10
explore:
  schedule: per_update
  start: 1.0
  end: 0.01
  decay: 0.9997
train:
  total_steps: 500000
  learning_starts: 1000
  train_freq: 1
  gradient_steps: 1
  max_episodes: 1000
  eval_every: 0
  eval_episodes: 10
  stop_threshold: 500
  stop_after_episodes: 20
  checkpoint_every_episodes: 50
