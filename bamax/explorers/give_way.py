"""The give-way rule: agents never block each other forever (shared by every explorer).

Collisions are part of the world (SPEC section 3): a move into a held cell fails. Without a
rule against it two agents facing each other in a corridor, or a finished agent parked on a
cell another wants, would block for good. :func:`give_way` applies, every step and in
compiled episodes alike (:func:`_give_way`):

1. an agent that stays on a cell another agent wants to enter steps aside;
2. agents whose wanted cells form a cycle: the highest-index member that can steps aside;
3. an agent jammed for ``JAM_STEPS`` steps (:class:`JamTracker`) whose wanted cell is held
   steps aside as well.

Stepping aside is a seeded tie draw among free open sides, so it is deterministic.
docs/guarantees.md shows why, with it, every guaranteed method explores every reachable cell.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from bamax.core.rng import tie_keys
from bamax.world.lockstep import step_kernel


# -- the give-way rule (shared by every explorer that moves agents through each other) -----
@step_kernel
def _best_direction(draws, allowed):
    """Direction with the largest tie draw among ``allowed`` (6 bools); -1 if none."""
    best, best_d = np.uint64(0), -1
    for d in range(6):
        if allowed[d] and (best_d < 0 or draws[d] > best):
            best, best_d = draws[d], d
    return best_d


@njit(cache=True)
def _give_way(nbr, open_b, occupied_b, pos_b, active_b, out_b, draws_b, yielded_b, jammed_b):
    """Apply the give-way rule to one maze's chosen moves ``out_b`` (in place).

    ``yielded_b[i]`` is set for each agent that steps aside. In a cycle the members
    try in decreasing index order; the first that has a free cell steps aside.
    A ``jammed_b`` agent (blocked several steps running) whose wanted cell is held
    steps aside too - the last resort when a cycle is walled in by other agents.
    """
    k = pos_b.shape[0]
    if not _anyone_blocked(nbr, occupied_b, pos_b, active_b, out_b):
        return  # the common case, decided without allocating anything
    wanted = np.full(k, -1, dtype=np.int64)
    for i in range(k):
        if active_b[i] and out_b[i] >= 0:
            wanted[i] = nbr[pos_b[i], out_b[i]]
    blocker = np.full(k, -1, dtype=np.int64)
    for i in range(k):
        if wanted[i] < 0:
            continue
        for j in range(k):
            if j != i and pos_b[j] == wanted[i] and active_b[j]:
                blocker[i] = j
    idle_blocks = np.zeros(k, dtype=np.bool_)
    in_cycle = np.zeros(k, dtype=np.bool_)
    for i in range(k):
        j = blocker[i]
        if j < 0:
            continue
        if out_b[j] < 0:
            idle_blocks[j] = True
            continue
        c, steps = j, 0
        while c >= 0 and c != i and steps < k:
            c = blocker[c]
            steps += 1
        in_cycle[i] = c == i
    for g in range(k):
        if idle_blocks[g] or (jammed_b[g] and blocker[g] >= 0):
            _step_aside(g, nbr, open_b, occupied_b, pos_b, out_b, draws_b, wanted, yielded_b)
    done = np.zeros(k, dtype=np.bool_)  # cycles already broken (or tried)
    for top in range(k - 1, -1, -1):
        if not in_cycle[top] or done[top]:
            continue
        members = [top]
        c = blocker[top]
        while c != top:
            members.append(c)
            c = blocker[c]
        for c in members:
            done[c] = True
        members.sort()
        for m in range(len(members) - 1, -1, -1):
            if _step_aside(members[m], nbr, open_b, occupied_b, pos_b, out_b, draws_b, wanted, yielded_b):
                break


@step_kernel
def _anyone_blocked(nbr, occupied_b, pos_b, active_b, out_b):
    """Whether some active agent wants the cell of another active agent (else the rule does nothing).

    Only a wanted cell that is ``occupied_b`` is looked up among the agents: most steps
    nobody's is, and then the answer needs no pass over the other agents."""
    k = pos_b.shape[0]
    for i in range(k):
        if active_b[i] and out_b[i] >= 0:
            wanted = nbr[pos_b[i], out_b[i]]
            if wanted >= 0 and occupied_b[wanted]:
                for j in range(k):
                    if j != i and active_b[j] and pos_b[j] == wanted:
                        return True
    return False


