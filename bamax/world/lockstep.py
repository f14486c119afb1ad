"""The exploration world: many mazes of one shape stepped in lockstep (SPEC sections 3-4).

Every array has a leading maze axis ``B``; cells are flat indices (``hexgrid``).
One :meth:`World.step` moves the ``k`` agents of all ``B`` mazes: agents act in index
order ``0..k-1`` (the paper's loop over agents), in a compiled loop over mazes and agents
(``move_agents``). Explorers with compiled decisions play whole episodes through
``run_compiled`` / ``step_maze``, the same move loop, without a Python call per step. A move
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
``known``          ``(B, k, N)``    each agent's own map (finite ``comm_range`` only; else None)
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

**Unreliable moves** (SPEC section 10). With ``stall=P`` each chosen move is, with
probability ``P``, not executed: at agent ``i``'s turn in step ``t`` (in index order, just
before it would move) the draw of ``is_stalled`` decides; a stalled agent stays on its cell
(still occupied for the agents after it), which counts in ``stalls``, not in
``collisions``. The draw is a pure function of the maze's stall key
(:func:`bamax.core.rng.stall_keys` of ``(run seed, maze seed)``), ``t``, ``k`` and ``i``, so
``World.step`` and every compiled episode make the same draws and no tie-break stream
changes. Only a chosen move (a direction of an active agent) can stall; ``P = 0`` draws
nothing (today's world, bit for bit). The per-maze row ``stall_rows[b]`` (uint64) holds the
threshold (:func:`bamax.core.rng.stall_cut`), the mixed key and each agent's stall count:
one array that the move loop takes, whatever the path.

**Communication range** (SPEC section 10). With ``comm_range=R`` finite each agent holds
its own map, ``known`` ``(B, k, N)``: the cells it knows are explored (standing on a cell
adds it; the sides it knows are the sides of those cells, so the cells are the whole map).
At the end of every step (and once at the start, step 0) the surviving agents of each
running maze are grouped by "hex distance <= R", closed transitively (``merge_maps``:
union-find over the agents, compiled), and every group's members then hold the union of
their maps. ``R = 0`` groups no two agents (distinct cells). Explorers act on the maps as
they were after the previous step. ``known_by_all`` ``(B,)`` is the first step after which
every surviving agent's map holds every reachable cell (-1: not yet). With ``record``, the
step's groups are kept (``merge_labels``: per step a ``(B, k)`` int16 row, each agent's
group named by its smallest member, -1 for a failed agent or a finished maze; ``group_of``
holds the last merge's row).
With ``comm_range="inf"`` (the default) none of this exists: ``known`` is None and every
agent reads the one shared map ``explored``, the paper's world bit for bit.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit

from bamax.core.conditions import UNLIMITED_RANGE, check_comm_range, check_stall
from bamax.core.errors import BamaxError
from bamax.core.rng import splitmix64, stall_cut, stall_keys, tie_draw
from bamax.maze.hexgrid import cube_coords, neighbour_table, to_rowcol
from bamax.maze.types import Maze, check_agents

STAY = -1
#: Decorator of the functions compiled episodes call every step: numba does not count
#: references to their array arguments (that cost more than their work); they allocate nothing.
step_kernel = njit(cache=True, _nrt=False)  # type: ignore[call-overload]  # _nrt is valid at runtime, not in the stubs
NEVER = np.iinfo(np.int64).max
END_REASONS = ("running", "complete", "unreachable", "cap")
#: Columns of ``World.stall_rows``: the threshold, the mixed key, then one count per agent.
STALL_CUT, STALL_KEY, STALL_COUNTS = 0, 1, 2


@dataclass
class StepInfo:
    """What happened to each agent in one step; all arrays are ``(B, k)`` bool."""

    moved: np.ndarray
    collided: np.ndarray
    new_cell: np.ndarray  # moved into a cell nobody had explored
    stalled: np.ndarray | None = None  # chose a move that was not executed (``stall``); None: none can


class World:
    """``B`` mazes of one shape with ``k`` agents each, stepped in lockstep."""

    def __init__(
        self,
        mazes: Sequence[Maze],
        starts: np.ndarray,
        max_steps: int | None = None,
        record: bool = False,
        fail_at: np.ndarray | None = None,
        stall: float = 0.0,
        stall_keys: np.ndarray | None = None,
        comm_range: int | str = UNLIMITED_RANGE,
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
        ordered = np.sort(starts, axis=1)
        if (ordered[:, 1:] == ordered[:, :-1]).any():
            raise BamaxError("start cells of one maze must be distinct")
        self.max_steps = 4 * n if max_steps is None else int(max_steps)
        if self.max_steps < 1:
            raise BamaxError(f"max_steps must be positive, got {max_steps}")
        self.nbr = neighbour_table(self.rows, self.cols)
        self.open_sides = np.stack([m.open_sides for m in mazes])
        self.starts = starts.copy()
        self.pos = starts.copy()
        self.explored = np.zeros((b, n), dtype=bool)
        self.occupied = np.zeros((b, n), dtype=bool)
        self.visited = np.zeros((b, k, n), dtype=bool)
        rows_b = np.arange(b)[:, None]
        self.explored[rows_b, starts] = True
        self.occupied[rows_b, starts] = True
        self.visited[rows_b, np.arange(k)[None, :], starts] = True
        self.explored_count = np.full(b, k, dtype=np.int64)  # the k distinct start cells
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
        self.coverage = CoverageRows(self.explored_count.copy())
        self.history = [self.pos.copy()] if record else None
        self._start_stalls(stall, stall_keys)
        self._start_maps(comm_range, record)
        self._apply_failures()
        self._merge()
        self._finish_if_complete()

    def _start_maps(self, comm_range: object, record: bool) -> None:
        """Per-agent maps for a finite ``comm_range`` (nothing at all for ``inf``)."""
        self.comm_range = check_comm_range(comm_range)
        self.shared_map = self.comm_range == UNLIMITED_RANGE
        self.known: np.ndarray | None = None
        self.known_by_all: np.ndarray | None = None
        self.merge_labels: list[np.ndarray] | None = None
        if self.shared_map:
            return
        self.known = self.visited.copy()
        self.known_by_all = np.full(self.num_mazes, -1, dtype=np.int64)
        self.merge_labels = [] if record else None
        self._cube = cube_coords(self.rows, self.cols).astype(np.int64)
        self.group_of = np.full((self.num_mazes, self.num_agents), -1, dtype=np.int16)

    def _merge(self) -> None:
        """End of a step with a finite range: stand, group, merge, and note ``known_by_all``."""
        if self.known is None or self.known_by_all is None:
            return
        _merge_maps(
            self._cube,
            self.pos,
            self.failed,
            self.done,
            self.known,
            self.group_of,
            int(self.comm_range),
            self.reachable,
            self.known_by_all,
            self.t,
        )
        if self.merge_labels is not None:
            self.merge_labels.append(self.group_of.copy())

    def restart_maps(self, mazes: np.ndarray) -> None:
        """Maps of the mazes ``mazes`` as a new ``World`` starts them: each agent's start cell,
        then step 0's merge. For ``bamax.vector_env``, which starts a slot's next episode in
        place (its ``pos``, ``visited``, ``failed`` and ``done`` rows already rewritten)."""
        if self.known is None or self.known_by_all is None:
            return
        rows = np.asarray(mazes, dtype=np.int64)
        known, labels = self.visited[rows].copy(), np.full((len(rows), self.num_agents), -1, dtype=np.int16)
        known_by_all = np.full(len(rows), -1, dtype=np.int64)
        pos, failed, done, reachable = self.pos[rows], self.failed[rows], self.done[rows], self.reachable[rows]
        _merge_maps(self._cube, pos, failed, done, known, labels, int(self.comm_range), reachable, known_by_all, 0)
        self.known[rows], self.group_of[rows], self.known_by_all[rows] = known, labels, known_by_all

    def as_seen_by(self, agent: int) -> World:
        """This world with agent ``agent``'s own map as ``explored`` (a shallow view, to compute
        features meant for the shared map from one agent's map; the world itself is untouched)."""
        if self.known is None:
            return self
        view = object.__new__(World)
        view.__dict__.update(self.__dict__)
        view.explored = self.known[:, agent]
        return view

    def agent_maps(self) -> np.ndarray:
        """``(B, k, N)``: the map each agent decides from (shared ``explored``, broadcast, with ``inf``)."""
        if self.known is None:
            return np.broadcast_to(self.explored[:, None, :], (self.num_mazes, self.num_agents, self.num_cells))
        return self.known

    def merge_groups(self, maze: int) -> list:
        """Per step ``0..steps``, maze ``maze``'s merge groups of two or more agents (lists of
        agent indices, by smallest member); needs ``record`` and a finite range."""
        if self.merge_labels is None:
            raise BamaxError("merge groups are kept only with a finite comm_range and record=True")
        steps = self.metrics(maze)["steps"]
        return [_groups_of(row[maze]) for row in self.merge_labels[: steps + 1]]

    def _start_stalls(self, stall: float, keys: np.ndarray | None) -> None:
        """``stall_rows``: threshold, mixed key and zero counts; ``keys`` default to
        ``stall_keys(0, maze seeds)`` (run seed 0: what ``bamax episode`` uses by default)."""
        self.stall = check_stall(stall)
        if keys is None:
            keys = stall_keys(0, np.array([m.start_seed for m in self.mazes], dtype=np.int64))
        keys = np.asarray(keys, dtype=np.uint64).reshape(-1)
        if keys.shape != (self.num_mazes,):
            raise BamaxError(f"stall_keys must hold one key per maze ({self.num_mazes}), got {keys.size}")
        self.stall_rows = np.zeros((self.num_mazes, STALL_COUNTS + self.num_agents), dtype=np.uint64)
        self.stall_rows[:, STALL_CUT] = stall_cut(self.stall)
        self.stall_rows[:, STALL_KEY] = splitmix64(keys)

    @property
    def stalls(self) -> np.ndarray:
        """``(B, k)`` int64: each agent's moves not executed so far (SPEC section 10)."""
        return self.stall_rows[:, STALL_COUNTS:].astype(np.int64)

    # -- construction helpers ----------------------------------------------------------
    @classmethod
    def from_seeds(
        cls,
        rows: int,
        cols: int,
        seeds: Sequence[int],
        num_agents: int,
        family: str = "paper",
        shape: str = "rect",
        mask: np.ndarray | None = None,
        **kwargs: Any,
    ) -> World:
        """The mazes and starts of ``seeds`` (SPEC: a pure function of family, shape, rows,
        cols, seed, k; ``mask`` a custom shape)."""
        from bamax.maze.families import make_generator

        generator = make_generator(family, rows, cols, shape, mask)
        mazes = [generator(s) for s in seeds]
        return cls.from_mazes(mazes, num_agents, **kwargs)

    @classmethod
    def from_mazes(cls, mazes: Sequence[Maze], num_agents: int, **kwargs: Any) -> World:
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
        """``(B, k, 6)``: open sides of each agent's cell that lead to an unexplored cell (in
        its own map, with a finite communication range: there a failed agent's cell, which
        the agent sees taken, counts as explored - it is an obstacle, as in the searches,
        and the shared map always holds it)."""
        rows = np.arange(self.num_mazes)[:, None, None]
        if self.known is not None:
            agents = np.arange(self.num_agents)[None, :, None]
            cells = np.maximum(self.nbr[self.pos], 0)
            behind = self.known[rows, agents, cells]
            failed = self.failed_cells()
            if failed is not None:
                behind |= failed[rows, cells]
            return self.own_open_sides() & ~behind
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
        """Advance every unfinished maze by one simulation step (SPEC section 3).

        After the due failures, one compiled call (``_step_mazes``) moves every acting agent
        (of a running maze, not failed, with a direction) and counts the collisions and new
        cells; another (``_finish_mazes``) applies the end rule.
        """
        actions = np.asarray(actions).reshape(self.num_mazes, self.num_agents)
        if ((actions > 5) | (actions < STAY)).any():
            raise BamaxError("actions must be directions 0..5 or STAY (-1)")
        if actions.dtype != np.int64:  # floats, bools, other integers: as the int64 move they make
            actions = np.where(actions >= 0, actions, STAY).astype(np.int64)
        self.t += 1
        self._apply_failures()
        moved = np.empty((self.num_mazes, self.num_agents), dtype=bool)
        new_cell, stalled, collided = np.empty_like(moved), np.empty_like(moved), np.empty_like(moved)
        _step_mazes(
            self.nbr,
            self.open_sides,
            actions,
            self.done,
            self.failed,
            self.pos,
            self.occupied,
            self.explored,
            self.visited,
            self._in_trip,
            self.backtrack_moves,
            self.backtracks,
            (moved, new_cell, stalled, collided),
            self.stall_rows,
            self.t,
            self.collisions,
            self.explored_count,
        )
        self._merge()
        self.coverage.append(self.explored_count.copy())
        if self.history is not None:
            self.history.append(self.pos.copy())
        self._finish_if_complete()
        return StepInfo(moved, collided, new_cell, stalled)

    def _finish_if_complete(self) -> None:
        """SPEC section 4's end rule for every running maze (``_finish_mazes``): ``complete``
        (every cell explored), else ``unreachable`` (every reachable cell), else ``cap``."""
        _finish_mazes(
            self.done,
            self.completed,
            self.steps,
            self.end_reason,
            self.explored_count,
            self.cell_counts,
            self.reachable_count,
            self.explored,
            self.reachable,
            self.t,
            self.max_steps,
        )

    # -- failures ----------------------------------------------------------------------
    def _apply_failures(self) -> bool:
        """Fail the agents scheduled for this step; recompute what survivors can reach."""
        if not _any_due(self.fail_at, self.failed, self.done, self.t):  # one call: most steps fail nobody
            return False
        due = (self.fail_at <= self.t) & ~self.failed & ~self.done[:, None]
        self.fail_agents(due)
        return True

    def fail_agents(self, mask: np.ndarray) -> None:
        """Mark agents ``(B, k)`` as failed: from now on they stay put as obstacles."""
        mask = np.asarray(mask, dtype=bool).reshape(self.num_mazes, self.num_agents)
        self.failed |= mask
        for b in np.nonzero(mask.any(1))[0]:
            self.reachable[b] = self._reachable_cells(b)
            self.reachable_count[b] = self.reachable[b].sum()

    def _reachable_cells(self, b: int | np.integer) -> np.ndarray:
        """Cells a surviving agent of maze ``b`` can still stand on (failed agents block)."""
        from scipy.sparse import coo_matrix  # only after a failure: no scipy at start-up
        from scipy.sparse.csgraph import connected_components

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
            "stalls": int(self.stall_rows[maze, STALL_COUNTS:].sum()),
            "coverage": self.coverage.of_maze(maze, steps + 1),
            "end_reason": END_REASONS[self.end_reason[maze]],
            "unreachable_cells": int(self.cell_counts[maze] - self.reachable_count[maze]),
        } | self._map_metrics(maze)

    def _map_metrics(self, maze: int) -> dict:
        """``known_by_all_steps`` with a finite range (None: not reached before the end)."""
        if self.known_by_all is None:
            return {}
        step = int(self.known_by_all[maze])
        return {"known_by_all_steps": step if step >= 0 else None}

    def positions(self, maze: int) -> list:
        """``positions[t][i] = [row, col]`` of agent ``i`` after step ``t`` (needs ``record``)."""
        if self.history is None:
            raise BamaxError("this world was not recording positions (record=True)")
        steps = self.metrics(maze)["steps"]
        cells = np.stack([h[maze] for h in self.history[: steps + 1]])
        return to_rowcol(cells, self.cols).tolist()


