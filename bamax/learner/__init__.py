"""The BAMAX learner: observation, Q-network, replay buffer, rewards and DQN training."""
