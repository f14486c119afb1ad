"""``bamax benchmark``: methods x sizes x mazes on the same mazes and starts (SPEC section 7).

The sweep is cut into *work units*: one method on one grid size on a chunk of maze
seeds, run in lockstep by :func:`bamax.runner.run_method`. Every episode's tie-break
stream depends only on (run seed, maze seed, method), never on its batch, so how the
sweep is chunked, how many ``--workers`` run it and in which order units finish do not
change any result; ``results.jsonl`` is written in one canonical order at the end.

Files in ``--out DIR``:

``results.jsonl``
    one JSON record per episode: ``method, rows, cols, maze_seed, agents, run_seed,
    family, shape`` (the episode's key; ``bamax episode --rows R --cols C --seed maze_seed
    --agents k --method m --family F --shape S`` replays it; a custom shape's records
    also carry ``mask_file`` and ``cells``, replayed with ``--mask FILE``; one folder
    holds one custom mask), ``max_steps`` (SPEC's ``4 * rows * cols``, or ``--max-steps N``:
    replay with the same ``--max-steps``; one folder holds one cap), SPEC section 4's metrics (and whatever
    else ``World.metrics`` reports), ``lower_bound`` (:mod:`.lower_bound`) and
    ``wall_s`` — the run time of its work unit divided by the unit's mazes, the only
    field that differs between two runs of one command (:data:`report.TIMING_FIELDS`).
``results.jsonl.partial``
    the run in progress: each finished unit's records are appended and flushed, so a
    killed run loses at most the units in flight. A successful run merges it into
    ``results.jsonl`` (atomically) and deletes it. Without ``--resume`` an existing
    ``results.jsonl`` is therefore never touched until the new run has succeeded, and an
    unfinished run's partial file is first set aside under the first free name of
    ``results.jsonl.partial.old``, ``.old.2``, ... (never over a saved one;
    :func:`set_aside_partial`).
``summary.json``, ``table.md``, ``coverage_g{d}.png``
    rebuilt from ``results.jsonl`` alone by :mod:`.report` and :mod:`.plots`.

``--resume`` reads ``results.jsonl`` and ``results.jsonl.partial``, drops a
half-written last line, skips every episode already there and keeps all records it
read (so it also extends an earlier sweep with new methods or sizes). It keys on content,
not file names: episodes of a learned method carry ``policy``, a fingerprint of their
checkpoint's weights and config; episodes of a custom shape carry ``mask_sha256``, a hash
of the mask's cells; with ``max_steps`` these are every option that changes a record
besides its key. Resuming with a different checkpoint, mask or cap is refused rather
than mixing two under one name (so are custom-shape records without ``mask_sha256``,
from bamax 0.2: their mask cannot be checked). Every record read is checked field by
field (:func:`check_record`); a bad one is an error naming its file and line, and
``--merge`` writes only after everything it read was checked and summarised.

Sweeps: ``--agents 1 2 4 8 16`` runs every team size, ``--family paper,perfect`` and
``--shape rect,ring`` every family and shape (all combinations, on the same maze seeds).

Scaling past one machine: ``--shard I/N`` (0 <= I < N) runs only the mazes whose index
in the seed list is ``I`` mod ``N`` (every method and size of those mazes, so paired
comparisons hold within a shard). Then ``bamax benchmark --merge a/ b/ ... --out all/``
(or ``cat a/results.jsonl b/results.jsonl > all/results.jsonl`` and
``bamax benchmark --report-only --out all/``) combines them; merging checks that
episodes present twice agree. With Ray, ``--ray [ADDRESS]`` runs the units as Ray tasks
on a local instance or a cluster instead (:mod:`.ray_runner`); the files are the same.
"""

from __future__ import annotations

import hashlib
import math
import os
import queue
import sys
import time
from collections import Counter, defaultdict
from dataclasses import dataclass, field, replace
from multiprocessing import get_all_start_methods, get_context
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

from bamax.core.conditions import UNLIMITED_RANGE, check_comm_range, check_stall
from bamax.core.errors import BamaxError
from bamax.core.files import atomic_write_text, check_output_folder, ensure_dir
from bamax.core.seeds import evaluation_seeds
from bamax.experiments import ray_runner, report
from bamax.maze.shapes import CUSTOM, cell_count, check_shape
from bamax.maze.types import check_agents

if TYPE_CHECKING:
    import numpy as np

RESULTS = "results.jsonl"
PARTIAL = "results.jsonl.partial"
#: The fixed files a sweep writes in ``--out`` (checked before any is written).
OUTPUT_NAMES = (RESULTS, PARTIAL, "summary.json", "table.md")
#: Largest lockstep batch of one unit (more mazes per unit amortise the per-step cost).
MAX_CHUNK = 100


@dataclass(frozen=True)
class MaskSource:
    """A custom shape: the file it came from (recorded) and its mask (used)."""

    path: str
    mask: np.ndarray = field(hash=False, compare=False)

    @property
    def cells(self) -> int:
        return int(self.mask.sum())

    @property
    def digest(self) -> str:
        """:func:`mask_digest` of the mask: what ``--resume`` compares, not the file's name."""
        return mask_digest(self.mask)


