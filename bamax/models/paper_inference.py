"""The paper's Q-network at inference: the numbers of ``forward_parts``, for less work.

``bamax-paper`` calls its network once per step for every deciding agent of every maze
(:func:`bamax.explorers.learned.greedy_actions`); :meth:`BamaxQNetwork.forward_parts
<bamax.models.paper_network.BamaxQNetwork.forward_parts>` stays what training
differentiates, and :func:`q_values` is the same function computed for inference only,
**bit for bit** (records are pinned: a changed last bit could change a decision).

What makes it equal. Every sum (the Image Reshape Layer's second matrix product, the two
5x5 convolutions, the dense layers) is the very torch call of ``forward_parts``, on
operands of the same values, shapes and memory layout. The layer's first product, of the
0/1 map images, is looked up in a table of torch's own results for every 0/1 pattern an
output value can see (:func:`first_product_table`, built by the layer's own call once per
grid shape; its docstring says why that is exact). Only exact steps are rewritten,
compiled (numba) and written into reused buffers instead of torch's temporaries: the
images built from the maps, the 1x1 branches (2x2 max and min, one float32 product and
one float32 sum per value, ReLU: :func:`pointwise_relu_pool`) and each convolution's ReLU
and max-pool (:func:`relu_pool`). Rounding happens at the same steps, so the values are
the same; only the sign of a zero could differ, which no later step can tell.

The batch. torch's CPU matrix products (MKL) compute a row the same way in any batch of
at least :data:`MIN_ROWS` rows (``tests/test_paper_inference.py``), but a batch of 1, 2 or
3 rows takes other kernels, with other rounding (measured on this project's machine: every
layer, batches of 1 to 700 rows). So a caller may drop rows
whose Q it does not read (an agent with one allowed move gets it whatever Q says) as long
as the batch keeps at least :data:`MIN_ROWS` rows, or keeps every row
(:func:`rows_to_score`); the convolutions are row-independent at any batch size. Another
processor, library or thread count may pick other kernels: each process checks the fact
once for its network's shapes and its threads (:func:`dropping_rows_is_exact`) and drops
no row where it does not hold (two threads, here).
"""

from __future__ import annotations

from functools import cache, lru_cache

import numpy as np
import torch
from numba import njit

from bamax.features.observation import NUM_SHARED_CHANNELS

#: The fewest rows of a batch for which torch's matrix products give each row the bits it
#: has in any bigger batch (measured for every layer of the network; see the module doc).
MIN_ROWS = 4


#: Batch sizes :func:`dropping_rows_is_exact` tries (of a batch of ``_CHECK_ROWS`` rows).
_CHECK_SIZES = (4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 15, 16, 17, 24, 31, 32, 33, 48, 63, 64, 65, 96, 127, 128)
_CHECK_ROWS, _CHECK_MAZES = 160, 12


def dropping_rows_is_exact(image_size: int, local_size: int) -> bool:
    """Whether, on this processor, its libraries and torch's current number of threads, the
    network gives a row the bits of the full batch in batches of :data:`MIN_ROWS` or more rows.

    Checked once per process (a few milliseconds) on seeded random inputs and weights of
    the network's shapes: which kernels torch picks, and so the order of a row's sums,
    depends on the shapes, the machine and the threads, not on the values. Where it does not
    hold (measured here: two threads), :func:`bamax.explorers.learned.greedy_actions`
    computes every row, as the plain path does.
    """
    return _rows_are_batch_free(image_size, local_size, torch.get_num_threads())


