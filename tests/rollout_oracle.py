"""The 0.2 training loop's policy wrappers, kept as test oracles for the compiled hooks.

The training loop now records decisions and forces moves inside the compiled episodes
(``assigned_explorer(record=..., override=...)``); these step-by-step wrappers are what it
did before, and the tests check that the kernel's hooks do the very same.
"""

import numpy as np


class RecordingPolicy:
    """Wraps a policy; records sampled multi-choice decisions ``(maze, step, agent)`` and views."""

    def __init__(self, policy, rng: np.random.Generator, prob: float):
        self.policy, self.rng, self.prob = policy, rng, prob
        self.records: list[tuple[np.ndarray, ...]] = []

    def reset(self, world, keys) -> None:
        self.policy.reset(world, keys)

    def scores(self, world, deciding):
        scores = self.policy.scores(world, deciding)
        self.record(world, deciding, scores)
        return scores

    def record(self, world, deciding, scores) -> None:
        from bamax.explorers.assisted import claimed_choices
        from bamax.features.moves import move_features

        # the moves an agent really has: open unexplored sides no earlier agent claims this step
        actions, _ = claimed_choices(world, scores, deciding)
        cells = world.nbr[world.pos]  # (B, k, 6)
        chosen_cell = np.where(
            actions >= 0, np.take_along_axis(cells, np.maximum(actions, 0)[..., None], -1)[..., 0], -1
        )
        earlier = np.tril(np.ones((world.num_agents, world.num_agents), dtype=bool), -1)  # [i, j]: j < i
        claimed = (cells[:, :, :, None] == chosen_cell[:, None, None, :]) & earlier[None, :, None, :]
        options = world.open_unexplored_sides() & ~claimed.any(-1)
        chosen = deciding & (options.sum(-1) >= 2)
        chosen &= self.rng.random(chosen.shape) < self.prob
        if chosen.any():
            b, i = np.nonzero(chosen)
            self.records.append((b, np.full(b.size, world.t), i, options[b, i], move_features(world, chosen)))


class OverridePolicy:
    """The policy, except that in world row ``r`` at step ``step[r]`` agent ``agent[r]`` plays ``move[r]``."""

    def __init__(self, policy, step: np.ndarray, agent: np.ndarray, move: np.ndarray):
        self.policy, self.step, self.agent, self.move = policy, step, agent, move

    def reset(self, world, keys) -> None:
        self.policy.reset(world, keys)

    def scores(self, world, deciding):
        scores = np.array(self.policy.scores(world, deciding), dtype=np.float64)
        rows = np.arange(world.num_mazes)
        hit = (self.step == world.t) & deciding[rows, self.agent]
        scores[rows[hit], self.agent[hit], self.move[hit]] = np.inf
        return scores