def mask_digest(mask: np.ndarray) -> str:
    """First 16 hex digits of the SHA-256 of a mask's grid size and cells (row-major, 0/1)."""
    import numpy as np

    cells = np.ascontiguousarray(np.asarray(mask, dtype=bool), dtype=np.uint8)
    head = f"{cells.shape[0]}x{cells.shape[1]}:".encode()
    return hashlib.sha256(head + cells.tobytes()).hexdigest()[:16]


@dataclass(frozen=True)
class Unit:
    """One lockstep batch: ``method`` on ``rows x cols`` mazes of ``maze_seeds``."""

    method: str
    rows: int
    cols: int
    agents: int
    run_seed: int
    maze_seeds: tuple
    options: dict = field(default_factory=dict, hash=False, compare=False)
    policy: str | None = None  # fingerprint of a learned method's checkpoint
    family: str = "paper"
    shape: str = "rect"
    mask: MaskSource | None = field(default=None, hash=False, compare=False)
    max_steps: int | None = None  # None: SPEC's 4 * rows * cols
    stall: float = 0.0  # SPEC section 10: the probability that a chosen move is not executed
    comm_range: int | str = UNLIMITED_RANGE  # SPEC section 10: hex distance of map sharing

    @property
    def cell(self) -> tuple:
        """``(family, shape, agents, rows, cols)``: the report's cell of its episodes (``report.cell_key``)."""
        return (self.family, self.shape, self.agents, self.rows, self.cols)

    @property
    def cost(self) -> float:
        """Rough relative cost (cells x steps ~ cells^2), to start the longest units first."""
        return (self.rows * self.cols) ** 2 * len(self.maze_seeds)


def run_unit(unit: Unit) -> list[dict]:
    """Run one unit and return its episode records (runs in a worker process)."""
    from bamax.experiments.lower_bound import lower_bounds
    from bamax.runner import run_method

    start = time.perf_counter()
    world = run_method(
        unit.method,
        unit.rows,
        unit.cols,
        list(unit.maze_seeds),
        unit.agents,
        run_seed=unit.run_seed,
        family=unit.family,
        shape=unit.shape,
        max_steps=unit.max_steps,
        mask=None if unit.mask is None else unit.mask.mask,
        stall=unit.stall,
        comm_range=unit.comm_range,
        **unit.options,
    )
    wall = (time.perf_counter() - start) / len(unit.maze_seeds)
    bounds = lower_bounds(world)
    records = []
    for b, seed in enumerate(unit.maze_seeds):
        metrics = world.metrics(b)
        coverage = metrics.pop("coverage")
        record = {
            "method": unit.method,
            "rows": unit.rows,
            "cols": unit.cols,
            "maze_seed": int(seed),
            "agents": unit.agents,
            "run_seed": unit.run_seed,
            "family": unit.family,
            "shape": unit.shape,
            "comm_range": unit.comm_range,
            "stall": unit.stall,
        }
        if unit.mask is not None:
            record.update(mask_file=unit.mask.path, cells=unit.mask.cells, mask_sha256=unit.mask.digest)
        record["max_steps"] = world.max_steps
        record.update(metrics)
        if unit.policy is not None:
            record["policy"] = unit.policy
        record.update(lower_bound=int(bounds[b]), wall_s=round(wall, 6), coverage=coverage)
        records.append(record)
    return records


# -- reading results --------------------------------------------------------------------
def read_results(path: Path, note=None) -> list[dict]:
    """Records of a ``results.jsonl``; a broken *last* line (a killed writer) is dropped.

    The file is untrusted (:mod:`bamax.core.untrusted`): size-limited, every line's JSON
    depth and numbers checked before parsing, every field's type and range checked
    (:func:`check_record`) before a record reaches the report.
    """
    from bamax.core.untrusted import MAX_RESULTS_BYTES, read_text

    if not path.exists():
        return []
    lines = read_text(path, "results file", MAX_RESULTS_BYTES).splitlines()
    numbered = [(i + 1, line) for i, line in enumerate(lines) if line.strip()]
    records = []
    for position, (number, line) in enumerate(numbered):
        record = _parse_record(line, f"{path} line {number}")
        if record is None:
            if position == len(numbered) - 1:
                if note:
                    note(f"{path}: dropping a half-written last line ({number})")
                break
            raise BamaxError(f"{path} line {number} is not a benchmark record; fix or remove the file")
        records.append(check_record(record, f"{path} line {number}"))
    return records


def _parse_record(line: str, where: str) -> dict | None:
    """The line's JSON object, or None if it is no JSON or lacks a required field."""
    from bamax.core.untrusted import UntrustedFileError, parse_json

    try:
        record = parse_json(line, where)
    except UntrustedFileError as exc:
        if "is not valid JSON" in str(exc):
            return None
        raise
    if not isinstance(record, dict) or any(f not in record for f in report.REQUIRED_FIELDS):
        return None
    return record


#: Optional record fields that are non-negative integers.
_COUNT_FIELDS = ("backtrack_moves", "collisions", "stalls", "unreachable_cells", "known_by_all_steps")


