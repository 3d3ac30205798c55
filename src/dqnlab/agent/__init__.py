"""The learner: the DQN agent, the target and loss (targets.py), its closed-form MLP gradients, torch's fast ops
with their fallbacks, and the exploration schedules."""
