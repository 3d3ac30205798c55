description: study 000's network study0-heads and Monte-Carlo targets in the tuned cartpole regime (CartPole-v1, 8 copies, bursts of 32 gradient steps, a 50k replay); gamma 0.9, Adam 1e-3, MSE
# A variant of study0-heads: 000's network and targets (the discounted return of the rest of the episode, gamma
# 0.9, with reward 0 on the last step; Keras Adam lr 1e-3 and MSE), trained as the tuned cartpole preset trains
# (CartPole-v1, 8 copies, 32 gradient steps every 64 env steps on minibatches of 64 drawn from a 50k replay), not
# as 000 fitted (study0-heads: 10 epochs over the last 200 triplets after each episode). The exploration, epsilon
# 1.0 times 0.99 per episode down to 0.01, is dqnlab's choice. Every step's predicted Q of the action taken is
# recorded beside the observed return (values.csv), for 000's plot.
extends: cartpole
name: study0-heads-tuned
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
