"""One episode as a file: its ``bamax-episode/1`` record (SPEC section 6) and an independent checker.

:func:`episode_record` turns one maze of a recording :class:`~bamax.world.World` into
the SPEC's JSON object. :func:`check_episode` validates such an object **without the
world**: it rebuilds the maze from the record (:meth:`Maze.from_dict`, which checks
every rule of SPEC section 2), restates the neighbour table of SPEC section 1, replays
the positions under the step rule of SPEC section 3 and recounts the metrics that
positions determine. It shares no step logic with :mod:`bamax.world.lockstep`, so a bug
there shows up as a disagreement here.

The file also carries SPEC section 10's conditions, ``comm_range`` (``"inf"``) and
``stall`` (P), and the ``run_seed`` of the tie-break and stall draws, so that
``bamax episode --maze FILE --method M --agents K --run-seed S --stall P --comm-range R``
(with the maze file written from ``maze``) plays it again, move for move. Files without them
(bamax 0.3 and older) hold the defaults. With a finite ``comm_range`` the file also holds
``merge_groups``: per step ``0..steps`` the groups of two or more agents whose maps merged at
its end; the checker recomputes them from the positions (and ``metrics.failures``) with its
own hex distance and union-find, rebuilds every agent's map from positions and groups
(:func:`rebuilt_maps`, which ``bamax view`` draws too), and compares
``metrics.known_by_all_steps`` (when no agent failed).

What the replay can and cannot see: a collision, a stall and a deliberate stay all leave an
agent where it was, so ``collisions`` and ``stalls`` are only checked to be non-negative
integers (and ``stalls`` to be 0 when ``stall`` is 0); everything else in the record
(coverage curve, ``steps``, ``completed``, ``backtrack_moves``, ``backtracks``) is
recomputed and compared.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from bamax.core.conditions import UNLIMITED_RANGE
from bamax.core.errors import BamaxError
from bamax.core.files import atomic_write_text
from bamax.core.untrusted import MAX_EPISODE_BYTES, read_json
from bamax.maze.types import MAX_SEED, Maze, check_agents

if TYPE_CHECKING:
    from bamax.world.lockstep import World

EPISODE_FORMAT = "bamax-episode/1"
METRIC_KEYS = ("steps", "completed", "backtracks", "backtrack_moves", "collisions", "coverage")
RECORD_KEYS = ("format", "maze", "method", "agents", "starts", "positions", "steps", "completed", "metrics")
#: Optional keys (SPEC section 10 and the draws' seed), written after the required ones.
CONDITION_KEYS = ("run_seed", "comm_range", "stall", "merge_groups")
#: How many problems a failed check lists before saying "and N more".
_MAX_LISTED = 12


# SPEC section 1's neighbour offsets, restated so that the checker does not lean on
# bamax.maze.hexgrid: ``_SPEC_OFFSETS[row parity][direction] = (d_row, d_col)``.
_SPEC_OFFSETS = (
    ((0, 1), (-1, 0), (-1, -1), (0, -1), (1, -1), (1, 0)),
    ((0, 1), (-1, 1), (-1, 0), (0, -1), (1, 0), (1, 1)),
)


class EpisodeCheckError(BamaxError):
    """An episode record breaks SPEC sections 3, 4 or 6; ``problems`` lists every finding."""

    def __init__(self, problems: list[str]):
        self.problems = list(problems)
        shown = "; ".join(self.problems[:_MAX_LISTED])
        more = len(self.problems) - _MAX_LISTED
        super().__init__(f"invalid episode: {shown}" + (f"; and {more} more" if more > 0 else ""))


# -- the record -------------------------------------------------------------------------
def episode_record(world: World, b: int, method: str, run_seed: int = 0) -> dict:
    """SPEC section 6's object for maze ``b`` of a finished world built with ``record=True``
    (``run_seed``: the seed its tie-break and stall draws came from)."""
    metrics = world.metrics(b)
    cols = world.cols
    record = {
        "format": EPISODE_FORMAT,
        "maze": world.mazes[b].to_dict(),
        "method": method,
        "agents": int(world.num_agents),
        "starts": [[int(c) // cols, int(c) % cols] for c in world.starts[b]],
        "positions": world.positions(b),
        "steps": metrics["steps"],
        "completed": metrics["completed"],
        "metrics": metrics,
        "run_seed": int(run_seed),
        "comm_range": world.comm_range,
        "stall": float(world.stall),
    } | ({} if world.shared_map else {"merge_groups": world.merge_groups(b)})
    if not world.shared_map and world.failed[b].any():  # the groups leave failed agents out
        record["metrics"]["failures"] = sorted(
            [int(i), int(world.fail_at[b, i])] for i in np.flatnonzero(world.failed[b])
        )
    return record


def episode_to_json(record: dict) -> str:
    """Compact JSON with one line per step, so long episodes stay readable and diffable."""
    lists = ("positions", "merge_groups")
    head = {key: record[key] for key in RECORD_KEYS + CONDITION_KEYS if key not in lists and key in record}
    body = json.dumps(head)[:-1]
    for key in (k for k in lists if k in record):
        steps = ",\n  ".join(json.dumps(step, separators=(",", ":")) for step in record[key])
        body += f',\n "{key}": [\n  ' + steps + "\n ]"
    return body + "\n}\n"


def save_episode(record: dict, path: str | Path) -> None:
    """Write the record atomically (a failed write leaves any old file untouched)."""
    atomic_write_text(path, episode_to_json(record))


def load_episode(path: str | Path) -> dict:
    """Parse an episode file, untrusted (:mod:`bamax.core.untrusted`: size, depth, numbers).

    Its fields are not checked here: :func:`check_episode` checks every one of them.
    """
    record = read_json(path, "episode file", MAX_EPISODE_BYTES)
    if not isinstance(record, dict):
        raise EpisodeCheckError(["an episode must be a JSON object"])
    return record


def _shown(value: object) -> str:
    """A value from the file for a message: its repr, cut short (a file may hold anything)."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