@cache
def _rows_are_batch_free(image_size: int, local_size: int, threads: int) -> bool:
    from bamax.models.paper_network import BamaxQNetwork

    with torch.random.fork_rng(devices=[]), torch.inference_mode():  # (no other draw moves)
        torch.manual_seed(0)
        net = BamaxQNetwork(image_size=image_size, local_size=local_size)
        s, n = image_size, _CHECK_ROWS
        shared = torch.rand(_CHECK_MAZES, 8, s, s)
        positions, local = torch.rand(n, 2, s, s), (torch.rand(n, local_size) < 0.5).float()
        maze = torch.randint(0, _CHECK_MAZES, (n,))
        full = net.forward_parts(shared, positions, local, maze)
        for size in _CHECK_SIZES:
            keep = torch.randperm(n)[:size].sort().values
            mazes = torch.from_numpy(rows_to_score(np.isin(np.arange(_CHECK_MAZES), maze[keep].numpy())))
            index = torch.searchsorted(mazes, maze[keep])
            if not torch.equal(net.forward_parts(shared[mazes], positions[keep], local[keep], index), full[keep]):
                return False
    return True


def rows_to_score(needed: np.ndarray) -> np.ndarray:
    """Indices of the rows to compute when only ``needed (n,) bool`` rows are read.

    Every row if ``n < MIN_ROWS`` (the batch must stay the one the full computation uses),
    none if nothing is needed, else the needed rows padded with the first others up to
    ``MIN_ROWS``: in each case each computed row gets the bits of the full batch.
    """
    n = len(needed)
    if n < MIN_ROWS:
        return np.arange(n)
    rows = np.flatnonzero(needed)
    if 0 < len(rows) < MIN_ROWS:
        rows = np.sort(np.concatenate([rows, np.flatnonzero(~needed)[: MIN_ROWS - len(rows)]]))
    return rows


class Workspace:
    """Buffers reused from step to step (a fresh multi-megabyte tensor per step costs page
    faults, on a loaded machine more than the arithmetic); grown on demand, never shrunk."""

    def __init__(self) -> None:
        self.buffers: dict[str, torch.Tensor] = {}

    def get(self, name: str, shape: tuple[int, ...]) -> torch.Tensor:
        """A contiguous float32 tensor of ``shape``, the front of a buffer held by ``name``."""
        size = int(np.prod(shape))
        buffer = self.buffers.get(name)
        if buffer is None or buffer.numel() < size:
            buffer = self.buffers[name] = torch.empty(max(size, 1), dtype=torch.float32)
        return buffer[:size].view(shape)


@njit(cache=True)
def shared_images_into(seen, walls, mazes, out):
    """``out (b, 8, N)`` float32 = :func:`bamax.features.observation.shared_images` of maze
    ``mazes[i]``'s ``seen (B, N) bool`` cells and wall bytes ``walls (B, N) uint8`` (shown on
    seen cells only, as :func:`~bamax.features.observation.known_walls`)."""
    n = seen.shape[1]
    for i in range(len(mazes)):
        m = mazes[i]
        for cell in range(n):
            out[i, 0, cell] = np.float32(seen[m, cell])
            out[i, 1, cell] = np.float32(1 - seen[m, cell])
        for d in range(6):  # one channel at a time: a loop the compiler vectorises
            for cell in range(n):
                out[i, 2 + d, cell] = np.float32((walls[m, cell] >> d) & 1 & seen[m, cell])


@njit(cache=True)
def pointwise_relu_pool(x, weight, bias, out):
    """``out (n, C * K * (S/2)^2)`` = :func:`bamax.models.paper_network.pointwise_conv_relu_pool`
    of ``x (n, C, S, S)`` with kernels ``weight (C, K)``, ``bias (C, K)``, all float32.

    Per value the same two roundings: ``w * max`` (``w >= 0``) or ``w * min`` of the 2x2
    window, then ``+ b``; ReLU and the flattening order ``(c, kernel, row, col)`` as torch's.
    """
    n, c, h = x.shape[0], x.shape[1], x.shape[2] // 2
    k = weight.shape[1]
    hi = np.empty((c, h * h), dtype=np.float32)
    lo = np.empty((c, h * h), dtype=np.float32)
    for i in range(n):
        for ch in range(c):
            for r in range(h):
                for q in range(h):
                    top = x[i, ch, 2 * r, 2 * q]
                    low = top
                    for dr in range(2):
                        for dq in range(2):
                            v = x[i, ch, 2 * r + dr, 2 * q + dq]
                            top = max(top, v)
                            low = min(low, v)
                    hi[ch, r * h + q] = top
                    lo[ch, r * h + q] = low
        for ch in range(c):
            for j in range(k):
                w, b = weight[ch, j], bias[ch, j]
                window = hi[ch] if w >= 0 else lo[ch]
                start = (ch * k + j) * h * h
                for p in range(h * h):  # contiguous: the compiler vectorises it
                    value = w * window[p] + b
                    out[i, start + p] = value if value > 0 else 0.0


