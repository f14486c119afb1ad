"""The world: many mazes stepped in lockstep, the agents' maps and metrics, and episode files.

- :mod:`~bamax.world.lockstep`: :class:`World` (SPEC sections 3-4: the step rule, shared and
  private maps, collisions, failures, coverage) and the compiled move loop every compiled
  episode kernel shares (``step_kernel``, ``step_maze``, ``run_compiled``);
- :mod:`~bamax.world.episode_file`: the ``bamax-episode/1`` record of one episode, and the
  checker that replays it against its maze.
"""

from bamax.world.lockstep import STAY, StepInfo, World

__all__ = ["STAY", "StepInfo", "World"]