# -- the independent checker ------------------------------------------------------------
def check_episode(record: object, seeded_starts: bool = True) -> None:
    """Raise :class:`EpisodeCheckError` listing everything wrong with an episode record.

    With ``seeded_starts`` the starts must also be the ones SPEC section 3 draws from
    the maze seed (0 for a seedless maze), as every bamax command uses.
    """
    problems: list[str] = []
    if not isinstance(record, dict):
        raise EpisodeCheckError(["an episode must be a JSON object"])
    missing = [key for key in RECORD_KEYS if key not in record]
    if missing:
        raise EpisodeCheckError([f"missing key(s): {', '.join(missing)}"])
    if record["format"] != EPISODE_FORMAT:
        problems.append(f"format must be {EPISODE_FORMAT!r}, got {_shown(record['format'])}")
    if not isinstance(record["method"], str) or not 0 < len(record["method"]) <= 100:
        problems.append("method must be a string of 1 to 100 characters")
    try:
        maze = Maze.from_dict(record["maze"])
    except BamaxError as exc:
        raise EpisodeCheckError(problems + [f"maze: {exc}"]) from None
    k = record["agents"]
    try:
        check_agents(k, maze.cell_count)
    except BamaxError as exc:
        raise EpisodeCheckError(problems + [f"agents: {exc}"]) from None
    positions = _parse_positions(record["positions"], maze, k, problems)
    starts = _parse_cells(record["starts"], maze, k, "starts", problems)
    if positions is None or starts is None:
        raise EpisodeCheckError(problems)
    if starts != positions[0]:
        problems.append(f"positions[0] {positions[0]} differ from starts {starts}")
    if seeded_starts:
        expected = [divmod(int(c), maze.cols) for c in maze.starts(k)]
        if starts != expected:
            problems.append(f"starts {starts} are not the seeded starts {expected} of maze seed {maze.start_seed}")
    replay = _replay(maze, positions, problems)
    _compare_metrics(record, replay, problems)
    _check_conditions(record, problems)
    comm_range = record.get("comm_range", UNLIMITED_RANGE)
    if isinstance(comm_range, int) and not isinstance(comm_range, bool) and comm_range >= 0:
        _check_merge_groups(record, maze, positions, comm_range, problems)
    if problems:
        raise EpisodeCheckError(problems)


