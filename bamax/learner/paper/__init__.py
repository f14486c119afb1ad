"""The paper's DQN system: replay buffer, rewards, and the centralized training loop.

:mod:`~bamax.learner.paper.train` (``bamax train --recipe paper``) trains the Q-network of
:mod:`bamax.models.paper_network` on G10 with one shared replay buffer
(:mod:`~bamax.learner.paper.replay`) and the reward of :mod:`~bamax.learner.paper.rewards`.
"""