def check_record(record: dict, where: str) -> dict:
    """``record`` if every field the report reads has its type and range, else a BamaxError
    naming the line and the field (a record of ``"steps": "many"`` never reaches a mean)."""
    from bamax.core.untrusted import MAX_INT, field_bool, field_int, field_list, field_number, field_str
    from bamax.maze.shapes import MAX_SIDE
    from bamax.maze.types import FAMILY_NAMES, MAX_SEED

    def at(name: str) -> str:
        return f"{where}: field {name!r}"

    field_str(record["method"], at("method"), 100)
    rows = field_int(record["rows"], at("rows"), 1, MAX_SIDE)
    cols = field_int(record["cols"], at("cols"), 1, MAX_SIDE)
    field_int(record["maze_seed"], at("maze_seed"), 0, MAX_SEED)
    field_int(record["run_seed"], at("run_seed"), 0, MAX_SEED)
    field_int(record["agents"], at("agents"), 1, rows * cols)
    if record.get("family", "paper") not in FAMILY_NAMES:
        raise BamaxError(f"{at('family')} must be one of {', '.join(FAMILY_NAMES)}, got {record.get('family')!r:.60}")
    field_str(record.get("shape", "rect"), at("shape"), 40)
    _check_condition(record, at)
    steps = field_int(record["steps"], at("steps"), 0, MAX_INT)
    field_bool(record["completed"], at("completed"))
    for name in ("backtracks", "lower_bound") + tuple(f for f in _COUNT_FIELDS if record.get(f) is not None):
        field_int(record[name], at(name), 0, MAX_INT)
    coverage = field_list(record["coverage"], at("coverage"), steps + 1)
    if not all(type(v) is int for v in coverage) or (
        coverage and not 0 <= min(coverage) <= max(coverage) <= rows * cols
    ):
        raise BamaxError(f"{at('coverage')} must list cell counts 0..{rows * cols}")
    if "max_steps" in record:
        field_int(record["max_steps"], at("max_steps"), 1, MAX_INT)
    if "cells" in record:
        field_int(record["cells"], at("cells"), 2, rows * cols)
    if "wall_s" in record:
        field_number(record["wall_s"], at("wall_s"))  # timing only: any finite number
    for name in ("policy", "mask_file", "mask_sha256", "end_reason"):
        if record.get(name) is not None:
            field_str(record[name], at(name), 4096)
    return record


def _check_condition(record: dict, at) -> None:
    """SPEC section 10's fields: ``stall`` a number ``0 <= P < 1``, ``comm_range`` ``"inf"``
    or a non-negative integer (absent: the defaults, as in records older than the conditions)."""
    from bamax.core.untrusted import MAX_INT, UntrustedFileError, field_int

    stall = record.get("stall", 0.0)
    if isinstance(stall, bool) or not isinstance(stall, (int, float)) or not 0 <= stall < 1:
        raise UntrustedFileError(f"{at('stall')} must be a number 0 <= P < 1, got {repr(stall)[:60]}")
    comm_range = record.get("comm_range", UNLIMITED_RANGE)
    if comm_range != UNLIMITED_RANGE:
        if isinstance(comm_range, str):
            raise UntrustedFileError(
                f"{at('comm_range')} must be {UNLIMITED_RANGE!r} or an integer, got {comm_range!r:.60}"
            )
        field_int(comm_range, at("comm_range"), 0, MAX_INT)


def merge_records(*sources: list[dict]) -> list[dict]:
    """Union of record lists, canonical order; one episode recorded twice must agree."""
    merged: dict[tuple, dict] = {}
    for records in sources:
        for record in records:
            key = report.episode_key(record)
            old = merged.get(key)
            if old is not None and report.without_timing(old) != report.without_timing(record):
                raise BamaxError(f"conflicting records for episode {dict(zip(report.KEY_FIELDS, key))}")
            merged[key] = record
    return report.sort_records(merged.values())


def write_results(path: Path, records: list[dict], lines: dict[int, str] | None = None) -> None:
    """``records`` as JSON lines; ``lines`` (``id(record)`` -> line) holds lines already encoded."""
    lines = lines or {}
    atomic_write_text(path, "".join(lines.get(id(r)) or report.record_line(r) for r in records))


# -- the plan ---------------------------------------------------------------------------
def note(message: str) -> None:
    print(f"note: {message}", file=sys.stderr)


def policy_fingerprint(method: str, args) -> str | None:
    """First 16 hex digits of the SHA-256 of a learned method's checkpoint (its weights and
    its ``.json`` config beside them), else None.

    Recorded with each episode so that ``--resume`` and ``--merge`` never mix episodes
    of two different policies under one method name.
    """
    from bamax.models.checkpoint import config_path

    path = method_checkpoint(method, args)
    if path is None:
        return None
    digest = hashlib.sha256(path.read_bytes())
    sidecar = config_path(path)
    if sidecar.is_file():  # its config (the action mask, say) changes what the policy does
        digest.update(b"\0" + sidecar.read_bytes())
    return digest.hexdigest()[:16]


