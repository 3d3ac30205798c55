description: study 000 on CartPole-v1 with its network study0-heads; Monte-Carlo targets, gamma 0.9, Adam 1e-3, MSE
# Study 000 ("Hello DeepQ"): value targets are the discounted returns of the rest of the episode (gamma 0.9),
# with reward 0 on the last step; Keras Adam lr 1e-3 and MSE. The study gives no exploration schedule or buffer:
# epsilon 1.0 times 0.99 per episode down to 0.01, and a 50k replay, are dqnlab's choices. Every step's
# predicted Q of the action taken is recorded beside the observed return (values.csv), for 000's plot.
extends: cartpole
name: study0-heads
env:
  terminal_reward: 0.0
net:
  name: study0-heads
agent:
  gamma: 0.9
  lr: 0.001
  loss: mse
  double: false
  target: mc
replay:
  capacity: 50000
explore:
  schedule: per_episode
  start: 1.0
  end: 0.01
  decay: 0.99
train:
  record_values: true
