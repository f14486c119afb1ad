"""The exploration world: many mazes of one shape stepped in lockstep (SPEC sections 3-4).

Every array has a leading maze axis ``B``; cells are flat indices (``hexgrid``).
One :meth:`World.step` moves the ``k`` agents of all ``B`` mazes: agents act in index
order ``0..k-1`` (the paper's loop over agents), vectorised across mazes. A move
succeeds when the side is open and the target cell is free *at that moment*;
otherwise the agent stays and one collision is counted.

State kept per maze:

=================  ===============  ==============================================
name               shape            meaning
=================  ===============  ==============================================
``pos``            ``(B, k)``       each agent's cell
``explored``       ``(B, N)``       shared map: cells any agent has stood on
``visited``        ``(B, k, N)``    private maps: cells this agent has stood on
``occupied``       ``(B, N)``       cells holding an agent now
``exists``         ``(B, N)``       the maze's shape: cells that exist (SPEC section 9)
``open_sides``     ``(B, N, 6)``    the true maze (never shown to explorers whole)
``known_open``     ``(B, N, 6)``    open sides revealed so far (sides of explored cells)
=================  ===============  ==============================================

**Shapes.** ``N`` (``num_cells``) is the bounding grid's ``rows * cols``, the length of every
per-cell array; ``cell_counts`` ``(B,)`` is each maze's number of existing cells. A
missing cell is walled all round, so no agent ever enters it; it is never explored and
coverage, completion and ``unreachable_cells`` count existing cells only.

An action is a direction ``0..5`` or ``STAY`` (-1: no move, not a collision; used by
finished explorers). Actions of finished mazes and failed agents are ignored.

**Agent failures.** ``fail_at[b, i] = t`` makes agent ``i`` fail at step ``t``: it does
not act in step ``t`` or after, and stays on its cell as an obstacle. A failed agent can
cut the maze: the cells the survivors can still reach (``reachable``, through open sides
of the true maze, never through a failed agent's cell) are recomputed at each failure,
and the episode ends as soon as every reachable cell is explored. Each maze records why
it ended (``end_reason``): ``complete`` (every cell explored; ``completed`` is true),
``unreachable`` (every cell the survivors can reach is explored, the rest is cut off by
failed agents; ``completed`` is false) or ``cap`` (``max_steps`` reached first).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from .errors import BamaxError
from .hexgrid import neighbour_table, to_rowcol
from .maze import Maze, check_agents

STAY = -1
NEVER = np.iinfo(np.int64).max
END_REASONS = ("running", "complete", "unreachable", "cap")


@dataclass
class StepInfo:
    """What happened to each agent in one step; all arrays are ``(B, k)`` bool."""

    moved: np.ndarray
    collided: np.ndarray
    new_cell: np.ndarray  # moved into a cell nobody had explored


class World:
    """``B`` mazes of one shape with ``k`` agents each, stepped in lockstep."""

    def __init__(
        self,
        mazes: Sequence[Maze],
        starts: np.ndarray,
        max_steps: int | None = None,
        record: bool = False,
        fail_at: np.ndarray | None = None,
    ):
        if not mazes:
            raise BamaxError("a world needs at least one maze")
        self.mazes = list(mazes)
        self.rows, self.cols = mazes[0].rows, mazes[0].cols
        if any((m.rows, m.cols) != (self.rows, self.cols) for m in mazes):
            raise BamaxError("all mazes of one world must have the same shape")
        self.num_cells = n = self.rows * self.cols
        starts = np.asarray(starts, dtype=np.int64).reshape(len(mazes), -1)
        self.num_mazes, self.num_agents = b, k = starts.shape
        self.exists = np.stack([m.exists for m in mazes])
        self.cell_counts = self.exists.sum(1)
        check_agents(k, int(self.cell_counts.min()))
        if (starts < 0).any() or (starts >= n).any():
            raise BamaxError("start cells must lie inside the grid")
        if not np.take_along_axis(self.exists, starts, 1).all():
            raise BamaxError("start cells must be cells of the maze's shape")
        if any(len(set(row.tolist())) != k for row in starts):
            raise BamaxError("start cells of one maze must be distinct")
        self.max_steps = 4 * n if max_steps is None else int(max_steps)
        if self.max_steps < 1:
            raise BamaxError(f"max_steps must be positive, got {max_steps}")
        self.nbr = neighbour_table(self.rows, self.cols)
        self.open_sides = np.stack([m.open_sides for m in mazes])
        self._open_flat = self.open_sides.reshape(-1)
        self._maze_offset = np.arange(b, dtype=np.int64) * n  # flat (maze, cell) index base
        self.starts = starts.copy()
        self.pos = starts.copy()
        self.explored = np.zeros((b, n), dtype=bool)
        self.occupied = np.zeros((b, n), dtype=bool)
        self.visited = np.zeros((b, k, n), dtype=bool)
        rows_b = np.arange(b)[:, None]
        self.explored[rows_b, starts] = True
        self.occupied[rows_b, starts] = True
        self.visited[rows_b, np.arange(k)[None, :], starts] = True
        self.explored_count = self.explored.sum(1)
        self.failed = np.zeros((b, k), dtype=bool)
        self.fail_at = np.full((b, k), NEVER, dtype=np.int64)
        if fail_at is not None:
            self.fail_at[:] = np.asarray(fail_at, dtype=np.int64).reshape(b, k)
        self.reachable = self.exists.copy()
        self.reachable_count = self.cell_counts.astype(np.int64)
        self.end_reason = np.zeros(b, dtype=np.int8)  # index into END_REASONS
        self.t = 0
        self.done = np.zeros(b, dtype=bool)
        self.completed = np.zeros(b, dtype=bool)
        self.steps = np.zeros(b, dtype=np.int64)
        self.collisions = np.zeros((b, k), dtype=np.int64)
        self.backtrack_moves = np.zeros((b, k), dtype=np.int64)
        self.backtracks = np.zeros((b, k), dtype=np.int64)
        self._in_trip = np.zeros((b, k), dtype=bool)
        self.coverage = [self.explored_count.copy()]
        self.history = [self.pos.copy()] if record else None
        self._apply_failures()
        self._finish_if_complete()

    # -- construction helpers ----------------------------------------------------------
    @classmethod
    def from_seeds(
        cls, rows: int, cols: int, seeds: Sequence[int], num_agents: int,
        family: str = "paper", shape: str = "rect", mask: np.ndarray | None = None, **kwargs
    ) -> World:
        """The mazes and starts of ``seeds`` (SPEC: a pure function of family, shape, rows,
        cols, seed, k; ``mask`` a custom shape)."""
        from .families import make_generator

        generator = make_generator(family, rows, cols, shape, mask)
        mazes = [generator(s) for s in seeds]
        return cls.from_mazes(mazes, num_agents, **kwargs)

    @classmethod
    def from_mazes(cls, mazes: Sequence[Maze], num_agents: int, **kwargs) -> World:
        """Worlds on given mazes, starts drawn from each maze's seed (0 if it has none)."""
        starts = np.stack([m.starts(num_agents) for m in mazes])
        return cls(mazes, starts, **kwargs)

    # -- views -------------------------------------------------------------------------
    @property
    def known_open(self) -> np.ndarray:
        """``(B, N, 6)``: sides known to be open (a cell's sides are seen when stood on)."""
        return self.open_sides & self.explored[:, :, None]

    @property
    def active(self) -> np.ndarray:
        """``(B, k)``: agents that still act (maze not finished, agent not failed)."""
        return ~self.done[:, None] & ~self.failed

    def own_open_sides(self) -> np.ndarray:
        """``(B, k, 6)``: open sides of each agent's cell (explored, so known to it)."""
        return self.open_sides[np.arange(self.num_mazes)[:, None], self.pos]

    def open_unexplored_sides(self) -> np.ndarray:
        """``(B, k, 6)``: open sides of each agent's cell that lead to an unexplored cell."""
        rows = np.arange(self.num_mazes)[:, None, None]
        behind = self.explored[rows, np.maximum(self.nbr[self.pos], 0)]
        return self.own_open_sides() & ~behind  # open sides never face outside the grid

    def failed_cells(self) -> np.ndarray | None:
        """``(B, N)`` cells of failed agents (permanent obstacles); None while nobody failed."""
        if not self.failed.any():
            return None
        cells = np.zeros((self.num_mazes, self.num_cells), dtype=bool)
        b, i = np.nonzero(self.failed)
        cells[b, self.pos[b, i]] = True
        return cells

    # -- the step rule -----------------------------------------------------------------
    def step(self, actions: np.ndarray) -> StepInfo:
        """Advance every unfinished maze by one simulation step (SPEC section 3)."""
        actions = np.asarray(actions).reshape(self.num_mazes, self.num_agents)
        acting = self.active & (actions >= 0)
        if ((actions > 5) | (actions < STAY)).any():
            raise BamaxError("actions must be directions 0..5 or STAY (-1)")
        self.t += 1
        if self._apply_failures():
            acting &= ~self.failed
        b, k = self.num_mazes, self.num_agents
        moved = np.zeros((b, k), dtype=bool)
        new_cell = np.zeros((b, k), dtype=bool)
        occupied = self.occupied.reshape(-1)
        explored = self.explored.reshape(-1)
        visited = self.visited.reshape(b * k, -1)
        agent_rows = np.arange(b) * k
        for i in range(k):
            wants = acting[:, i]
            direction = np.where(wants, actions[:, i], 0)
            here = self.pos[:, i]
            there = self.nbr[here, direction]
            side_open = self._open_flat[((self._maze_offset + here) * 6) + direction] & wants
            target = self._maze_offset + np.where(side_open, there, here)
            ok = side_open & ~occupied[target]
            new_pos = np.where(ok, there, here)
            flat_new = self._maze_offset + new_pos
            was_explored = explored[flat_new]
            occupied[self._maze_offset + here] = False
            occupied[flat_new] = True
            explored[flat_new] = True
            visited[agent_rows + i, new_pos] = True
            self.pos[:, i] = new_pos
            moved[:, i] = ok
            new_cell[:, i] = ok & ~was_explored
            self._count_backtracking(i, ok, was_explored)
        collided = acting & ~moved
        self.collisions += collided
        self.explored_count += new_cell.sum(1)
        self.coverage.append(self.explored_count.copy())
        if self.history is not None:
            self.history.append(self.pos.copy())
        self._finish_if_complete()
        return StepInfo(moved, collided, new_cell)

    def _count_backtracking(self, i: int, ok: np.ndarray, was_explored: np.ndarray) -> None:
        """A backtrack trip is a maximal run of an agent's moves into explored cells."""
        into_explored = ok & was_explored
        self.backtrack_moves[:, i] += into_explored
        self.backtracks[:, i] += into_explored & ~self._in_trip[:, i]
        self._in_trip[:, i] = np.where(ok, was_explored, self._in_trip[:, i])

    def _finish_if_complete(self) -> None:
        running = ~self.done
        complete = running & (self.explored_count == self.cell_counts)
        cut_off = running & ~complete & (self._explored_reachable() == self.reachable_count)
        capped = running & ~complete & ~cut_off & (self.t >= self.max_steps)
        ended = complete | cut_off | capped
        self.completed |= complete
        self.steps[ended] = self.t
        self.done |= ended
        for reason, mask in (("complete", complete), ("unreachable", cut_off), ("cap", capped)):
            self.end_reason[mask] = END_REASONS.index(reason)

    def _explored_reachable(self) -> np.ndarray:
        if (self.reachable_count == self.cell_counts).all():
            return self.explored_count
        return (self.explored & self.reachable).sum(1)

    # -- failures ----------------------------------------------------------------------
    def _apply_failures(self) -> bool:
        """Fail the agents scheduled for this step; recompute what survivors can reach."""
        due = (self.fail_at <= self.t) & ~self.failed & ~self.done[:, None]
        if not due.any():
            return False
        self.fail_agents(due)
        return True

    def fail_agents(self, mask: np.ndarray) -> None:
        """Mark agents ``(B, k)`` as failed: from now on they stay put as obstacles."""
        mask = np.asarray(mask, dtype=bool).reshape(self.num_mazes, self.num_agents)
        self.failed |= mask
        for b in np.nonzero(mask.any(1))[0]:
            self.reachable[b] = self._reachable_cells(b)
            self.reachable_count[b] = self.reachable[b].sum()

    def _reachable_cells(self, b: int) -> np.ndarray:
        """Cells a surviving agent of maze ``b`` can still stand on (failed agents block)."""
        n = self.num_cells
        blocked = np.zeros(n, dtype=bool)
        blocked[self.pos[b][self.failed[b]]] = True
        cells, dirs = np.nonzero(self.open_sides[b])
        other = self.nbr[cells, dirs]
        keep = ~blocked[cells] & ~blocked[other]
        graph = coo_matrix((np.ones(keep.sum()), (cells[keep], other[keep])), shape=(n, n))
        _, label = connected_components(graph, directed=False)
        survivors = self.pos[b][~self.failed[b]]
        reachable = np.isin(label, label[survivors]) & ~blocked
        # Cells explored before the failure stay explored; they count as reached.
        return reachable | self.explored[b]

    # -- results -----------------------------------------------------------------------
    def metrics(self, maze: int) -> dict:
        """SPEC section 4's metrics of one maze's episode."""
        steps = int(self.steps[maze]) if self.done[maze] else self.t
        return {
            "steps": steps,
            "completed": bool(self.completed[maze]),
            "backtracks": int(self.backtracks[maze].sum()),
            "backtrack_moves": int(self.backtrack_moves[maze].sum()),
            "collisions": int(self.collisions[maze].sum()),
            "coverage": [int(c[maze]) for c in self.coverage[: steps + 1]],
            "end_reason": END_REASONS[self.end_reason[maze]],
            "unreachable_cells": int(self.cell_counts[maze] - self.reachable_count[maze]),
        }

    def positions(self, maze: int) -> list:
        """``positions[t][i] = [row, col]`` of agent ``i`` after step ``t`` (needs ``record``)."""
        if self.history is None:
            raise BamaxError("this world was not recording positions (record=True)")
        steps = self.metrics(maze)["steps"]
        cells = np.stack([h[maze] for h in self.history[: steps + 1]])
        return to_rowcol(cells, self.cols).tolist()