def check_same_policies(records: list[dict], policies: dict[str, str | None]) -> None:
    """Refuse to resume when recorded episodes of a learned method used another checkpoint."""
    for record in records:
        wanted = policies.get(record["method"])
        if wanted is not None and record.get("policy") != wanted:
            raise BamaxError(
                f"the results in this folder hold {record['method']} episodes of another checkpoint "
                f"(policy {record.get('policy')}, this run's is {wanted}); use a new --out or the same --checkpoint"
            )


def check_same_cap(records: list[dict], max_steps: int | None) -> None:
    """Refuse to resume when recorded episodes ran under another step cap (``--max-steps``)."""
    for record in records:
        wanted = max_steps or 4 * record["rows"] * record["cols"]
        if record.get("max_steps", wanted) != wanted:
            raise BamaxError(
                f"the results in this folder were capped at {record['max_steps']} steps ({record['method']}, "
                f"G{record['rows']}), this run caps at {wanted}; use a new --out or the same --max-steps"
            )


def check_same_condition(records: list[dict], stall: float, comm_range: int | str = UNLIMITED_RANGE) -> None:
    """Refuse to resume when recorded episodes ran under another condition (``--stall``,
    ``--comm-range``): one
    folder holds one condition, as one cap (its records would not resume this run's anyway,
    ``stall`` being part of an episode's key, and its report would mix the two)."""
    for record in records:
        recorded_range, recorded = report.condition(record)
        if recorded != stall or recorded_range != comm_range:
            raise BamaxError(
                f"the results in this folder ran with stall {recorded} and comm_range {recorded_range} "
                f"({record['method']}, G{record['rows']}), this run with stall {stall} and comm_range "
                f"{comm_range}; use a new --out or the same --stall and --comm-range"
            )


def check_same_masks(records: list[dict], kinds: list[MazeKind]) -> None:
    """Refuse to resume when recorded custom-shape episodes ran on other cells than this run's
    ``--mask`` (compared by :func:`mask_digest`, not by the file's name), or on a mask that
    was never hashed (records of bamax 0.2 and older: they cannot be told apart)."""
    wanted = {(k.rows, k.cols): k.mask.digest for k in kinds if k.mask is not None}
    if not wanted:
        return
    for record in records:
        if record.get("shape") != CUSTOM:
            continue
        digest = record.get("mask_sha256")
        if digest is None:
            raise BamaxError(
                f"the results in this folder hold custom-shape episodes of {record.get('mask_file', 'a mask')} "
                "recorded without a hash of its cells (bamax 0.2 or older), so this run cannot tell whether "
                "the mask changed; use a new --out"
            )
        this = wanted.get((record["rows"], record["cols"]))
        if digest != this:
            raise BamaxError(
                f"the results in this folder hold episodes of another mask (cells {digest}, from "
                f"{record.get('mask_file')}); this run's --mask has cells {this}; use a new --out or the same mask"
            )


def check_checkpoint_used(methods: list[str], args) -> None:
    """``--checkpoint`` must fit at least one learned method of the run (else it is a mistake)."""
    given = getattr(args, "checkpoint", None)
    if given and not any(method_checkpoint(m, args) == Path(given) for m in methods):
        raise BamaxError(f"--checkpoint {given} fits none of the methods run ({', '.join(methods)})")


def method_checkpoint(method: str, args) -> Path | None:
    """The checkpoint ``method`` plays in this sweep (``--checkpoint`` or the shipped one for its
    ``--comm-range``; :func:`bamax.explorers.learned.checkpoint_for`), None if it learns nothing."""
    from bamax.explorers.learned import checkpoint_for

    return checkpoint_for(method, getattr(args, "checkpoint", None), comm_range_of(args))


def explorer_options(method: str, args) -> dict:
    path = method_checkpoint(method, args)
    return {} if path is None else {"checkpoint": str(path)}


#: Methods run only when named: ``random`` is no explorer, ``bamax-no-backtrack`` never
#: finishes (it runs to the 4 x cells cap: minutes at G60 for a row of ">cap"), and
#: ``pocket-assigned`` / ``random-assigned`` are ``bamax``'s ablations (docs/learner.md).
OPT_IN_METHODS = ("random", "bamax-no-backtrack", "pocket-assigned", "random-assigned")


def comm_range_of(args) -> int | str:
    """``--comm-range`` of a sweep's arguments (absent or None: ``inf``), checked."""
    value = getattr(args, "comm_range", None)
    return check_comm_range(UNLIMITED_RANGE if value is None else value)


def choose_methods(args) -> list[str]:
    """The requested methods, each checked to build; default: every available one but
    :data:`OPT_IN_METHODS`. With a finite ``--comm-range`` a named method that cannot play
    it is refused; the default list keeps only the methods that can (a note names the rest)."""
    from bamax.explorers import _REGISTRY, check_comm_range_method, check_explorer

    comm_range = comm_range_of(args)
    if args.methods:
        names = list(dict.fromkeys(n.strip() for n in args.methods.split(",") if n.strip()))
        if not names:
            raise BamaxError("--methods names no method")
        for name in names:
            check_explorer(name, **explorer_options(name, args))  # unknown/unavailable -> BamaxError
            check_comm_range_method(name, comm_range)
        return names
    names = []
    for name in _REGISTRY:
        if name in OPT_IN_METHODS:
            continue
        try:
            check_explorer(name, **explorer_options(name, args))
            check_comm_range_method(name, comm_range)
        except BamaxError as exc:
            note(f"skipping {name}: {exc}")
            continue
        names.append(name)
    if not names:
        raise BamaxError("no benchmark methods are available in this install (try --methods random)")
    return names


