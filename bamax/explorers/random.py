"""``random``: every agent picks one of the six sides uniformly at random each step.

Not a serious explorer: a smoke test for the world, and the worst-case policy for the
stress tests. With ``open_only`` it picks among known open sides only.
"""

from __future__ import annotations

import numpy as np

from bamax.core.rng import tie_keys
from bamax.explorers.base import Explorer


class RandomExplorer(Explorer):
    name = "random"
    own_maps = True  # it reads its own cell's sides only

    def __init__(self, open_only: bool = True):
        self.open_only = open_only

    def act(self, world) -> np.ndarray:
        keys = tie_keys(self.keys, world.t, (world.num_agents, 6))
        if not self.open_only:
            return (keys[..., 0] % np.uint64(6)).astype(np.int64)
        sides = world.open_sides[np.arange(world.num_mazes)[:, None], world.pos]  # own cell: known
        score = np.where(sides, keys >> np.uint64(1), 0)
        return score.argmax(-1)