class CoverageRows:
    """``World.coverage``: the explored count of every maze after each step, one ``(B,)`` row
    per step (row 0: at the start), read like a list of rows.

    A compiled episode hands over its maze-major buffer whole (``add_block``); it is turned
    into per-step rows only when rows are read, and :meth:`of_maze` (what ``metrics`` reads)
    takes a maze's counts straight from it.
    """

    def __init__(self, first: np.ndarray):
        self._rows = [first]
        # (buffer (B, T), ends (B,), count, final (B,)), after the rows
        self._blocks: list[tuple[np.ndarray, np.ndarray, int, np.ndarray]] = []
        self._pending = 0  # rows held in the blocks

    def add_block(self, buffer: np.ndarray, ends: np.ndarray, count: int, final: np.ndarray) -> None:
        """Rows ``buffer[:, s]`` for ``s = 1..count``, each maze's counts held at ``final[b]``
        after ``s > ends[b]`` (``run_compiled``'s buffer)."""
        # Kept whole, not copied: past each maze's end it was never written (the fresh pages of
        # a large buffer take no memory until written).
        self._blocks.append((buffer, ends, count, final))
        self._pending += count

    def _rows_now(self) -> list:
        for buffer, ends, count, final in self._blocks:
            self._rows.extend(_step_major(buffer[:, :, None], ends, count, final[:, None])[:, :, 0])
        self._blocks.clear()
        self._pending = 0
        return self._rows

    def of_maze(self, maze: int, count: int) -> list:
        """Maze ``maze``'s counts in rows ``0..count-1`` (ints)."""
        values = [int(row[maze]) for row in self._rows[:count]]
        for buffer, ends, rows, final in self._blocks:
            if len(values) >= count:
                break
            take = min(rows, count - len(values))
            played = min(take, int(ends[maze]))
            values += buffer[maze, 1 : played + 1].tolist() + [int(final[maze])] * (take - played)
        return values

    def append(self, row: np.ndarray) -> None:
        self._rows_now().append(row)

    def clear(self) -> None:
        self._rows.clear()
        self._blocks.clear()
        self._pending = 0

    def __len__(self) -> int:
        return len(self._rows) + self._pending

    def __getitem__(self, index):
        return self._rows_now()[index]

    def __iter__(self):
        return iter(self._rows_now())


