"""Experiments: everything that runs many episodes and reports on them.

- :mod:`~bamax.experiments.episode`: ``bamax episode`` (one episode, its file and pictures);
- :mod:`~bamax.experiments.benchmark`: ``bamax benchmark`` (the sweep, resume, merge, shards, Ray);
- :mod:`~bamax.experiments.generalise`: ``bamax generalise`` (families x team sizes);
- :mod:`~bamax.experiments.conditions`: ``bamax conditions`` (every method x communication
  range x stall probability, SPEC section 10);
- :mod:`~bamax.experiments.report` / :mod:`~bamax.experiments.plots`: tables with confidence
  intervals, coverage and team-size plots;
- :mod:`~bamax.experiments.lower_bound`: the per-episode lower bound of the tables;
- :mod:`~bamax.experiments.ray_runner`, :mod:`~bamax.experiments.train_seeds`,
  :mod:`~bamax.experiments.stress`: sweeps past one machine, seeds in parallel, the stress test.
"""
