description: study 002's protocol on CartPole-v1 (replay 2,000, batch 10, gamma 0.93, eps / 1.0005 per update, stop after 20 wins of 500 steps)
# Study 002 ("Assessing DQN models"), as its text gives it: a replay deque of 2,000; a batch of min(10, stored)
# (learning starts after 1,000 steps, so it is always 10); gamma 0.93; Adam 1e-3; epsilon 1.0 divided by 1.0005
# after every minibatch (decay 1 / 1.0005 = 0.99950025 per gradient step, one per env step); a target network
# copied every tau steps; at most 1,000 games; stop once the game is beaten 20 times in a row (CartPole: all 500
# steps); the final score is the mean of 10 greedy episodes of the weights it stopped with.
# Where 002 is silent, dqnlab's choices: tau = 100 env steps (002 names tau but gives no value; 100 copies often
# enough for 10-sample batches to learn a 500-step game within 1,000 episodes), MSE loss (Keras' "mse"), no
# gradient clipping, plain (not Double) DQN as 002 had, and an epsilon floor of 0.01 (the Keras tutorials'
# epsilon_min). The network is study2-b by default; the study2 grid swaps in study2-a, study2-b and study2-c.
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
  decay: 0.99950025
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