# -- the move loop, compiled ---------------------------------------------------------------
@step_kernel
def move_agents(
    nbr,
    open_b,
    actions_b,
    pos_b,
    occupied_b,
    explored_b,
    visited_b,
    in_trip_b,
    backtrack_moves_b,
    backtracks_b,
    moved_b,
    new_cell_b,
    stall_b,
    t,
    stalled_b,
):
    """One maze's agents act in index order (SPEC section 3); ``actions_b`` -1 = does not act.

    A move succeeds when the side is open and the target cell is free at that moment.
    A backtrack trip is a maximal run of an agent's moves into explored cells.
    Returns how many new cells were explored. :meth:`World.step`'s loop; the compiled
    episodes' ``step_maze`` follows the same rule, stall draws included (``is_stalled``).
    """
    found = 0
    k = pos_b.shape[0]
    for i in range(k):
        d = actions_b[i]
        stalled_b[i] = d >= 0 and is_stalled(stall_b, t, k, i)
        found += _move_agent(
            i,
            -1 if stalled_b[i] else d,
            nbr,
            open_b,
            pos_b,
            occupied_b,
            explored_b,
            visited_b,
            in_trip_b,
            backtrack_moves_b,
            backtracks_b,
            moved_b,
            new_cell_b,
        )
    return found


