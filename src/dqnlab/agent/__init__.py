"""The learner: the DQN agent, its closed-form MLP gradients and the exploration schedules."""