def _parse_cells(value: object, maze: Maze, k: int, what: str, problems: list[str]) -> list | None:
    """``k`` in-grid ``[row, col]`` pairs as tuples, or ``None`` (with a problem noted)."""
    if not isinstance(value, list) or len(value) != k:
        problems.append(f"{what} must list {k} cells")
        return None
    cells = []
    for pair in value:
        ok = (
            isinstance(pair, list)
            and len(pair) == 2
            and all(isinstance(x, int) and not isinstance(x, bool) for x in pair)
        )
        if not ok or not (0 <= pair[0] < maze.rows and 0 <= pair[1] < maze.cols):
            problems.append(f"{what}: {_shown(pair)} is not a cell of the {maze.rows}x{maze.cols} grid")
            return None
        assert maze.mask is not None  # a Maze always has its mask (Maze.__post_init__)
        if not maze.mask[pair[0], pair[1]]:
            problems.append(f"{what}: {_shown(pair)} is not a cell of the maze's shape ({maze.shape})")
            return None
        cells.append((pair[0], pair[1]))
    return cells


def _parse_positions(value: object, maze: Maze, k: int, problems: list[str]) -> list | None:
    if not isinstance(value, list) or not value:
        problems.append("positions must be a non-empty list of steps")
        return None
    steps = []
    for t, step in enumerate(value):
        cells = _parse_cells(step, maze, k, f"positions[{t}]", problems)
        if cells is None:
            return None
        steps.append(cells)
    return steps


def _open_side_towards(maze: Maze, here: tuple, there: tuple) -> str | None:
    """``None`` if ``here -> there`` crosses an open side, else why it is not a legal move."""
    for d, (dr, dc) in enumerate(_SPEC_OFFSETS[here[0] % 2]):
        if (here[0] + dr, here[1] + dc) == there:
            return None if not (int(maze.walls[here]) >> d) & 1 else f"through the wall on side {d}"
    return "to a cell that is not adjacent (teleport)"


def _replay(maze: Maze, positions: list, problems: list[str]) -> dict:
    """Replay SPEC section 3's step rule on the positions; recount the metrics."""
    n = maze.cell_count  # SPEC section 9: only the shape's cells count
    k = len(positions[0])
    if len(set(positions[0])) != k:
        problems.append(f"start cells are not distinct: {positions[0]}")
    explored = set(positions[0])
    coverage = [len(explored)]
    backtrack_moves = backtracks = 0
    in_trip = [False] * k
    complete_at = 0 if len(explored) == n else None
    for t in range(1, len(positions)):
        before, after = positions[t - 1], positions[t]
        occupied = set(before)  # updated agent by agent: index order (SPEC section 3)
        for i in range(k):
            if after[i] == before[i]:
                continue
            why = _open_side_towards(maze, before[i], after[i])
            if why is None and after[i] in occupied:
                why = "into a cell occupied at that moment (agents act in index order)"
            if why is not None:
                problems.append(f"step {t}: agent {i} moves {before[i]} -> {after[i]} {why}")
            occupied.discard(before[i])
            occupied.add(after[i])
            was_explored = after[i] in explored
            explored.add(after[i])
            backtrack_moves += was_explored
            backtracks += was_explored and not in_trip[i]
            in_trip[i] = was_explored
        if len(set(after)) != k:
            problems.append(f"step {t}: agents share a cell: {after}")
        coverage.append(len(explored))
        if complete_at is None and len(explored) == n:
            complete_at = t
    if complete_at is not None and complete_at != len(positions) - 1:
        problems.append(
            f"every cell is explored after step {complete_at}, but positions go on to step {len(positions) - 1}"
        )
    return {
        "steps": len(positions) - 1,
        "completed": complete_at is not None,
        "coverage": coverage,
        "backtrack_moves": backtrack_moves,
        "backtracks": backtracks,
    }