@step_kernel
def is_stalled(stall_b, t, k, i):
    """Whether agent ``i``'s chosen move of step ``t`` is not executed (``stall``; counted in
    ``stall_b``). Called only for a chosen move, at the agent's turn: ``P = 0`` draws nothing."""
    cut = stall_b[STALL_CUT]
    if cut == 0:
        return False
    if (tie_draw(stall_b[STALL_KEY], t, k, i) >> np.uint64(11)) >= cut:
        return False
    stall_b[STALL_COUNTS + i] += np.uint64(1)
    return True


@step_kernel
def _move_agent(
    i,
    d,
    nbr,
    open_b,
    pos_b,
    occupied_b,
    explored_b,
    visited_b,
    in_trip_b,
    backtrack_moves_b,
    backtracks_b,
    moved_b,
    new_cell_b,
):
    """Agent ``i``'s move ``d`` (-1: none) in ``move_agents``: 1 if it explored a new cell, else 0."""
    moved_b[i] = False
    new_cell_b[i] = False
    if d < 0:
        return 0
    # Unsigned cell indices: they are never negative here, and numba then emits no
    # negative-index fix-up at each array access.
    here = np.uint64(pos_b[i])
    ud = np.uint64(d)
    if not open_b[here, ud]:
        return 0
    there = np.uint64(nbr[here, ud])
    if occupied_b[there]:
        return 0
    was_explored = explored_b[there]
    occupied_b[here] = False
    occupied_b[there] = True
    explored_b[there] = True
    visited_b[i, there] = True
    pos_b[i] = np.int64(there)
    moved_b[i] = True
    in_trip = in_trip_b[i]
    in_trip_b[i] = was_explored
    if was_explored:
        backtrack_moves_b[i] += 1
        if not in_trip:
            backtracks_b[i] += 1
        return 0
    new_cell_b[i] = True
    return 1


