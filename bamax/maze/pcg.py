"""numpy's seeded random stream, compiled: ``default_rng([seed, stream])`` draw for draw.

Mazes, shapes and start cells are defined by the draws of
``numpy.random.default_rng([seed, stream])`` (a ``SeedSequence`` feeding a ``PCG64``).
Making a ``Generator`` costs tens of microseconds, and a numba kernel that is handed one
pays as much again to unbox it, more than a whole G10 maze. So this module restates, in
numba, exactly what numpy does, and a maze kernel carries its stream as a plain
``(6,)`` uint64 array (:func:`stream_state`):

- ``SeedSequence``'s entropy mixing and ``generate_state`` (numpy's
  ``bit_generator.pyx``), and ``PCG64``'s seeding, 128-bit LCG step and XSL-RR output,
  with its buffered ``next_uint32`` (numpy's ``pcg64.h``);
- the draws the generators use: ``random`` (``next_double``), ``permutation`` /
  ``shuffle`` of a 1-D array (Fisher-Yates from the top, each index by
  ``random_interval``: masked rejection on ``next_uint32``), ``integers(n)`` (Lemire's
  method on ``next_uint32``) and ``choice(n, size, replace=False)`` (Floyd's algorithm
  then a shuffle, or a tail shuffle for more than 10 000 cells).

State layout: ``[state_hi, state_lo, inc_hi, inc_lo, has_uint32, uinteger]``.
``tests/test_maze_compiled.py`` checks every function here against numpy's own, draw by
draw, on many seeds (including seeds of several 32-bit words).
Bounds of ``integers`` and ``choice`` are below 2**32 (a grid has at most 40 000 cells).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from bamax.core.errors import MazeError

_U = np.uint64
_M32 = _U(0xFFFFFFFF)
_0, _1, _2, _4, _8, _11, _16 = _U(0), _U(1), _U(2), _U(4), _U(8), _U(11), _U(16)
_32, _58, _63, _64 = _U(32), _U(58), _U(63), _U(64)
# SeedSequence's hash constants (numpy/random/bit_generator.pyx).
_INIT_A, _MULT_A = _U(0x43B0D7E5), _U(0x931E8875)
_INIT_B, _MULT_B = _U(0x8B51F9DD), _U(0x58F38DED)
_MIX_L, _MIX_R = _U(0xCA01F9DD), _U(0x4973F715)
_POOL = 4
# PCG64's 128-bit multiplier (PCG_DEFAULT_MULTIPLIER_128).
_MUL_HI, _MUL_LO = _U(2549297995355413924), _U(4865540595714422341)
_TO_DOUBLE = 1.0 / 9007199254740992.0
#: Rooms' ``choice`` switches from Floyd's algorithm to a tail shuffle above this many cells.
_FLOYD_LIMIT = 10000


def seed_words(seed: int, stream: int) -> np.ndarray:
    """``SeedSequence([seed, stream])``'s entropy: each integer as little-endian 32-bit words."""
    words = []
    for value in (int(seed), int(stream)):
        if value < 0:
            raise MazeError(f"seed must be a non-negative integer, got {value}")
        words.append(value & 0xFFFFFFFF)
        value >>= 32
        while value:
            words.append(value & 0xFFFFFFFF)
            value >>= 32
    return np.array(words, dtype=np.uint32)


def stream_state(seed: int, stream: int) -> np.ndarray:
    """The ``(6,)`` uint64 state of ``default_rng([seed, stream])`` (module docstring)."""
    return seeded_state(seed_words(seed, stream))


@njit(cache=True)
def _hashmix(value, hash_const):
    """SeedSequence's ``hashmix``; ``hash_const`` is a one-element array it advances."""
    value = (value ^ hash_const[0]) & _M32
    hash_const[0] = (hash_const[0] * _MULT_A) & _M32
    value = (value * hash_const[0]) & _M32
    return value ^ (value >> _16)


@njit(cache=True)
def _mix(x, y):
    result = (_MIX_L * x - _MIX_R * y) & _M32
    return result ^ (result >> _16)


@njit(cache=True, inline="always")
def _mul128(a_hi, a_lo, b_hi, b_lo):
    """``(a * b) mod 2**128`` on ``(hi, lo)`` uint64 halves."""
    x0, x1 = a_lo & _M32, a_lo >> _32
    y0, y1 = b_lo & _M32, b_lo >> _32
    p00, p01, p10, p11 = x0 * y0, x0 * y1, x1 * y0, x1 * y1
    mid = (p00 >> _32) + (p01 & _M32) + (p10 & _M32)
    hi = p11 + (p01 >> _32) + (p10 >> _32) + (mid >> _32)
    return hi + a_hi * b_lo + a_lo * b_hi, a_lo * b_lo