@njit(cache=True)
def _step_aside(g, nbr, open_b, occupied_b, pos_b, out_b, draws_b, wanted, yielded_b):
    """Move agent ``g`` to a free cell, one nobody else wants if possible (by tie draws).

    False if every neighbour is walled or held."""
    k = pos_b.shape[0]
    here = pos_b[g]
    allowed = np.zeros(6, dtype=np.bool_)
    for d in range(6):
        n = nbr[here, d]
        ok = n >= 0 and open_b[here, d] and not occupied_b[n]
        if ok:
            for i in range(k):
                if i != g and wanted[i] == n:
                    ok = False
        allowed[d] = ok
    d = _best_direction(draws_b[g], allowed)
    if d < 0:  # no free cell nobody wants: settle for a free cell someone wants
        for e in range(6):
            n = nbr[here, e]
            allowed[e] = n >= 0 and open_b[here, e] and not occupied_b[n]
        d = _best_direction(draws_b[g], allowed)
    if d < 0:
        return False
    out_b[g] = d
    wanted[g] = nbr[here, d]
    yielded_b[g] = True
    return True


#: Consecutive blocked steps after which an agent counts as jammed (see :func:`give_way`).
JAM_STEPS = 3


def give_way(world, actions: np.ndarray, keys: np.ndarray, jammed: np.ndarray | None = None) -> np.ndarray:
    """``actions`` ``(B, k)`` with the give-way rule applied (a new array).

    1. An agent that stays (finished or idle) on a cell another agent wants to enter
       steps aside. 2. Agents whose wanted cells form a cycle (two facing each other
       in a corridor, three in a triangle): the highest-index member that can steps
       aside. Stepping aside = moving through an open side of one's own cell into a
       cell that is neither occupied nor wanted by another agent this step (failing
       that, any free cell), chosen by the largest ``tie_keys(keys, world.t, (k, 6))``
       draw; nobody moves if every neighbour is walled or held. Failed agents never move.
       3. A ``jammed`` ``(B, k)`` agent
       (its moves failed ``JAM_STEPS`` steps running, see :class:`JamTracker`) whose
       wanted cell is held steps aside as well: a cycle walled in by other agents
       cannot step aside itself, but the seeded side-steps around it free a cell.
    """
    out = np.array(actions, dtype=np.int64).reshape(world.num_mazes, world.num_agents)
    draws = tie_keys(np.asarray(keys, dtype=np.uint64), world.t, (world.num_agents, 6))
    if jammed is None:
        jammed = np.zeros(out.shape, dtype=bool)
    _give_way_batch(world.nbr, world.open_sides, world.occupied, world.pos, world.active, out, draws, jammed)
    return out


class JamTracker:
    """Counts each agent's consecutive failed moves; ``jammed`` after ``JAM_STEPS``."""

    def __init__(self, shape):
        self.streak = np.zeros(shape, dtype=np.int64)

    def update(self, collided: np.ndarray) -> None:
        self.streak = np.where(collided, self.streak + 1, 0)

    @property
    def jammed(self) -> np.ndarray:
        return self.streak >= JAM_STEPS


@njit(cache=True)
def _give_way_batch(nbr, open_sides, occupied, pos, active, out, draws, jammed):
    yielded = np.zeros(pos.shape[1], dtype=np.bool_)
    for b in range(pos.shape[0]):
        _give_way(nbr, open_sides[b], occupied[b], pos[b], active[b], out[b], draws[b], yielded, jammed[b])
