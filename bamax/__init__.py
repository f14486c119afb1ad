"""bamax: Backtrack Assisted Multi-Agent Exploration in hexagonal mazes.

The data flows one way: ``hexgrid`` (geometry) -> ``shapes`` / ``maze`` / ``families``
(cell masks, generators, file) ->
``world`` (lockstep step rule, maps, metrics) -> ``planner`` / ``explorers`` /
``learner`` -> ``experiments`` (benchmark, lower bound, report, plots).
"""

__version__ = "0.1.0"


def parallel_env(rows, cols, num_agents=4, max_steps=None, render_mode=None, family="paper", shape="rect",
                 mask=None):
    """The PettingZoo ``ParallelEnv`` of SPEC section 8 (see :mod:`bamax.env`) on mazes of
    ``family`` and ``shape`` (or a custom ``mask``, SPEC section 9)."""
    from .env import BamaxParallelEnv

    return BamaxParallelEnv(rows, cols, num_agents=num_agents, max_steps=max_steps, render_mode=render_mode,
                            family=family, shape=shape, mask=mask)


__all__ = ["parallel_env", "__version__"]