@njit(cache=True)
def relu_pool(x, size, out):
    """``out (n, C, H/size, W/size)`` = ``max_pool2d(relu(x), size)`` of ``x (n, C, H, W)``:
    the window's maximum, then ReLU (the same value: ReLU is monotone)."""
    n, c, rows, cols = x.shape[0], x.shape[1], out.shape[2], out.shape[3]
    best = np.empty(cols, dtype=x.dtype)
    for i in range(n):
        for ch in range(c):
            for r in range(rows):
                for q in range(cols):
                    best[q] = x[i, ch, r * size, q * size]
                for dr in range(size):  # the window's rows in memory order
                    for q in range(cols):
                        for dq in range(size):
                            best[q] = max(best[q], x[i, ch, r * size + dr, q * size + dq])
                for q in range(cols):
                    out[i, ch, r, q] = best[q] if best[q] > 0 else 0.0


#: The most input rows an output row of the Image Reshape Layer may cover for its first
#: product to be looked up (:func:`first_product_table`; 5 at G60, 7 at G100).
MAX_SUPPORT = 8


@lru_cache(maxsize=16)
def first_product_table(reshape, rows: int, cols: int):
    """``(start, length, table)`` such that ``(a_rows @ images)[s, c]`` of a 0/1 image is
    ``table[s, c, p]``, ``p`` the bits of ``images[start[s] : start[s] + length[s], c]``;
    None where an output row covers more than :data:`MAX_SUPPORT` input rows.

    Why it is exact: the products are weights times 0 or 1, so an output value is the
    layer's own sum of the weights of the 1s, in its own order; it depends on the 0/1
    pattern of the rows the weights cover and on nothing else (the other rows add exact
    zeros). So the table is torch's own first product of every pattern, computed once per
    grid shape by the layer's own call (``tests/test_paper_inference.py`` checks random
    images of many grid shapes against the layer).
    """
    a_rows, _ = reshape.matrices(rows, cols)
    covered = (a_rows != 0).numpy()
    start, length = covered.argmax(1), covered.sum(1)
    gaps = any(not covered[s, a : a + n].all() for s, (a, n) in enumerate(zip(start, length)))
    if length.max() > MAX_SUPPORT or gaps:
        return None
    patterns = 1 << int(length.max())
    bits = torch.from_numpy(((np.arange(patterns)[:, None] >> np.arange(length.max())) & 1).astype(np.float32))
    table = np.empty((len(start), cols, patterns), dtype=np.float32)
    for s, (a, n) in enumerate(zip(start, length)):
        images = torch.zeros(1, patterns, rows, cols)
        images[0, :, a : a + n, :] = bits[:, :n, None]
        table[s] = (a_rows @ images)[0, :, s, :].T.numpy()
    return start.astype(np.int64), length.astype(np.int64), table


