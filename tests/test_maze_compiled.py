"""The compiled maze generators against the 0.2.0 numpy/scipy code (``tests/maze_reference.py``).

"Bit for bit" means: for every family, shape and seed, the same walls, the same mask and
the same start cells. The compiled random stream (:mod:`bamax.maze.pcg`) is first held to
numpy's ``Generator`` draw by draw, so a mismatch names the draw that broke.
"""

from __future__ import annotations

import numpy as np
import pytest
from maze_reference import FAMILIES, reference_layout, reference_maze, reference_starts

from bamax.maze import make_generator, pcg, start_cells
from bamax.maze.families import RoomsGenerator
from bamax.maze.generator import paper_mazes, walls_from_open
from bamax.maze.shapes import SHAPES, shape_fits
from bamax.maze.types import MAX_SEED

# Seeds of one, two and four 32-bit words, and around the word boundaries.
ODD_SEEDS = (0, 1, 2**31, 2**32 - 1, 2**32, 2**40 + 5, 2**63 - 1, 2**64 + 3, 2**100 + 7)


@pytest.mark.parametrize("stream", [0, 1, 2])
def test_stream_matches_numpy_raw_output(stream):
    for seed in (*ODD_SEEDS, *range(50)):
        state = pcg.stream_state(seed, stream)
        expected = np.random.default_rng([seed, stream]).bit_generator.random_raw(8)
        assert [pcg.next_uint64(state) for _ in range(8)] == expected.tolist(), seed


def test_draws_match_numpy_draw_by_draw():
    """Interleaved draws of every kind the generators make, so the 32-bit buffer and the
    rejection loops are exercised in every order."""
    for seed in (*ODD_SEEDS, *range(120)):
        state, rng = pcg.stream_state(seed, 0), np.random.default_rng([seed, 0])
        for n in (0, 1, 2, 3, 5, 6, 17, 1000):
            assert pcg.permutation(state, n).tolist() == rng.permutation(n).tolist(), (seed, n)
            assert pcg.next_double(state) == rng.random(), (seed, n)
            for m in (1, 2, 3, 5, 6, 1000):
                assert pcg.bounded(state, m - 1) == rng.integers(m), (seed, n, m)
            x = np.arange(n) * 3
            pcg.shuffle(state, x)
            assert x.tolist() == rng.permutation(np.arange(n) * 3).tolist()
        pop = (2, 10, 100, 3600, 12000)[seed % 5]  # 12000 > 10000: numpy's tail-shuffle branch
        size = max(1, round(pop / 40))
        chosen = pcg.choice_indices(state, pop, size)
        assert chosen.tolist() == rng.choice(np.arange(pop), size=size, replace=False).tolist(), seed
        pcg.skip_doubles(state, 7)
        rng.random(7)
        assert pcg.next_uint32(state) == rng.integers(0, 2**32, dtype=np.uint64, endpoint=False)


def _shapes(rows: int, cols: int):
    return [s for s in SHAPES if shape_fits(s, rows, cols)]


@pytest.mark.parametrize("family", FAMILIES)
def test_every_family_and_shape_bit_for_bit(family):
    """Walls, masks and starts of many seeds x every shape x several sizes (odd, even, thin)."""
    for rows, cols in ((10, 10), (7, 13), (2, 9), (1, 6), (20, 20)):
        for shape in _shapes(rows, cols):
            generate = make_generator(family, rows, cols, shape)
            for seed in (*range(12 if rows < 20 else 4), 2**40 + 1):
                maze = generate(seed)
                walls, mask = reference_maze(family, rows, cols, seed, shape)
                where = (family, shape, rows, cols, seed)
                assert np.array_equal(maze.mask, mask), where
                assert np.array_equal(maze.walls, walls), where
                k = min(4, int(mask.sum()))
                assert maze.starts(k).tolist() == reference_starts(rows, cols, seed, k, mask).tolist(), where


@pytest.mark.parametrize("family", FAMILIES)
def test_custom_mask_and_large_grids_bit_for_bit(family):
    mask = np.ones((9, 11), dtype=bool)
    mask[2:7, 3:8] = False  # a ring of cells around a hole
    mask[0, :4] = False
    generate = make_generator(family, 9, 11, mask=mask)
    for seed in range(8):
        walls, _ = reference_maze(family, 9, 11, seed, mask=mask)
        assert np.array_equal(generate(seed).walls, walls), seed
    for rows, cols, shape in ((60, 60, "rect"), (41, 37, "blob"), (105, 100, "rect")):
        seed = 7
        walls, mask_ = reference_maze(family, rows, cols, seed, shape)
        maze = make_generator(family, rows, cols, shape)(seed)
        assert np.array_equal(maze.walls, walls) and np.array_equal(maze.mask, mask_), (rows, cols, shape)