def parse_shard(text: str | None) -> tuple[int, int]:
    if text is None:
        return 0, 1
    try:
        index, count = (int(part) for part in text.split("/"))
    except ValueError:
        raise BamaxError(f"--shard must be I/N with integers 0 <= I < N, got {text!r}") from None
    if not 0 <= index < count:
        raise BamaxError(f"--shard must be I/N with 0 <= I < N, got {text!r}")
    return index, count


DEFAULT_SIZES = (10, 20, 40, 60)


def choose_sizes(sizes) -> list[int]:
    sizes = list(dict.fromkeys(sizes))
    for d in sizes:
        check_shape(d, d)
    return sizes


def _names(text: str | None, default: str, check) -> list[str]:
    names = list(dict.fromkeys(n.strip() for n in (text or default).split(",") if n.strip()))
    if not names:
        raise BamaxError(f"give at least one name (got {text!r})")
    return [check(n) for n in names]


@dataclass(frozen=True)
class MazeKind:
    """One (family, shape, grid) cell of a sweep; ``mask`` for a custom shape."""

    family: str
    shape: str
    rows: int
    cols: int
    mask: MaskSource | None = field(default=None, hash=False, compare=False)

    @property
    def cells(self) -> int:
        return self.mask.cells if self.mask is not None else cell_count(self.shape, self.rows, self.cols)


def choose_kinds(args) -> list[MazeKind]:
    """Every (family, shape, grid) the flags ask for, each checked to fit its grid."""
    from bamax.maze.families import check_family
    from bamax.maze.shapes import check_shape_name, load_mask_file

    families = _names(getattr(args, "family", None), "paper", check_family)
    if getattr(args, "mask", None) is not None:
        if getattr(args, "shape", None) not in (None, CUSTOM):
            raise BamaxError("give either --shape or --mask, not both")
        if args.sizes is not None:
            raise BamaxError("--mask sets the grid; leave out --sizes")
        source = MaskSource(str(args.mask), load_mask_file(args.mask))
        rows, cols = source.mask.shape
        return [MazeKind(f, CUSTOM, rows, cols, source) for f in families]
    shapes = _names(getattr(args, "shape", None), "rect", check_shape_name)
    sizes = choose_sizes(DEFAULT_SIZES if args.sizes is None else args.sizes)
    kinds = [MazeKind(f, s, d, d) for f in families for s in shapes for d in sizes]
    for kind in kinds:
        kind.cells  # noqa: B018 - a shape that does not fit its grid is a clear error now
    return kinds


def choose_agents(agents, kinds: list[MazeKind]) -> list[int]:
    agents = list(dict.fromkeys([agents] if isinstance(agents, int) else agents))
    for kind in kinds:
        for k in agents:
            check_agents(k, kind.cells)
    return agents


def plan_units(
    methods,
    kinds,
    seeds,
    agent_counts,
    run_seed,
    workers,
    done,
    options,
    policies=None,
    max_steps=None,
    stall=0.0,
    comm_range=UNLIMITED_RANGE,
) -> list[Unit]:
    """Units for every (method, maze kind, team size) episode not in ``done``, longest first."""
    units = []
    for method in methods:
        for kind in kinds:
            for agents in agent_counts:
                key = (method, kind.rows, kind.cols, agents, run_seed, kind.family, kind.shape, comm_range, stall)
                todo = [s for s in seeds if report.make_key(*key[:3], s, *key[3:]) not in done]
                if not todo:
                    continue
                chunks = max(math.ceil(len(todo) / MAX_CHUNK), min(workers, len(todo)) if workers > 1 else 1)
                size = math.ceil(len(todo) / chunks)
                for i in range(0, len(todo), size):
                    units.append(
                        Unit(
                            method,
                            kind.rows,
                            kind.cols,
                            agents,
                            run_seed,
                            tuple(todo[i : i + size]),
                            options[method],
                            (policies or {}).get(method),
                            kind.family,
                            kind.shape,
                            kind.mask,
                            max_steps,
                            stall,
                            comm_range,
                        )
                    )
    return sorted(units, key=lambda u: -u.cost)


# -- running ----------------------------------------------------------------------------
def _worker_init() -> None:
    # Several workers share the cores: keep each one's math libraries single-threaded.
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(1)


def _process_context():
    """``fork`` (instant start) unless torch is loaded: its thread pools do not survive fork."""
    if "torch" in sys.modules or "fork" not in get_all_start_methods():
        return get_context("spawn")
    return get_context("fork")


class WorkerPool(NamedTuple):
    """A process pool and its number of processes (:class:`Schedule` hands out one unit more than that)."""

    pool: Any
    workers: int


