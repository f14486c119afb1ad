"""Training the learned explorers; it plays them through the explorers and the runner.

- :mod:`~bamax.learner.recipes`: ``bamax train`` - the ``bamax`` recipe (default) or ``paper``;
- :mod:`~bamax.learner.rollouts`: the move scorer of ``bamax``, fit on rollouts of its own choices;
- :mod:`~bamax.learner.paper`: the paper's DQN (replay buffer, rewards, training loop);
- :mod:`~bamax.learner.config`: what both recipes share (``--set FIELD=VALUE``).

What a trained policy runs at inference (observations, networks, checkpoints) lives below the
explorers, in :mod:`bamax.features` and :mod:`bamax.models`.
"""
