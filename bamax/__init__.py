"""bamax: Backtrack Assisted Multi-Agent Exploration in hexagonal mazes.

The data flows one way, through layers that import only downward (docs/architecture.md):
``core`` -> ``maze`` (geometry, shapes, families, the generator, the file) -> ``world``
(lockstep step rule, maps, metrics, episode files) -> ``viz`` -> ``search`` -> ``features`` ->
``models`` -> ``explorers`` -> ``runner`` -> ``envs`` -> ``learner`` -> ``experiments``
(benchmark, lower bound, report, plots) -> ``cli``.

For people who train their own policies: :func:`parallel_env` (PettingZoo),
:func:`aec_env`, :func:`vector_env`, the Gymnasium env ``bamax/Explore-v0`` (registered by
``import bamax``, or as Gymnasium is first imported after it) and :mod:`bamax.envs.sb3`
(Stable-Baselines3, the ``[sb3]`` extra). Bad input raises
:class:`BamaxError` (a ``ValueError``).
"""

from bamax.core.errors import BamaxError

__version__ = "0.2.0"


def parallel_env(
    rows,
    cols,
    num_agents=4,
    max_steps=None,
    render_mode=None,
    obs_type="dict",
    max_cycles=None,
    family="paper",
    shape="rect",
    mask=None,
    stall=0.0,
    comm_range="inf",
):
    """The PettingZoo ``ParallelEnv`` (see :mod:`bamax.envs.pettingzoo_env` for agents, spaces, rewards) on mazes
    of ``family`` and ``shape`` (or a custom ``mask``: a cell grid, 1 = the cell exists); ``stall``: the
    probability that a chosen move is not executed; ``comm_range``: an integer ``R >= 0`` gives every agent
    its own map, merged with the agents within ``R`` (SPEC section 10; ``"inf"``: the one shared map)."""
    from bamax.envs.pettingzoo_env import BamaxParallelEnv

    return BamaxParallelEnv(
        rows,
        cols,
        num_agents=num_agents,
        max_steps=max_steps,
        render_mode=render_mode,
        obs_type=obs_type,
        max_cycles=max_cycles,
        family=family,
        shape=shape,
        mask=mask,
        stall=stall,
        comm_range=comm_range,
    )


def vector_env(
    num_envs,
    rows,
    cols,
    num_agents=4,
    max_steps=None,
    autoreset_mode="next_step",
    copy=True,
    obs_type="dict",
    stall=0.0,
    comm_range="inf",
):
    """``num_envs`` mazes as one batched Gymnasium-style vector env (see :mod:`bamax.envs.vector_env`)."""
    from bamax.envs.vector_env import BamaxVectorEnv

    return BamaxVectorEnv(
        num_envs, rows, cols, num_agents, max_steps, autoreset_mode, copy, obs_type, stall, comm_range
    )


def aec_env(rows, cols, **kwargs):
    """The same env in PettingZoo's AEC (turn-by-turn) form; keyword arguments as :func:`parallel_env`."""
    from bamax.envs.pettingzoo_env import env

    return env(rows, cols, **kwargs)


def _register_gymnasium_env() -> None:
    """``gymnasium.make("bamax/Explore-v0", size=10)`` works after ``import bamax``."""
    import gymnasium

    if "bamax/Explore-v0" not in gymnasium.registry:
        gymnasium.register(id="bamax/Explore-v0", entry_point="bamax.envs.gym_env:ExploreEnv")


class _RegisterOnGymnasiumImport:
    """Registers the env the moment Gymnasium is imported, so ``import bamax`` itself stays cheap.

    Importing Gymnasium costs a quarter of a second, which every ``bamax`` command would pay
    though only the environments use it. This finder sees the first ``import gymnasium``
    (after ``import bamax``), lets the normal import run, then registers ``bamax/Explore-v0``.
    """

    def find_spec(self, name, path=None, target=None):
        if name != "gymnasium":
            return None
        import importlib.machinery
        import sys

        sys.meta_path.remove(self)  # find the real module, once
        spec = importlib.machinery.PathFinder.find_spec(name, path)
        if spec is None or spec.loader is None:
            return spec
        loader = spec.loader
        run = loader.exec_module

        def exec_module(module):
            run(module)
            _register_gymnasium_env()

        loader.exec_module = exec_module
        return spec


def _register_when_gymnasium_is_imported() -> None:
    import sys

    if "gymnasium" in sys.modules:
        _register_gymnasium_env()
    else:
        sys.meta_path.insert(0, _RegisterOnGymnasiumImport())


_register_when_gymnasium_is_imported()

__all__ = ["BamaxError", "parallel_env", "aec_env", "vector_env", "__version__"]