@njit(cache=True)
def _step_mazes(
    nbr, open_sides, actions, done, failed, pos, occupied, explored, visited, in_trip, backtrack_moves, backtracks,
    outcome, stall_rows, t, collisions, explored_count,
):  # fmt: skip
    """:meth:`World.step`'s moves: in every running maze the agents that act (not failed, an
    action >= 0) move by ``move_agents``; ``outcome`` = ``(moved, new_cell, stalled,
    collided)`` ``(B, k)`` is filled, collisions (an acting agent that neither moved nor
    stalled) and new cells are counted."""
    moved, new_cell, stalled, collided = outcome
    chosen = np.empty(pos.shape[1], dtype=np.int64)
    for b in range(pos.shape[0]):
        for i in range(pos.shape[1]):
            chosen[i] = actions[b, i] if not done[b] and not failed[b, i] and actions[b, i] >= 0 else STAY
        explored_count[b] += move_agents(
            nbr,
            open_sides[b],
            chosen,
            pos[b],
            occupied[b],
            explored[b],
            visited[b],
            in_trip[b],
            backtrack_moves[b],
            backtracks[b],
            moved[b],
            new_cell[b],
            stall_rows[b],
            t,
            stalled[b],
        )
        for i in range(pos.shape[1]):
            collided[b, i] = chosen[i] >= 0 and not moved[b, i] and not stalled[b, i]
            collisions[b, i] += collided[b, i]