def _compare_metrics(record: dict, replay: dict, problems: list[str]) -> None:
    metrics = record["metrics"]
    if not isinstance(metrics, dict):
        problems.append("metrics must be an object")
        return
    missing = [key for key in METRIC_KEYS if key not in metrics]
    if missing:
        problems.append(f"metrics lack key(s): {', '.join(missing)}")
    for key in ("steps", "completed"):
        if not _same(record[key], replay[key]):
            problems.append(f"{key} is {_shown(record[key])}, the replay gives {_shown(replay[key])}")
    for key, value in replay.items():
        if key not in metrics or _same(metrics[key], value):
            continue
        if key == "coverage":
            problems.append(f"metrics.coverage differs from the replay: {_first_difference(metrics[key], value)}")
        else:
            problems.append(f"metrics.{key} is {_shown(metrics[key])}, the replay gives {_shown(value)}")
    collisions = metrics.get("collisions", 0)
    if isinstance(collisions, bool) or not isinstance(collisions, int) or collisions < 0:
        problems.append(f"metrics.collisions must be a non-negative integer, got {_shown(collisions)}")


def _check_conditions(record: dict, problems: list[str]) -> None:
    """The optional ``run_seed``, ``comm_range`` and ``stall``, and ``metrics.stalls`` against ``stall``."""
    run_seed = record.get("run_seed", 0)
    if isinstance(run_seed, bool) or not isinstance(run_seed, int) or not 0 <= run_seed <= MAX_SEED:
        problems.append(f"run_seed must be an integer 0..{MAX_SEED}, got {_shown(run_seed)}")
    comm_range = record.get("comm_range", UNLIMITED_RANGE)
    if comm_range != UNLIMITED_RANGE and (
        isinstance(comm_range, bool) or not isinstance(comm_range, int) or comm_range < 0
    ):
        problems.append(f"comm_range must be {UNLIMITED_RANGE!r} or an integer >= 0, got {_shown(comm_range)}")
    if comm_range == UNLIMITED_RANGE and "merge_groups" in record:
        problems.append("merge_groups belong to a finite comm_range only")
    stall = record.get("stall", 0.0)
    if isinstance(stall, bool) or not isinstance(stall, (int, float)) or not 0 <= stall < 1:
        problems.append(f"stall must be a number 0 <= P < 1, got {_shown(stall)}")
        stall = None
    metrics = record.get("metrics")
    stalls = metrics.get("stalls", 0) if isinstance(metrics, dict) else 0
    if isinstance(stalls, bool) or not isinstance(stalls, int) or stalls < 0:
        problems.append(f"metrics.stalls must be a non-negative integer, got {_shown(stalls)}")
    elif stall == 0 and stalls:
        problems.append(f"metrics.stalls is {stalls}, but with stall 0 no move stalls")


def _check_merge_groups(record: dict, maze: Maze, positions: list, comm_range: int, problems: list[str]) -> None:
    """``merge_groups`` against the groups the positions give, then ``known_by_all_steps``."""
    groups = record.get("merge_groups")
    if not isinstance(groups, list) or len(groups) != len(positions):
        problems.append(f"merge_groups must list the groups of each of the {len(positions)} steps")
        return
    k = len(positions[0])
    fail_at = _failure_steps(record.get("metrics"), k)
    for t, cells in enumerate(positions):
        alive = [i for i in range(k) if fail_at[i] > t]
        expected = _groups_within(cells, alive, comm_range)
        if not _same(groups[t], expected):
            problems.append(f"merge_groups[{t}] is {_shown(groups[t])}, the positions give {expected}")
            return
    metrics = record.get("metrics")
    if not isinstance(metrics, dict) or any(s < len(positions) for s in fail_at):
        return  # with failures, which cells count as reachable is not in the file
    replayed = _known_by_all(maze, positions, groups)
    if not _same(metrics.get("known_by_all_steps"), replayed):
        problems.append(
            f"metrics.known_by_all_steps is {_shown(metrics.get('known_by_all_steps'))}, the replay gives {replayed}"
        )


def _failure_steps(metrics: object, k: int) -> list:
    """Each agent's failure step from ``metrics.failures`` (``[agent, step]`` pairs); huge if none."""
    fail_at = [1 << 62] * k
    pairs = metrics.get("failures", []) if isinstance(metrics, dict) else []
    for pair in pairs if isinstance(pairs, list) else []:
        if isinstance(pair, list) and len(pair) == 2 and all(type(x) is int for x in pair) and 0 <= pair[0] < k:
            fail_at[pair[0]] = min(fail_at[pair[0]], pair[1])
    return fail_at


