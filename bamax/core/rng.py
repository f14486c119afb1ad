"""Seeding: every random choice in bamax flows from explicit integer seeds.

Explorers break ties with :func:`tie_keys`, a counter-based generator (SplitMix64 of
``(maze key, step, slot)``): it is vectorised over many mazes at once and yet each
maze's stream depends only on its own key, so an episode run alone
(``bamax episode``) makes exactly the choices it made inside a 100-maze benchmark
batch. A maze's key is derived from ``(run seed, maze seed, method)`` as SPEC section
5 asks.
"""

from __future__ import annotations

import zlib

import numpy as np
from numba import njit

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)


def method_keys(run_seed: int, maze_seeds: np.ndarray, method: str) -> np.ndarray:
    """``(B,)`` uint64 stream keys, one per maze, from ``(run seed, maze seed, method)``."""
    tag = zlib.crc32(method.encode())
    keys = [
        np.random.SeedSequence([int(run_seed), int(s), tag]).generate_state(1, np.uint64)[0]
        for s in np.asarray(maze_seeds).reshape(-1)
    ]
    return np.array(keys, dtype=np.uint64)


def splitmix64(x: np.ndarray) -> np.ndarray:
    """The SplitMix64 finaliser: a bijective, well-mixed hash of uint64 values."""
    with np.errstate(over="ignore"):
        z = np.asarray(x, dtype=np.uint64) + _GOLDEN
        z = (z ^ (z >> np.uint64(30))) * _MIX1
        z = (z ^ (z >> np.uint64(27))) * _MIX2
        return z ^ (z >> np.uint64(31))


def tie_keys(keys: np.ndarray, step: int, shape: tuple[int, ...]) -> np.ndarray:
    """Random uint64 values of shape ``(B, *shape)`` for step ``step`` of each maze's stream."""
    slots = int(np.prod(shape, dtype=np.int64))
    counter = np.uint64(step) * np.uint64(slots + 1) + np.arange(slots, dtype=np.uint64)
    with np.errstate(over="ignore"):
        mixed = splitmix64(splitmix64(keys)[:, None] ^ counter[None, :])
    return mixed.reshape((len(keys),) + tuple(shape))


@njit(cache=True)
def splitmix64_scalar(x):
    """:func:`bamax.core.rng.splitmix64` of one uint64, for use inside kernels (same values)."""
    z = x + np.uint64(0x9E3779B97F4A7C15)
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


@njit(cache=True)
def tie_draw(mixed_key, step, slots, slot):
    """``tie_keys(keys, step, (slots,)).reshape(B, -1)[b, slot]`` where ``mixed_key = splitmix64(keys[b])``.

    Lets a kernel draw only the tie values it needs instead of a full ``(B, slots)`` array.
    """
    counter = np.uint64(step) * np.uint64(slots + 1) + np.uint64(slot)
    return splitmix64_scalar(mixed_key ^ counter)