def start_pool(workers: int) -> WorkerPool | None:
    """``workers`` processes, or None to run inline. Started before any thread exists (tqdm's)."""
    if workers <= 1:
        return None
    return WorkerPool(_process_context().Pool(workers, initializer=_worker_init), workers)


def warm_up_units(units: list[Unit]) -> list[Unit]:
    """One short unit per method: its cheapest unit's first maze.

    A method's kernels compile (or load from numba's cache) on its first episode in each
    worker. Run on a fresh install with every worker starting on the same method, each
    worker compiles the same kernels at once; these units, one method per worker at a
    time, compile every method's kernels once and in parallel, and the workers then load
    them from the cache. On a warm cache they cost one small episode per method.
    """
    cheapest: dict[str, Unit] = {}
    for unit in units:
        if unit.method not in cheapest or unit.cost < cheapest[unit.method].cost:
            cheapest[unit.method] = unit
    return [replace(u, maze_seeds=u.maze_seeds[:1]) for u in cheapest.values()]


def execute(units: list[Unit], workers: WorkerPool | None, on_done) -> None:
    """Run ``units`` (inline, or on the pool); ``on_done(records)`` as each ends; closes the pool."""
    if workers is None:
        for unit in units:
            on_done(run_unit(unit))
        return
    pool = workers.pool
    try:
        for records in Schedule(units, workers.workers).run(pool):
            on_done(records)
        pool.close()
    except BaseException:
        pool.terminate()  # an error or Ctrl-C: stop the units in flight at once
        raise
    finally:
        pool.join()


class Schedule:
    """The order a pool runs a sweep's units in: every method's kernels compiled once, and
    no worker idle while there is work it can do.

    First each method's warm-up unit (:func:`warm_up_units`): the methods that share
    compiled code (``Explorer.compiled_code``: ``pocket`` and ``hungarian`` run the kernel of
    ``nearest-frontier``) one after another, so that no two workers compile the same
    kernels, the others side by side. A method's own units are ready once its warm-up
    has ended; a free worker takes a ready warm-up first, else the longest ready unit.
    One unit more than there are workers is handed out at a time: the first worker to end
    its unit takes that one at once, without waiting for this process to hand it out
    (meanwhile it may be writing and summarising records); the rest are chosen as units
    end, not when the sweep starts.
    """

    def __init__(self, units: list[Unit], workers: int):
        from bamax.explorers import compiled_code

        self.workers = workers
        self.units: dict[str, list[Unit]] = defaultdict(list)  # method -> its units, longest first
        for unit in units:
            self.units[unit.method].append(unit)
        self.code = {method: compiled_code(method) for method in self.units}
        self.warm_ups: list[Unit] = []  # ready, in order: the first method of each code
        self.after: dict[str, list[Unit]] = {}  # code -> the warm-ups of its other methods
        for unit in warm_up_units(units):
            code = self.code[unit.method]
            if code in self.after:
                self.after[code].append(unit)
            else:
                self.after[code] = []
                self.warm_ups.append(unit)
        self.ready: list[Unit] = []

    def run(self, pool):
        """The records of each unit as it ends (warm-ups' records are not kept: their
        methods' own units run those episodes again); the next unit is handed out before
        the records are handed on."""
        ended: queue.SimpleQueue = queue.SimpleQueue()  # (unit, warm-up?, records or error)
        running = self._hand_out(pool, ended, 0)
        while running:
            unit, warm_up, result = ended.get()
            running -= 1
            if warm_up is None:
                raise result
            if warm_up:
                self._compiled(unit.method)
            running = self._hand_out(pool, ended, running)
            if not warm_up:
                yield result

    def _hand_out(self, pool, ended: queue.SimpleQueue, running: int) -> int:
        """Hand out units up to one more than the workers (a ready warm-up first, else the
        longest ready unit); returns the units now handed out."""
        while running <= self.workers and (self.warm_ups or self.ready):
            warm_up = bool(self.warm_ups)
            unit = self.warm_ups.pop(0) if warm_up else self.ready.pop(0)
            pool.apply_async(
                run_unit,
                (unit,),
                callback=lambda records, u=unit, w=warm_up: ended.put((u, w, records)),
                error_callback=lambda error, u=unit: ended.put((u, None, error)),
            )
            running += 1
        return running

    def _compiled(self, method: str) -> None:
        self.warm_ups[:0] = self.after.pop(self.code[method], [])  # their kernels are cached now
        self.ready = sorted(self.ready + self.units.pop(method), key=lambda u: -u.cost)


@dataclass
class SweepPlan:
    """A checked sweep, ready to run: its folder, the records kept by ``--resume`` and the
    units still to run (:func:`plan_sweep`). ``bamax conditions`` runs many at once."""

    out: Path
    kept: list[dict]
    units: list[Unit]
    workers: int
    ray: object = None

    @property
    def partial_path(self) -> Path:
        return self.out / PARTIAL

    @property
    def episodes(self) -> int:
        return sum(len(u.maze_seeds) for u in self.units)


