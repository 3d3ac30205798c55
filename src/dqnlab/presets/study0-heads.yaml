description: study 000 on CartPole-v0 with its network study0-heads (a 10-10 trunk, a 10-unit head per action); (S, a, v) triplets of whole episodes, 10 epochs over the last 200 after each episode, gamma 0.9, Adam 1e-3, MSE
# Study 000 ("Hello DeepQ") as its text and its published code give it. The text: play a whole episode, give each
# step the discounted return of the rest of the episode (gamma 0.9; the last step's reward 0, so a 4-step episode's
# values are 2.71, 1.9, 1, 0), and fit a model to the (S, a, v) triplets; Keras Adam lr 1e-3 and MSE. The code
# (its Game and ValueModel classes): games of at most 200 steps (CartPole-v0's limit; the text names no version,
# and 2016's Gym had only v0), a queue of the last 200 triplets, and after a game 10 epochs of Keras' fit over
# them (nb_epoch=10, Keras' default minibatch of 32), each action's triplets fitting that action's output only.
# dqnlab: agent.target mc with env.terminal_reward 0, a 200-transition replay, and train.update episode_end with
# 10 epochs in minibatches of 32 over the replay after every episode.
# Where dqnlab departs, or 000 is silent: 000's code fits one action's triplets after the other, each through its
# own Keras model and Adam state; dqnlab shuffles both actions' triplets into the same minibatches and keeps one
# Adam (the loss still moves only the output of the action taken). 000's code drops the last step of each game,
# which its text values at 0; dqnlab keeps it, as the text does. Old Gym ended a game at the 200-step limit like
# a fall, so a game's return stops there: env.time_limit_terminal true learns Gymnasium's truncation so (no
# bootstrap; the last step's reward 0 there too). The exploration schedule is not given (the code's agent takes an epsilon, 0.1 by default, that its
# driver sets): epsilon 1.0 times 0.99 per episode down to 0.01 is dqnlab's choice, as are no gradient clipping
# (Keras clips nothing), 1,000 episodes or 200k env steps, and greedy evaluations of 10 episodes every 2,000 env
# steps (000 had none). Every step's predicted Q of the action taken is recorded beside the observed return
# (values.csv), for 000's plot of value against return (dqnlab report). The earlier regime, 000's network and
# targets in the tuned cartpole preset's replay and bursts, is the variant study0-heads-tuned.
seed: 0
env:
  id: CartPole-v0
  num_envs: 1
  terminal_reward: 0.0
  time_limit_terminal: true
net:
  name: study0-heads
agent:
  gamma: 0.9
  lr: 0.001
  optimizer: adam
  loss: mse
  double: false
  target: mc
  target_update: hard
  target_update_interval: 500
  max_grad_norm: null
replay:
  capacity: 200
  batch_size: 32
explore:
  schedule: per_episode
  start: 1.0
  end: 0.01
  decay: 0.99
train:
  total_steps: 200000
  max_episodes: 1000
  learning_starts: 0
  update: episode_end
  update_epochs: 10
  eval_every: 2000
  eval_episodes: 10
  checkpoint_every_episodes: 100
  record_values: true
