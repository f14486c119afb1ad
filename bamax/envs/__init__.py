"""Environments for people who train their own policies, and their integrations.

- :mod:`~bamax.envs.pettingzoo_env`: the PettingZoo ``ParallelEnv`` (``bamax.parallel_env``) and
  its AEC form - agents, spaces, rewards and termination in its docstring;
- :mod:`~bamax.envs.gym_env`: ``bamax/Explore-v0``, one learner with classical teammates;
- :mod:`~bamax.envs.vector_env`: many mazes as one batched vector env (``bamax.vector_env``);
- :mod:`~bamax.envs.observations`: the observation modes (``dict``, ``image``, ``ego``, ``paper``);
- :mod:`~bamax.envs.sb3`: Stable-Baselines3 (the ``[sb3]`` extra);
- :mod:`~bamax.envs.evaluate`: a policy against the built-in methods on held-out mazes.
"""