def plan_sweep(args) -> SweepPlan:
    """Validate everything, create ``--out`` and plan the missing episodes (nothing runs yet)."""
    methods = choose_methods(args)
    check_checkpoint_used(methods, args)
    kinds = choose_kinds(args)
    agent_counts = choose_agents(args.agents, kinds)
    shard_index, shard_count = parse_shard(getattr(args, "shard", None))
    seeds = [s for i, s in enumerate(evaluation_seeds(args.mazes, args.seed)) if i % shard_count == shard_index]
    if not seeds:
        raise BamaxError(f"--shard {shard_index}/{shard_count} selects none of the {args.mazes} mazes")
    run_seed = 0
    inputs = [getattr(args, "mask", None), getattr(args, "checkpoint", None)]
    check_output_folder(args.out, OUTPUT_NAMES, inputs)
    out = Path(args.out)
    results_path, partial_path = out / RESULTS, out / PARTIAL
    kept = []
    if args.resume:
        kept = merge_records(read_results(results_path, note), read_results(partial_path, note))
    policies = {m: policy_fingerprint(m, args) for m in methods}
    check_same_policies(kept, policies)
    max_steps = getattr(args, "max_steps", None)
    check_same_cap(kept, max_steps)
    check_same_masks(kept, kinds)
    stall = check_stall(getattr(args, "stall", None) or 0.0)
    comm_range = comm_range_of(args)
    check_same_condition(kept, stall, comm_range)
    ray = _ray(args)  # connect (or fail) before anything is written
    out = ensure_dir(args.out)
    if not args.resume:
        set_aside_partial(partial_path)
    done = {report.episode_key(r) for r in kept}
    workers = args.workers or (ray_runner.cluster_cpus(ray) if ray else os.cpu_count() or 1)
    options = {m: explorer_options(m, args) for m in methods}
    units = plan_units(
        methods, kinds, seeds, agent_counts, run_seed, workers, done, options, policies, max_steps, stall, comm_range
    )
    plan = SweepPlan(out, kept, units, workers, ray)
    prepare_partial(partial_path, args.resume)
    return plan


def finish_sweep(plan: SweepPlan, sink: RecordSink) -> list[dict]:
    """Merge the kept and the new records into ``results.jsonl``; the partial file goes."""
    records = merge_records(plan.kept, sink.new)
    write_results(plan.out / RESULTS, records, sink.lines)
    plan.partial_path.unlink(missing_ok=True)
    return records


class RecordSink:
    """``on_done`` of :func:`execute`: appends a unit's records to the partial file (flushed
    and synced: a killed run resumes from it), keeps them and their lines (``results.jsonl``
    reuses the lines), advances the progress bar.

    It also summarises each cell (maze kind, team, grid) as soon as its last planned
    episode arrives, while the other units run: :func:`bamax.experiments.report.summarize`
    remembers the bootstrap intervals, so the report at the end only looks them up. A
    cell's records are all there by then, in the order the report sorts them, so the
    intervals are the report's own.
    """

    def __init__(self, plan: SweepPlan, partial, bar):
        self.new: list[dict] = []
        self.lines: dict[int, str] = {}  # id(record) -> its line, for the records in ``new``
        self.partial, self.bar = partial, bar
        self.missing: Counter = Counter()  # cell -> episodes still to come
        for unit in plan.units:
            self.missing[unit.cell] += len(unit.maze_seeds)
        self.cells: dict[tuple, list[dict]] = defaultdict(list)
        for record in plan.kept:
            self.cells[report.cell_key(record)].append(record)

    def __call__(self, records: list[dict]) -> None:
        lines = [report.record_line(r) for r in records]
        self.partial.write("".join(lines))
        self.partial.flush()
        os.fsync(self.partial.fileno())
        self.lines.update(zip(map(id, records), lines))
        self.new.extend(records)
        self.bar.update(len(records))
        for record in records:
            cell = report.cell_key(record)
            self.cells[cell].append(record)
            self.missing[cell] -= 1
            if self.missing[cell] == 0:
                self._summarize(self.cells[cell])

    @staticmethod
    def _summarize(records: list[dict]) -> None:
        try:
            report.summarize(records)
        except BamaxError:
            pass  # (the report at the end says what is wrong with them)


def run_sweep(args) -> list[dict]:
    """Validate everything, run the missing episodes, and return all records to report."""
    plan = plan_sweep(args)
    if plan.kept:
        note(f"resuming: {len(plan.kept)} episodes already recorded, {plan.episodes} to run")
    from tqdm import tqdm

    pool = None if plan.ray else start_pool(min(plan.workers, len(plan.units)))
    _import_in_background("scipy.stats")  # the report's bootstrap: imported while the episodes run
    with (
        open(plan.partial_path, "a") as partial,
        tqdm(total=plan.episodes, unit="episode", file=sys.stderr, desc="benchmark") as bar,
    ):
        sink = RecordSink(plan, partial, bar)
        try:
            if plan.ray:
                ray_runner.run_tasks(plan.ray, run_unit, plan.units, sink)
            else:
                execute(plan.units, pool, sink)
        except KeyboardInterrupt:
            note(f"interrupted: finished episodes are in {plan.partial_path}; rerun with --resume")
            raise
    return finish_sweep(plan, sink)


