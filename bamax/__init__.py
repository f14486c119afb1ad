"""bamax: Backtrack Assisted Multi-Agent Exploration in hexagonal mazes.

The data flows one way: ``hexgrid`` (geometry) -> ``maze`` (generator, file) ->
``world`` (lockstep step rule, maps, metrics) -> ``planner`` / ``explorers`` /
``learner`` -> ``experiments`` (benchmark, lower bound, report, plots).
"""

__version__ = "0.1.0"


def parallel_env(rows, cols, num_agents=4, max_steps=None, render_mode=None):
    """The PettingZoo ``ParallelEnv`` of SPEC section 8 (see :mod:`bamax.env`)."""
    from .env import BamaxParallelEnv

    return BamaxParallelEnv(rows, cols, num_agents=num_agents, max_steps=max_steps, render_mode=render_mode)


def vector_env(num_envs, rows, cols, num_agents=4, max_steps=None, autoreset_mode="next_step", copy=True):
    """``num_envs`` mazes as one batched Gymnasium-style vector env (see :mod:`bamax.vector`)."""
    from .vector import BamaxVectorEnv

    return BamaxVectorEnv(num_envs, rows, cols, num_agents, max_steps, autoreset_mode, copy)


__all__ = ["parallel_env", "vector_env", "__version__"]