def test_room_layout_bit_for_bit():
    for shape in ("rect", "ring", "blob"):
        rooms = RoomsGenerator(14, 15, shape)
        for seed in range(10):
            assert rooms.layout(seed).tolist() == reference_layout(14, 15, seed, shape).tolist()


def test_start_cells_bit_for_bit():
    mask = np.zeros((6, 7), dtype=bool)
    mask[1:5, 1:6] = True
    for seed in (*range(30), *(s for s in ODD_SEEDS if s <= MAX_SEED)):  # seeds of a maze: at most 2**63 - 1
        assert start_cells(6, 7, seed, 5).tolist() == reference_starts(6, 7, seed, 5).tolist()
        assert start_cells(6, 7, seed, 5, mask).tolist() == reference_starts(6, 7, seed, 5, mask).tolist()


def test_a_changed_draw_is_caught():
    """The comparison can fail: one 64-bit draw skipped before carving gives other walls.

    (Not every time: a rejected draw in the first shuffle can bring the streams back in
    step, so most seeds, not all, must differ.)"""
    generate = make_generator("paper", 10, 10)
    mask, nbr = generate.shape_of(0)
    changed = 0
    for seed in range(10):
        state = pcg.stream_state(seed, 0)
        pcg.next_uint64(state)
        shifted = walls_from_open(generate.carve(nbr, mask.reshape(-1), state), 10, 10)
        changed += not np.array_equal(shifted, reference_maze("paper", 10, 10, seed)[0])
    assert changed >= 8


@pytest.mark.parametrize("family", FAMILIES)
def test_trusted_maze_is_the_validated_one(family):
    """A generated maze (built without re-validation) equals the same maze read back through
    the validating reader, open sides included, and its arrays are read-only."""
    from bamax.maze import Maze

    for shape in ("rect", "blob"):
        maze = make_generator(family, 8, 9, shape)(3)
        again = Maze.from_dict(maze.to_dict())
        assert maze == again
        assert np.array_equal(maze.open_sides, again.open_sides)
        for array in (maze.walls, maze.mask, maze.open_sides):
            assert not array.flags.writeable


def test_importing_the_maze_package_compiles_nothing():
    """The kernels compile (or load from numba's cache) on first use, not at import."""
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from bamax.maze import *  # every name the package offers, so every module of it\n"
        "from numba.core.registry import CPUDispatcher\n"
        "kernels = [f for name, m in list(sys.modules.items()) if name.startswith('bamax.maze')\n"
        "           for f in vars(m).values() if isinstance(f, CPUDispatcher)]\n"
        "assert len(kernels) > 10, len(kernels)\n"
        "print(sum(len(f.signatures) for f in kernels))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "0"


@pytest.mark.parametrize("rows, cols, k", [(10, 10, 4), (4, 5, 20), (7, 3, 2), (1, 6, 1)])
def test_batched_paper_mazes_are_the_generators(rows, cols, k):
    """``paper_mazes`` (vector_env's auto-resets): one call, the mazes and starts of each seed."""
    seeds = np.array([s for s in ODD_SEEDS if s <= MAX_SEED] + list(range(30)), dtype=np.int64)
    open_sides, walls, starts = paper_mazes(rows, cols, seeds, k)
    generate = make_generator("paper", rows, cols)
    for j, seed in enumerate(seeds.tolist()):
        maze = generate(seed)
        np.testing.assert_array_equal(open_sides[j], maze.open_sides, err_msg=str(seed))
        np.testing.assert_array_equal(walls[j], maze.walls.reshape(-1), err_msg=str(seed))
        assert starts[j].tolist() == start_cells(rows, cols, seed, k).tolist(), seed
    assert paper_mazes(rows, cols, seeds[:0], k)[0].shape == (0, rows * cols, 6)


def test_batched_paper_mazes_refuse_bad_input():
    from bamax.core.errors import MazeError

    for bad in ([-1], [2**63], [[1, 2]], [1.5]):
        with pytest.raises(MazeError):
            paper_mazes(5, 5, np.array(bad, dtype=np.uint64 if bad == [2**63] else None), 2)
    with pytest.raises(MazeError):
        paper_mazes(5, 5, np.array([1]), 26)  # more agents than cells


def test_seed_sequence_words_match_numpy():
    """``int_words`` + ``sequence_word``: ``SeedSequence(list).generate_state(1, uint64)``, the
    draw of the stall keys (``bamax.core.rng.stall_keys``), on entropy of several words."""
    rng = np.random.default_rng(5)
    lists = [[0, s, 7] for s in ODD_SEEDS if s <= MAX_SEED] + [
        rng.integers(0, 2**62, size=n).tolist() for n in (1, 2, 5)
    ]
    for values in lists + [[0], [2**32, 0, 1, 2]]:
        words = pcg.int_words(np.array(values, dtype=np.int64), np.empty(2 * len(values), dtype=np.uint32))
        expected = np.random.SeedSequence(values).generate_state(1, np.uint64)[0]
        assert pcg.sequence_word(words) == expected, values