@njit(cache=True)
def first_product_into(seen, walls, mazes, cols, start, length, table, out):
    """``out (b, 8, S, cols)`` = ``a_rows @`` the shared images of ``mazes`` (those of
    :func:`shared_images_into`), looked up in :func:`first_product_table`'s ``table``."""
    patterns = np.empty((NUM_SHARED_CHANNELS, cols), dtype=np.int64)
    for i in range(len(mazes)):
        m = mazes[i]
        for s in range(len(start)):
            patterns[:] = 0
            for j in range(length[s]):  # bit j of a pattern: the cell j rows below start[s]
                row = (start[s] + j) * cols
                for c in range(cols):  # branch-free over a row of cells: vectorised
                    seen_here = np.int64(seen[m, row + c])
                    wall = np.int64(walls[m, row + c]) * seen_here
                    patterns[0, c] |= seen_here << j
                    patterns[1, c] |= (1 - seen_here) << j
                    for d in range(6):
                        patterns[2 + d, c] |= ((wall >> d) & 1) << j
            for ch in range(NUM_SHARED_CHANNELS):
                for c in range(cols):
                    out[i, ch, s, c] = table[s, c, patterns[ch, c]]


def resized_shared(net, seen: np.ndarray, walls: np.ndarray, mazes: np.ndarray, rows: int, cols: int, work):
    """``(b, 8, S, S)``: the Image Reshape Layer's output of the shared images of ``mazes``:
    its first product looked up (:func:`first_product_table`) or computed on the images
    (:func:`shared_images_into`), then its second product, the layer's own call."""
    b, size = len(mazes), net.reshape.size
    lookup = first_product_table(net.reshape, rows, cols)
    if lookup is None:
        images = work.get("images", (b, NUM_SHARED_CHANNELS, rows * cols))
        shared_images_into(seen, walls, mazes, images.numpy())
        return net.reshape(images.view(b, NUM_SHARED_CHANNELS, rows, cols))
    start, length, table = lookup
    first = work.get("first", (b, NUM_SHARED_CHANNELS, size, cols))
    first_product_into(seen, walls, mazes, cols, start, length, table, first.numpy())
    return first @ net.reshape.matrices(rows, cols)[1].T


def _kernels(net, half: slice, channels: int) -> tuple[np.ndarray, np.ndarray]:
    """The 1x1 branches' weights and biases ``(channels, 32)`` of the kernels ``half``."""
    weight = net.maps.weight.detach()[half].reshape(channels, -1).numpy()
    return weight, net.maps.bias.detach()[half].reshape(channels, -1).numpy()


