"""Seeding: every random choice in bamax flows from explicit integer seeds.

Explorers break ties with :func:`tie_keys`, a counter-based generator (SplitMix64 of
``(maze key, step, slot)``): it is vectorised over many mazes at once and yet each
maze's stream depends only on its own key, so an episode run alone
(``bamax episode``) makes exactly the choices it made inside a 100-maze benchmark
batch. A maze's key is derived from ``(run seed, maze seed, method)`` as SPEC section
5 asks.

Unreliable moves (SPEC section 10, ``stall P``) draw from their own keys,
:func:`stall_keys` of ``(run seed, maze seed)``: no method in them, so every method meets
the same stalls on the same maze, and no tie-break stream changes. Whether agent ``i``
stalls at step ``t`` is :func:`stall_draws` ``< P``: a pure function of the key, ``t``, ``k``
and ``i``, computed alike by ``World.step`` and by every compiled episode.
"""

from __future__ import annotations

import math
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


#: Tag of the stall keys' seed sequence (``zlib.crc32(b"stall")``): a stream apart from every method's.
STALL_TAG = zlib.crc32(b"stall")


def stall_keys(run_seed: int, maze_seeds: np.ndarray) -> np.ndarray:
    """``(B,)`` uint64 keys of the stall draws, one per maze, from ``(run seed, maze seed)``."""
    keys = [
        np.random.SeedSequence([int(run_seed), int(s), STALL_TAG]).generate_state(1, np.uint64)[0]
        for s in np.asarray(maze_seeds).reshape(-1)
    ]
    return np.array(keys, dtype=np.uint64)


def stall_cut(probability: float) -> np.uint64:
    """The threshold of :func:`stall_draws`: a 53-bit draw ``u`` stalls when ``u < cut``,
    ``cut = ceil(P * 2**53)``, i.e. when ``u / 2**53 < P`` (P = 0: never)."""
    return np.uint64(math.ceil(float(probability) * 2.0**53))


def stall_draws(keys: np.ndarray, step: int, num_agents: int) -> np.ndarray:
    """``(B, k)`` 53-bit uniform draws of step ``step``: agent ``i`` stalls when its draw is
    below :func:`stall_cut` (``tie_keys(keys, step, (k,)) >> 11``, as ``stall_draw`` computes)."""
    return tie_keys(keys, step, (num_agents,)) >> np.uint64(11)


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