@njit(cache=True, inline="always")
def _advance(hi, lo, inc_hi, inc_lo):
    """One PCG64 step on the 128-bit state ``(hi, lo)``, ``state * MULT + inc`` (mod 2**128),
    and the new state's XSL-RR output: ``(hi, lo, output)``."""
    mul_hi, mul_lo = _mul128(hi, lo, _MUL_HI, _MUL_LO)
    lo = mul_lo + inc_lo
    hi = mul_hi + inc_hi + (_1 if lo < mul_lo else _0)
    value = hi ^ lo
    rot = hi >> _58
    return hi, lo, (value >> rot) | (value << ((_64 - rot) & _63))


@njit(cache=True, inline="always")
def _step(state):
    """One PCG64 LCG step of a state array."""
    state[0], state[1], _ = _advance(state[0], state[1], state[2], state[3])


@njit(cache=True, inline="always")
def _mask_of(limit):
    """All ones up to ``limit``'s highest set bit (numpy's mask of ``random_interval``)."""
    mask = limit | (limit >> _1)
    mask |= mask >> _2
    mask |= mask >> _4
    mask |= mask >> _8
    mask |= mask >> _16
    return mask | (mask >> _32)


@njit(cache=True)
def _entropy_pool(words):
    """``SeedSequence(entropy=words)``'s mixed pool of four 32-bit words (``words``: uint32)."""
    hash_const = np.array([_INIT_A])
    pool = np.zeros(_POOL, dtype=np.uint64)
    for i in range(_POOL):
        pool[i] = _hashmix(_U(words[i]) if i < len(words) else _0, hash_const)
    for src in range(_POOL):
        for dst in range(_POOL):
            if src != dst:
                pool[dst] = _mix(pool[dst], _hashmix(pool[src], hash_const))
    for src in range(_POOL, len(words)):
        for dst in range(_POOL):
            pool[dst] = _mix(pool[dst], _hashmix(_U(words[src]), hash_const))
    return pool