def _maps(net, x: torch.Tensor, half: slice, name: str, work) -> torch.Tensor:
    """The 1x1 branches of ``x (n, 2, S, S)``: ``half`` picks the kernels of its channels."""
    weight, bias = _kernels(net, half, x.shape[1])
    out = work.get(name, (x.shape[0], weight.size * (x.shape[-1] // 2) ** 2))
    pointwise_relu_pool(x.numpy(), weight, bias, out.numpy())
    return out


@njit(cache=True)
def position_maps_into(pos_row, pos_col, a_rows, a_cols, maze, agent, weight, bias, out):
    """``out (n, 2 * K * (S/2)^2)``: the own / other 1x1 branches of agent ``agent[i]`` of
    maze ``maze[i]``, whose agents stand on ``(pos_row, pos_col) (b, k)``, from the Image
    Reshape Layer's matrices ``a_rows (S, rows)``, ``a_cols (S, cols)``.

    The images are :meth:`~bamax.models.paper_network.ImageReshape.point_images`' (one
    float32 product per pixel), ``other`` the maze's sum over agents in agent order (as
    torch sums up to 17 of them; ``tests/test_paper_inference.py``) less ``own``; then
    :func:`pointwise_relu_pool`.
    """
    size = a_rows.shape[0]
    images = np.empty((1, 2, size, size), dtype=np.float32)
    for i in range(len(maze)):
        m, a = maze[i], agent[i]
        for s in range(size):
            for t in range(size):
                total = a_rows[s, pos_row[m, 0]] * a_cols[t, pos_col[m, 0]]
                for j in range(1, pos_row.shape[1]):
                    total += a_rows[s, pos_row[m, j]] * a_cols[t, pos_col[m, j]]
                own = a_rows[s, pos_row[m, a]] * a_cols[t, pos_col[m, a]]
                images[0, 0, s, t] = own
                images[0, 1, s, t] = total - own
        pointwise_relu_pool(images, weight, bias, out[i : i + 1])


#: The most agents a maze may have for :func:`position_maps_into`: torch sums up to 17
#: images in order, more in another order (measured; ``tests/test_paper_inference.py``).
SEQUENTIAL_SUM_AGENTS = 16


def position_maps(net, pos: np.ndarray, maze: np.ndarray, agent: np.ndarray, rows: int, cols: int, work):
    """``(n, 4096)``: the own / other 1x1 branches (``forward_parts``' ``maps_agent``) of
    agent ``agent[i]`` of maze row ``maze[i]`` of ``pos (b, k)`` (flat cells), without
    building the position images as tensors (:func:`position_maps_into`), or with them
    (torch's sum) for more than :data:`SEQUENTIAL_SUM_AGENTS` agents."""
    half = net.maps.weight.shape[0] // 2
    if pos.shape[1] > SEQUENTIAL_SUM_AGENTS:
        images = net.reshape.point_images(torch.from_numpy(pos), rows, cols)
        own = images[torch.from_numpy(maze), torch.from_numpy(agent)]
        other = images.sum(1)[torch.from_numpy(maze)] - own
        return _maps(net, torch.stack([own, other], 1), slice(half, 2 * half), "maps_agent", work)
    a_rows, a_cols = (m.numpy() for m in net.reshape.matrices(rows, cols))
    weight, bias = _kernels(net, slice(half, 2 * half), 2)
    out = work.get("maps_agent", (len(maze), weight.size * (net.reshape.size // 2) ** 2))
    position_maps_into(pos // cols, pos % cols, a_rows, a_cols, maze, agent, weight, bias, out.numpy())
    return out


def _conv_relu_pool(conv, x: torch.Tensor, name: str, work) -> torch.Tensor:
    """``max_pool2d(relu(conv(x)), 4)``: torch's convolution, then :func:`relu_pool`."""
    y = conv(x)
    n, c, h, w = y.shape
    out = work.get(name, (n, c, h // 4, w // 4))
    relu_pool(y.numpy(), 4, out.numpy())
    return out


def q_values(
    net, shared: torch.Tensor, positions: torch.Tensor, local: torch.Tensor, maze: torch.Tensor, work=None
) -> torch.Tensor:
    """``forward_parts(shared, positions, local, maze)`` bit for bit (values), at inference.

    Call under ``torch.inference_mode()``.
    """
    work = Workspace() if work is None else work
    half = net.maps.weight.shape[0] // 2  # the kernels of explored, unexplored; then own, other
    maps_agent = _maps(net, positions, slice(half, 2 * half), "maps_agent", work)
    return q_from_agent_maps(net, shared, maps_agent, local, maze, work)


def q_from_agent_maps(
    net, shared: torch.Tensor, maps_agent: torch.Tensor, local: torch.Tensor, maze: torch.Tensor, work
) -> torch.Tensor:
    """:func:`q_values` given its agents' 1x1 branches ``maps_agent (n, 4096)`` (of
    :func:`position_maps`). The dense part is ``forward_parts``'s own code
    (:meth:`~bamax.models.paper_network.BamaxQNetwork.head`), on operands of the same layout."""
    half = net.maps.weight.shape[0] // 2
    maps_shared = _maps(net, shared[:, :2], slice(0, half), "maps_shared", work)
    walls = _conv_relu_pool(net.walls1, shared[:, 2:], "walls1", work)
    walls = _conv_relu_pool(net.walls2, walls, "walls2", work).flatten(1)
    return net.head(maps_shared, maps_agent, walls, local, maze)
