"""``pocket``: the pocket-first rule, the strongest fixed rule this project knows.

An agent with several open sides onto unexplored cells takes the one whose cell has the
**fewest unexplored cells around it** - the isolated pocket first, so nobody has to come
back for it later (Warnsdorff's rule for knight's tours, applied to coverage). Ties go to
the two-step look-ahead: the candidate whose own unexplored neighbour has the fewest
unexplored cells around it once the candidate is explored (Pohl's tie-break of
Warnsdorff's rule), then to the seeded tie draw. Measured on the 100 G10/G20/G40
validation mazes the look-ahead is worth 0.9 / 2.0 steps over the one-step rule at
G10 / G20 (docs/learner.md), so ``pocket`` uses it.

``pocket`` is :class:`~bamax.explorers.assisted.AssistedExplorer` with this rule as the
policy: the same backtrack assistance (A* to the nearest unexplored cell), stuck,
give-way and convoy rules as ``nearest-frontier`` and ``bamax-paper`` (SPEC section 5).
Only the known state is read: which cells are explored (the walls of an unexplored
cell are unknown, so every in-grid neighbour of a candidate counts).

The rule also exists compiled (``compiled_rule``): ``pocket`` plays whole episodes in one
kernel call (:mod:`bamax.explorers.frontier_episodes`), with the same results as the
numpy rule step by step (``tests/test_frontier_episodes.py``).
"""

from __future__ import annotations

import numpy as np

from bamax.explorers.assigned_episodes import POCKET_ONE_STEP, POCKET_RULE, Scorer, rule_scorer
from bamax.explorers.assisted import AssistedExplorer, _SeededPolicy
from bamax.explorers.frontier_episodes import POCKET, POCKET_LOOKAHEAD
from bamax.features.moves import NOTHING_AHEAD, lookahead_values, pocket_counts
from bamax.world.lockstep import STAY


class pocket_policy(_SeededPolicy):
    """The pocket-first rule: fewest unexplored cells around, then look-ahead, then tie draw."""

    def __init__(self, lookahead: bool = True):
        self.lookahead = lookahead

    @property
    def compiled_rule(self) -> int:  # type: ignore[override]  # read-only: follows lookahead
        return POCKET_LOOKAHEAD if self.lookahead else POCKET

    @property
    def compiled_scorer(self) -> Scorer:  # type: ignore[override]  # read-only: follows lookahead
        """``pocket-assigned``'s scorer in compiled episodes (its ``scores``)."""
        return rule_scorer(POCKET_RULE if self.lookahead else POCKET_ONE_STEP)

    def rank(self, world) -> np.ndarray:
        """``(B, k, 6)`` int: lower is better (pocket count, then look-ahead); with a finite
        communication range each agent's row counts on its own map (``World.as_seen_by``)."""
        if getattr(world, "known", None) is None:
            return self._rank(world)
        return np.stack([self._rank(world.as_seen_by(i))[:, i] for i in range(world.num_agents)], 1)

    def _rank(self, world) -> np.ndarray:
        rank = pocket_counts(world) * (NOTHING_AHEAD + 1)
        return rank + lookahead_values(world) if self.lookahead else rank

    def scores(self, world, deciding: np.ndarray) -> np.ndarray:
        """``(B, k, 6)`` float: minus the rank, plus the tie draw in [0, 0.5)."""
        draws = (self.draws(world) >> np.uint64(11)).astype(np.float64) / float(1 << 54)
        return draws - self.rank(world)

    def __call__(self, world, deciding: np.ndarray) -> np.ndarray:
        sides = world.open_unexplored_sides()
        rank = self.rank(world)
        # largest score wins: fewest-first rank in the high bits, the tie draw below
        score = (np.uint64(64) - rank.astype(np.uint64)) << np.uint64(56)
        score = np.where(sides, score | (self.draws(world) >> np.uint64(8)), np.uint64(0))
        return np.where(sides.any(-1), score.argmax(-1), STAY)


class PocketExplorer(AssistedExplorer):
    """``pocket``: the pocket-first rule with the paper's backtrack assistance."""

    name = "pocket"
    compiled_code = "frontier_episodes"
    own_maps = True  # every rule reads the agent's own map (docs/conditions.md)

    def __init__(self, lookahead: bool = True, **options):
        super().__init__(pocket_policy(lookahead), **options)


__all__ = ["PocketExplorer", "pocket_policy"]