@njit(cache=True)
def _any_due(fail_at, failed, done, t):
    """Whether an agent of a running maze that has not failed is due to fail at step ``t``."""
    for b in range(fail_at.shape[0]):
        if not done[b]:
            for i in range(fail_at.shape[1]):
                if fail_at[b, i] <= t and not failed[b, i]:
                    return True
    return False


@njit(cache=True)
def _finish_mazes(
    done, completed, steps, end_reason, explored_count, cell_counts, reachable_count, explored, reachable, t, max_steps
):  # fmt: skip
    """:func:`end_rule` of every running maze at step ``t`` (:meth:`World._finish_if_complete`)."""
    for b in range(len(done)):
        if done[b]:
            continue
        reached = explored_count[b]
        if reached != cell_counts[b] and reachable_count[b] != cell_counts[b]:  # cells cut off: count the reachable
            reached = 0
            for c in range(explored.shape[1]):
                reached += explored[b, c] and reachable[b, c]
        end_rule(b, t, max_steps, explored_count[b], cell_counts[b], reached, reachable_count[b], done, completed,
                 steps, end_reason)  # fmt: skip


# -- the communication range ---------------------------------------------------------------
@njit(cache=True)
def _merge_maps(cube, pos, failed, done, known, labels, comm_range, reachable, known_by_all, t):
    """SPEC section 10's merge for every running maze: union-find over the surviving agents
    (hex distance <= ``comm_range``), each group's maps OR-ed together, ``labels[b, i]`` the
    smallest member of ``i``'s group (-1: failed, or the maze had finished), then
    ``known_by_all[b] = t`` the first time every survivor's map holds every reachable cell."""
    b_count, k = pos.shape
    n = known.shape[2]
    for b in range(b_count):
        if done[b]:
            labels[b, :] = -1
            continue
        for i in range(k):
            labels[b, i] = -1 if failed[b, i] else i
            known[b, i, pos[b, i]] = True  # standing on a cell: it and its six sides
        for i in range(k):
            if failed[b, i]:
                continue
            for j in range(i + 1, k):
                if failed[b, j] or _hex_gap(cube, pos[b, i], pos[b, j]) > comm_range:
                    continue
                ri, rj = _root(labels[b], i), _root(labels[b], j)
                if ri != rj:
                    labels[b, max(ri, rj)] = min(ri, rj)
        for i in range(k):
            if labels[b, i] >= 0:
                labels[b, i] = _root(labels[b], i)
        for i in range(k):  # OR every member into its root's row, then copy the root's row back
            r = labels[b, i]
            if r >= 0 and r != i:
                for c in range(n):
                    known[b, r, c] |= known[b, i, c]
        for i in range(k):
            r = labels[b, i]
            if r >= 0 and r != i:
                known[b, i, :] = known[b, r, :]
        if known_by_all[b] < 0 and _all_know(known[b], labels[b], reachable[b]):
            known_by_all[b] = t


@njit(cache=True)
def _hex_gap(cube, a, b):
    return max(abs(cube[a, 0] - cube[b, 0]), abs(cube[a, 1] - cube[b, 1]), abs(cube[a, 2] - cube[b, 2]))


