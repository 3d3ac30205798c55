description: study 002's code on CartPole-v1 (gamma 0.99, target copied every episode, eps /1.0003 per env step, -100 on the last step, the time limit terminal, stop on the mean of the last 10 scores > 495)
# Study 002's protocol as its code ran it (its repository's bot.py at the commit that added the result figures;
# where the text differs, the study2-* presets follow the text). As in study2-cartpole: a replay deque of 2,000,
# batches of min(10, stored) from 1,000 stored transitions on, one per env step, Adam 1e-3, MSE, plain DQN
# against a target network, at most 1,000 games, the final score the mean of 10 greedy games of the weights it
# stopped with. What the code does differently from the text:
# - gamma 0.99 (the text: 0.93);
# - the target network copied at the end of every episode, after that step's gradient step (the text: every tau
#   steps, no value given);
# - epsilon divided by 1.0003 after every env step from the first, while it is above 0.01 (x0.99970009 per step:
#   0.74 when learning starts at step 1,000, 0.01 after about 15,350 steps);
# - the networks' first hidden layer is a Keras Dense without activation (linear), relu after; network C is
#   24-36-48-36-24 with its dropout commented out (study2code-a, -b, -c);
# - the reward of the step that ends an episode is -100, and old Gym's done made no difference between the pole
#   falling and the 500-step limit: both are learned as terminal (env.time_limit_terminal) and both get the -100;
# - the stop: the mean of the last 10 training scores above 495, where the logged score is the return - 1 (the
#   -100 replaces the last step's +1, then 100 is added back; a full game logs 499): here the mean of the last 10
#   returns above 496 (judged once 10 episodes have ended; the code took the mean of the first few too, which
#   random play never brings near 496).
# dqnlab's own: PyTorch's default initialisation (Keras: Glorot uniform, He uniform on the output layer), Adam's
# epsilon 1e-8, and the loss on the action taken only (Keras fitted all outputs, the others to their own
# prediction: the same gradient divided by the number of actions, which Adam's normalisation all but cancels).
extends: study2-cartpole
env:
  terminal_reward: -100
  time_limit_terminal: true
net:
  name: study2code-b
agent:
  gamma: 0.99
  target_update: episode
explore:
  schedule: per_step
  start: 1.0
  end: 0.01
  decay: 0.999700089973008
train:
  stop_threshold: 496
  stop_strict: true
  stop_after_episodes: null
  stop_mean_episodes: 10