def _hex_gap(a: tuple, b: tuple) -> int:
    """Hex distance of two ``(row, col)`` cells, odd rows shifted right (SPEC section 1)."""
    (ra, ca), (rb, cb) = a, b
    xa, xb = ca - (ra - (ra & 1)) // 2, cb - (rb - (rb & 1)) // 2
    return max(abs(xa - xb), abs(ra - rb), abs((xa + ra) - (xb + rb)))


def _groups_within(cells: list, alive: list, comm_range: int) -> list:
    """Groups (two or more members) of ``alive`` agents chained by "within ``comm_range``"."""
    group = {i: i for i in alive}
    for a in alive:
        for b in alive:
            if a < b and _hex_gap(cells[a], cells[b]) <= comm_range:
                old, new = max(group[a], group[b]), min(group[a], group[b])
                group = {i: new if g == old else g for i, g in group.items()}
    members: dict[int, list] = {}
    for i in alive:
        members.setdefault(group[i], []).append(i)
    return [m for _, m in sorted(members.items()) if len(m) > 1]


def rebuilt_maps(positions: list, groups: list) -> Iterator[tuple[list[set], list[set]]]:
    """Every agent's map rebuilt from the file alone (SPEC section 10), step by step.

    For each step ``t = 0..T``: ``(maps, gained)``, each a list with one set of cells per
    agent -- the map after step ``t``'s merge, and the cells it gained at step ``t`` (the
    cell stood on, then what its merge group brought). ``positions[t]`` holds hashable cells
    (``(row, col)`` tuples), ``groups[t]`` the merge groups of step ``t`` (lists of agent
    indices, as the checker has verified them). The one rebuild: the checker's
    ``known_by_all_steps`` and ``bamax view``'s per-agent maps both read it. ``maps`` is
    updated in place by the next step: copy what you keep.
    """
    maps: list[set] = [set() for _ in positions[0]]
    for t, cells in enumerate(positions):
        gained: list[set] = [set() for _ in cells]
        for i, cell in enumerate(cells):
            if cell not in maps[i]:
                maps[i].add(cell)
                gained[i].add(cell)
        for members in groups[t]:
            union = set().union(*(maps[i] for i in members))
            for i in members:
                gained[i] |= union - maps[i]
                maps[i] = set(union)
        yield maps, gained


def _known_by_all(maze: Maze, positions: list, groups: list) -> int | None:
    """The first step after which every agent's rebuilt map holds every cell of the maze."""
    for t, (maps, _) in enumerate(rebuilt_maps(positions, groups)):
        if all(len(m) == maze.cell_count for m in maps):
            return t
    return None


def _same(recorded: object, replayed: object) -> bool:
    """Equal and of the same JSON type (``true`` is not ``1``), element by element."""
    if isinstance(replayed, list):
        return (
            isinstance(recorded, list)
            and len(recorded) == len(replayed)
            and all(_same(a, b) for a, b in zip(recorded, replayed))
        )
    return recorded == replayed and isinstance(recorded, bool) == isinstance(replayed, bool)


def _first_difference(recorded: object, replayed: list) -> str:
    if not isinstance(recorded, list):
        return f"not a list ({type(recorded).__name__})"
    if len(recorded) != len(replayed):
        return f"{len(recorded)} entries, not {len(replayed)}"
    t = next(i for i, (a, b) in enumerate(zip(recorded, replayed)) if not _same(a, b))
    return f"{_shown(recorded[t])} cells after step {t}, the replay gives {replayed[t]}"


def positions_to_cells(positions: list, cols: int) -> np.ndarray:
    """Record positions ``[[[r, c], ...k], ...]`` -> ``(T+1, k)`` flat cell indices."""
    rc = np.asarray(positions, dtype=np.int64).reshape(len(positions), -1, 2)
    return rc[..., 0] * cols + rc[..., 1]