@njit(cache=True)
def _generate_state(pool, count):
    """``SeedSequence.generate_state(count, np.uint64)`` of the pool: ``2 * count`` 32-bit
    words cycling over the pool, paired little-endian."""
    seed = np.zeros(count, dtype=np.uint64)
    hc = _INIT_B
    for i in range(2 * count):
        value = (pool[i % _POOL] ^ hc) & _M32
        hc = (hc * _MULT_B) & _M32
        value = (value * hc) & _M32
        value ^= value >> _16
        seed[i // 2] |= value << (_32 * _U(i % 2))
    return seed


@njit(cache=True)
def sequence_word(words):
    """``SeedSequence(entropy=words).generate_state(1, np.uint64)[0]`` (``words``: uint32)."""
    return _generate_state(_entropy_pool(words), 1)[0]


@njit(cache=True)
def int_words(values, out):
    """Each non-negative int64 of ``values`` as its little-endian 32-bit words (numpy's
    ``SeedSequence`` entropy of a list of integers; 0 is one word), written to ``out``
    (room for two words each); returns ``out``'s used prefix."""
    count = 0
    for value in values:
        word = _U(value)
        out[count] = word & _M32
        count += 1
        word >>= _32
        while word:
            out[count] = word & _M32
            count += 1
            word >>= _32
    return out[:count]


@njit(cache=True)
def seeded_state(words):
    """``PCG64(SeedSequence(entropy=words))``'s state (``words``: uint32 entropy words)."""
    # generate_state(4, uint64): eight 32-bit words cycling over the pool.
    seed = _generate_state(_entropy_pool(words), 4)
    # pcg64_set_seed: initstate (seed[0], seed[1]), initseq (seed[2], seed[3]) as (hi, lo).
    state = np.zeros(6, dtype=np.uint64)
    state[2] = (seed[2] << _1) | (seed[3] >> _63)
    state[3] = (seed[3] << _1) | _1
    _step(state)
    lo = state[1] + seed[1]
    state[0] = state[0] + seed[0] + (_1 if lo < state[1] else _0)
    state[1] = lo
    _step(state)
    return state


@njit(cache=True, inline="always")
def next_uint64(state):
    """PCG64's next 64-bit output (step, then XSL-RR of the new state)."""
    state[0], state[1], value = _advance(state[0], state[1], state[2], state[3])
    return value


@njit(cache=True, inline="always")
def next_uint32(state):
    """numpy's buffered 32-bit draw: the low half of a 64-bit output, then its high half."""
    if state[4]:
        state[4] = _0
        return state[5]
    value = next_uint64(state)
    state[4] = _1
    state[5] = value >> _32
    return value & _M32


@njit(cache=True, inline="always")
def next_double(state):
    """``Generator.random()``: the top 53 bits of a 64-bit output, in ``[0, 1)``."""
    return np.float64(next_uint64(state) >> _11) * _TO_DOUBLE


@njit(cache=True)
def skip_doubles(state, count):
    """Advance past ``count`` doubles (draws numpy made in a block and never used)."""
    for _ in range(count):
        _step(state)


@njit(cache=True, inline="always")
def interval(state, top):
    """numpy's ``random_interval``: uniform in ``0..top`` by masked rejection (``shuffle``'s draw)."""
    if top == 0:
        return 0
    limit = _U(top)
    mask = _mask_of(limit)
    if limit <= _M32:
        value = next_uint32(state) & mask
        while value > limit:
            value = next_uint32(state) & mask
    else:
        value = next_uint64(state) & mask
        while value > limit:
            value = next_uint64(state) & mask
    return np.int64(value)


@njit(cache=True, inline="always")
def bounded(state, top):
    """numpy's ``random_bounded_uint64`` (Lemire, 32-bit path): uniform in ``0..top``, top < 2**32
    (``integers(top + 1)`` and ``choice``'s draw)."""
    if top == 0:
        return 0
    excl = _U(top) + _1
    product = next_uint32(state) * excl
    leftover = product & _M32
    if leftover < excl:
        threshold = (_M32 - _U(top)) % excl
        while leftover < threshold:
            product = next_uint32(state) * excl
            leftover = product & _M32
    return np.int64(product >> _32)


@njit(cache=True)
def shuffle(state, x):
    """``Generator.shuffle`` of a 1-D array (shorter than 2**32), in place (so
    ``permutation(x)`` on a copy): :func:`interval` for ``i = len - 1 .. 1``, swap.

    The stream is kept in local variables for the whole loop (written back at the end),
    which makes the large shuffles of a maze about 1.5x faster than through the array.
    """
    hi, lo, inc_hi, inc_lo, has, held = state[0], state[1], state[2], state[3], state[4], state[5]
    for i in range(len(x) - 1, 0, -1):
        limit = _U(i)
        mask = _mask_of(limit)
        while True:  # next_uint32 & mask until it is at most i
            if has:
                has, word = _0, held
            else:
                hi, lo, value = _advance(hi, lo, inc_hi, inc_lo)
                has, held, word = _1, value >> _32, value & _M32
            word &= mask
            if word <= limit:
                break
        j = np.int64(word)
        x[i], x[j] = x[j], x[i]
    state[0], state[1], state[4], state[5] = hi, lo, has, held


@njit(cache=True)
def permutation(state, n):
    """``Generator.permutation(n)``: a shuffled ``arange(n)``."""
    order = np.arange(n)
    shuffle(state, order)
    return order


@njit(cache=True)
def choice_indices(state, pop, size):
    """``Generator.choice(pop, size, replace=False)``'s indices (numpy's ``_generator.pyx``)."""
    if pop > _FLOYD_LIMIT and size > pop // 50:
        idx = np.arange(pop)  # tail shuffle: the last ``size`` slots
        for i in range(pop - 1, max(pop - size, 1) - 1, -1):
            j = bounded(state, i)
            idx[i], idx[j] = idx[j], idx[i]
        return idx[pop - size :].copy()
    idx = np.empty(size, dtype=np.int64)
    mask = 1  # smallest power of two above 1.2 * size, less one (numpy's _gen_mask)
    set_size = int(1.2 * size)
    while mask < set_size:
        mask = (mask << 1) | 1
    table = np.full(mask + 1, -1, dtype=np.int64)
    for j in range(pop - size, pop):
        value = bounded(state, j)
        loc = value & mask
        while table[loc] != -1 and table[loc] != value:
            loc = (loc + 1) & mask
        if table[loc] == -1:
            table[loc] = value
            idx[j - pop + size] = value
        else:  # drawn before: take j itself
            loc = j & mask
            while table[loc] != -1:
                loc = (loc + 1) & mask
            table[loc] = j
            idx[j - pop + size] = j
    for i in range(size - 1, 0, -1):
        k = bounded(state, i)
        idx[i], idx[k] = idx[k], idx[i]
    return idx