@njit(cache=True)
def _root(parent, i):
    while parent[i] != i:
        i = parent[i]
    return i


@njit(cache=True)
def _all_know(known_b, labels_b, reachable_b):
    """Whether every surviving agent's map holds every reachable cell."""
    for i in range(known_b.shape[0]):
        if labels_b[i] < 0:
            continue
        for c in range(reachable_b.shape[0]):
            if reachable_b[c] and not known_b[i, c]:
                return False
    return True


def _groups_of(labels: np.ndarray) -> list:
    """Groups of two or more agents from one maze's ``(k,)`` labels, by smallest member."""
    groups: dict[int, list[int]] = {}
    for i, label in enumerate(labels.tolist()):
        if label >= 0:
            groups.setdefault(label, []).append(i)
    return [members for _, members in sorted(groups.items()) if len(members) > 1]


# -- whole episodes in compiled code ---------------------------------------------------------
# Explorers whose decisions are numba kernels (the classical baselines) run many steps per
# kernel call: each maze's episode advances on its own (mazes never interact), through
# ``step_maze`` - the same move loop as ``World.step`` - and ``run_compiled`` writes the
# results back into the World exactly as step-by-step play would have left them.
def _kernel_state(world: World, explored_reachable: np.ndarray) -> tuple:
    """The World arrays a compiled episode reads and updates in place (see ``step_maze``)."""
    return (
        world.nbr,
        world.open_sides,
        world.pos,
        world.occupied,
        world.explored,
        world.visited,
        world._in_trip,
        world.backtrack_moves,
        world.backtracks,
        world.collisions,
        world.explored_count,
        world.reachable,
        explored_reachable,
        world.reachable_count,
        world.done,
        world.completed,
        world.steps,
        world.end_reason,
        world.failed,
        world.stall_rows,
    )


def run_compiled(world: World, stop: int, kernel: Callable[..., np.ndarray], *explorer_state: object) -> None:
    """Advance every running maze to step ``stop`` (or its end) with one ``kernel`` call.

    ``kernel(state, t0, stop, goal, max_steps, coverage, history, record, *explorer_state)``,
    ``goal`` ``(B,)`` each maze's number of existing cells,
    plays each maze from step ``t0 = world.t`` with ``step_maze`` and returns each maze's
    last step. No failure may fall due before ``stop`` (the caller stops short of it:
    failures need :meth:`World.fail_agents`). Coverage and position history of mazes that
    end early are held at their last value, as :meth:`World.step` leaves them.
    """
    if not world.shared_map:
        raise BamaxError("compiled episodes play the shared map only (comm_range inf); step by step otherwise")
    t0, b, k = world.t, world.num_mazes, world.num_agents
    # ``goal`` (world.cell_counts below: each maze's existing cells) is the explored count
    # at which _finish_if_complete calls a maze complete: the two must change together.
    # Maze-major buffers: a maze's episode writes one contiguous row, not one cache line per step.
    coverage = np.empty((b, stop - t0 + 1), dtype=np.int64)
    history = np.empty((b, stop - t0 + 1, k) if world.history is not None else (b, 1, k), dtype=np.int64)
    explored_reachable = (world.explored & world.reachable).sum(1)
    state = _kernel_state(world, explored_reachable)
    goal = np.ascontiguousarray(world.cell_counts, dtype=np.int64)
    last = kernel(state, t0, stop, goal, world.max_steps, coverage, history, world.history is not None, *explorer_state)
    end = int(last.max())
    world.coverage.add_block(coverage, last - t0, end - t0, world.explored_count.copy())
    if world.history is not None:
        world.history.extend(_step_major(history, last - t0, end - t0, world.pos))
    world.t = end


@njit(cache=True)
def _step_major(rows, ends, count, final):
    """``out[s - 1] = rows[:, s]`` for ``s = 1..count``, each maze's values after its end
    (``s > ends[b]``) held at ``final[b]``: a compiled episode's maze-major buffer
    (coverage ``(B, T, 1)`` or positions ``(B, T, k)``) as the World's per-step rows."""
    b_count = rows.shape[0]
    width = final.shape[1]
    out = np.empty((count, b_count, width), dtype=rows.dtype)
    for b in range(b_count):
        for s in range(1, count + 1):
            for j in range(width):
                out[s - 1, b, j] = rows[b, s, j] if s <= ends[b] else final[b, j]
    return out