def set_aside_partial(partial_path: Path) -> Path | None:
    """Keep an unfinished run's records before a new run (without ``--resume``) starts its own.

    They move to the first free name of ``results.jsonl.partial.old``, ``.old.2``, ``.old.3``, ...:
    a saved file is never overwritten. A partial file holding no record is removed instead
    (nothing is lost, and failed runs do not pile up empty files). Returns the new name.
    """
    try:
        if partial_path.stat().st_size == 0 or not partial_path.read_text(errors="replace").strip():
            partial_path.unlink()
            return None
    except FileNotFoundError:
        return None
    for number in range(1, 10_000):
        saved = partial_path.with_name(PARTIAL + ".old" + ("" if number == 1 else f".{number}"))
        if saved.exists() or saved.is_symlink():
            continue
        try:
            os.link(partial_path, saved)  # fails if the name was taken meanwhile: never replaces
        except FileExistsError:
            continue
        except OSError:  # a file system without hard links
            os.rename(partial_path, saved)
            break
        partial_path.unlink()
        break
    else:
        raise BamaxError(f"{partial_path.parent} holds 9999 saved partial files; remove some")
    note(f"an unfinished run's records were moved to {saved.name} (use --resume to continue a run)")
    return saved


def prepare_partial(partial_path: Path, resume: bool) -> None:
    """Ready the partial file for this run's records without rewriting a saved one.

    Without ``--resume`` it starts empty (:func:`set_aside_partial` kept the old one). With
    ``--resume`` its records stay byte for byte and new ones are appended: only a
    half-written last line (a killed writer's, which :func:`read_results` dropped) is cut,
    so the next record starts on a line of its own. ``results.jsonl`` is not copied in:
    the end of the run merges it with the partial's records, and a failed run leaves both.
    """
    if not resume or not partial_path.exists():
        write_results(partial_path, [])
        return
    data = partial_path.read_bytes()
    end = data.rfind(b"\n") + 1  # the tail after the last newline is a half-written line
    last = data[: max(end - 1, 0)].rfind(b"\n") + 1
    line = data[last:end].decode(errors="replace")
    if line.strip() and _parse_record(line, f"{partial_path}") is None:
        end = last  # a broken last line that did end with a newline
    if end != len(data):
        with open(partial_path, "r+b") as handle:
            handle.truncate(end)
            os.fsync(handle.fileno())


def _import_in_background(module: str) -> None:
    """Import ``module`` on a thread (after the pool has forked): the parent only waits meanwhile."""
    import importlib
    import threading

    threading.Thread(target=importlib.import_module, args=(module,), daemon=True).start()


def _ray(args):
    """The connected ``ray`` module with ``--ray [ADDRESS]``, else None (Ray is not imported)."""
    if getattr(args, "ray", None) is None:
        return None
    return ray_runner.connect(args.ray, verbose=getattr(args, "verbose", False))


# -- reporting --------------------------------------------------------------------------
def write_report(records: list[dict], out: Path, plots: bool = True) -> str:
    """``summary.json``, ``table.md`` and the coverage plots of ``records``; returns the table."""
    summary, table = build_report(records)
    atomic_write_text(out / "summary.json", report.summary_json(summary))
    atomic_write_text(out / "table.md", table)
    if plots:
        from bamax.experiments.plots import save_coverage_plots

        save_coverage_plots(records, out)
    return table


def build_report(records: list[dict]) -> tuple[dict, str]:
    """The summary and table of ``records``, computed before anything is written."""
    if not records:
        raise BamaxError("no benchmark records to report")
    report.check_one_condition(records)
    summary = report.summarize(records)
    return summary, report.to_markdown(summary)


def _results_file(path: str | Path) -> Path:
    path = Path(path)
    if path.is_dir():
        path = path / RESULTS
    if not path.exists():
        raise BamaxError(f"no results file at {path}")
    return path


def merge_main(args) -> list[dict]:
    """``--merge A B ...``: union of results files (and ``--out``'s own) into ``--out``.

    Everything is read, checked, merged and summarised before ``--out`` is created or
    written, so a failing merge leaves every file as it was.
    """
    check_output_folder(args.out, OUTPUT_NAMES)
    out = Path(args.out)
    sources = [read_results(_results_file(p), note) for p in args.merge]
    records = merge_records(read_results(out / RESULTS, note) if out.is_dir() else [], *sources)
    if not records:
        raise BamaxError(f"--merge {' '.join(args.merge)}: no benchmark records to merge")
    build_report(records)  # a record the report cannot use fails here, before any write
    write_results(ensure_dir(out) / RESULTS, records)
    return records


def main(args) -> int:
    if getattr(args, "merge", None):
        records = merge_main(args)
    elif getattr(args, "report_only", False):
        out = Path(args.out)
        check_output_folder(out, OUTPUT_NAMES)
        records = read_results(_results_file(str(out)), note)
    else:
        records = run_sweep(args)
    table = write_report(records, Path(args.out), plots=not args.no_plots)
    print(table, end="")
    return 0
