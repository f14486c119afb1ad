"""Reward functions, selected by name (``bamax train --reward NAME``).

Each takes the world *after* a step plus that step's :class:`~bamax.world.StepInfo` and
returns ``(B, k) float32``: what each agent earned in the step.

``paper`` -- exactly the paper's ``r = r_immediate + r_surrounding``:
    ``r_immediate = max(50, explored - unexplored)`` for a valid move (counts over the
    whole map after the move), ``-20`` for a collision (wall or agent);
    ``r_surrounding`` = number of unexplored cells among the six neighbours of the agent's
    cell after the step. An agent that stayed (``STAY``: finished, failed) gets 0.
    Note it pays at least 50 for *any* valid move, new cell or not, so on its own it
    rewards long episodes rather than short ones.

``team`` -- this project's alternative, whose return is the episode's speed:
    every agent gets ``(cells newly explored by the whole team in this step) - 1``.
    Summed over an episode that is ``N - N_0 - T`` (cells, starts, steps), so maximising
    it (undiscounted) is minimising the simulation steps ``T``; the team term makes the
    agents share credit (an agent that leaves a cell for another gains as much), and
    ``-5`` more for a collision discourages bumping.

``pocket`` -- the paper's reward with the sign of ``r_surrounding`` flipped:
    ``r_immediate - (unexplored cells among the six neighbours after the step)``. The
    paper's term pays for stepping next to *many* unexplored cells; measured as fixed
    rules, the opposite ("enter the neighbour with the fewest unexplored cells around it:
    clear isolated pockets first, so nobody has to come back for them") is the better
    one (docs/learner.md). This credits exactly that choice, in the paper's form.
"""

from __future__ import annotations

import numpy as np

COLLISION_PENALTY = -20.0
MIN_VALID_REWARD = 50.0
TEAM_STEP_COST = 1.0
TEAM_COLLISION_COST = 5.0


def unexplored_neighbours(world) -> np.ndarray:
    """``(B, k)``: how many in-grid neighbours of each agent's cell are unexplored."""
    nbr = world.nbr[world.pos]  # (B, k, 6)
    inside = nbr >= 0
    b_index = np.arange(world.num_mazes)[:, None, None]
    explored = world.explored[b_index, np.where(inside, nbr, 0)]
    return (inside & ~explored).sum(-1)


def paper_reward(world, info) -> np.ndarray:
    explored = world.explored_count.astype(np.float32)
    unexplored = world.num_cells - explored
    valid = np.maximum(MIN_VALID_REWARD, explored - unexplored)[:, None]
    immediate = np.where(info.moved, valid, np.where(info.collided, COLLISION_PENALTY, 0.0))
    return (immediate + unexplored_neighbours(world)).astype(np.float32)


def pocket_reward(world, info) -> np.ndarray:
    explored = world.explored_count.astype(np.float32)
    unexplored = world.num_cells - explored
    valid = np.maximum(MIN_VALID_REWARD, explored - unexplored)[:, None]
    immediate = np.where(info.moved, valid, np.where(info.collided, COLLISION_PENALTY, 0.0))
    return (immediate - unexplored_neighbours(world)).astype(np.float32)


def team_reward(world, info) -> np.ndarray:
    new_cells = info.new_cell.sum(1, keepdims=True).astype(np.float32)
    reward = np.broadcast_to(new_cells - TEAM_STEP_COST, info.moved.shape)
    return (reward - TEAM_COLLISION_COST * info.collided).astype(np.float32)


REWARDS = {"paper": paper_reward, "team": team_reward, "pocket": pocket_reward}


def get_reward(name: str):
    from bamax.core.errors import BamaxError

    if name not in REWARDS:
        raise BamaxError(f"unknown reward {name!r}; choose from: {', '.join(REWARDS)}")
    return REWARDS[name]