@njit(cache=True)
def maze_views(state, b):
    """Maze ``b``'s rows of what ``step_maze`` updates, taken once per episode: hot kernels
    pass arrays one by one (a tuple of arrays handed to a function is reference-counted,
    element by element, at every call)."""
    (
        nbr,
        open_sides,
        pos,
        occupied,
        explored,
        visited,
        in_trip,
        backtrack_moves,
        backtracks,
        collisions,
        explored_count,
        reachable,
        explored_reachable,
        reachable_count,
        done,
        completed,
        steps,
        end_reason,
        failed,
        stall_rows,
    ) = state
    return (
        open_sides[b],
        pos[b],
        occupied[b],
        explored[b],
        visited[b],
        in_trip[b],
        backtrack_moves[b],
        backtracks[b],
        collisions[b],
        reachable[b],
        stall_rows[b],
    )


@step_kernel
def step_maze(
    nbr,
    open_b,
    pos_b,
    occupied_b,
    explored_b,
    visited_b,
    in_trip_b,
    backtrack_moves_b,
    backtracks_b,
    collisions_b,
    reachable_b,
    actions_b,
    active_b,
    moved_b,
    new_cell_b,
    collided_b,
    stall_b,
    t,
):
    """Step ``t`` of one maze, as :meth:`World.step`: returns ``(new cells, new reachable cells)``.

    ``actions_b`` of agents not ``active_b`` are ignored; fills ``moved_b``, ``new_cell_b``
    and ``collided_b``; ``actions_b`` is left holding the moves executed (-1 for a stall).
    ``stall_b``: the maze's row of ``World.stall_rows`` (the stall draws, counted there).
    """
    found, found_reachable = 0, 0
    k = actions_b.shape[0]
    for i in range(k):  # one pass: agent i's move sees the moves of agents 0..i-1
        d = actions_b[i] if active_b[i] else -1
        if d >= 0 and is_stalled(stall_b, t, k, i):
            d = -1  # not executed: it stays, no collision
        actions_b[i] = d
        fresh = _move_agent(
            i,
            d,
            nbr,
            open_b,
            pos_b,
            occupied_b,
            explored_b,
            visited_b,
            in_trip_b,
            backtrack_moves_b,
            backtracks_b,
            moved_b,
            new_cell_b,
        )
        found += fresh
        collided_b[i] = d >= 0 and not moved_b[i]
        collisions_b[i] += collided_b[i]
        if fresh and reachable_b[pos_b[i]]:
            found_reachable += 1
    return found, found_reachable


@step_kernel
def end_step(
    b,
    t,
    t0,
    goal,
    max_steps,
    found,
    found_reachable,
    explored_count,
    explored_reachable,
    reachable_count,
    done,
    completed,
    steps,
    end_reason,
    coverage,
    history,
    record,
    pos_b,
):
    """After ``step_maze``: count, record coverage (and positions) at row ``t - t0``, and
    apply the end rule of ``World._finish_if_complete`` to maze ``b``. True if it ended.
    ``coverage`` is ``(B, T)``, ``history`` ``(B, T, k)``: one row per maze."""
    explored_count[b] += found
    explored_reachable[b] += found_reachable
    coverage[b, t - t0] = explored_count[b]
    if record:
        for i in range(pos_b.shape[0]):
            history[b, t - t0, i] = pos_b[i]
    return end_rule(b, t, max_steps, explored_count[b], goal[b], explored_reachable[b], reachable_count[b], done,
                    completed, steps, end_reason)  # fmt: skip


@step_kernel
def end_rule(b, t, max_steps, explored, goal, reached, reachable, done, completed, steps, end_reason):
    """SPEC section 4's end rule for running maze ``b`` at step ``t``, from its ``explored``
    cells (``reached`` of the ``reachable`` ones): ``complete`` (all ``goal`` cells), else
    ``unreachable``, else ``cap`` (``t >= max_steps``); an ended maze is marked done with its
    reason and ``t`` in ``steps``. True if it ended. (The reasons are :data:`END_REASONS` 1-3.)"""
    reason = 0
    if explored == goal:
        reason = 1
    elif reached == reachable:
        reason = 2
    elif t >= max_steps:
        reason = 3
    if reason == 0:
        return False
    done[b] = True
    completed[b] = reason == 1
    steps[b] = t
    end_reason[b] = reason
    return True
