"""The BAMAX Q-network, layer for layer as the paper's Table ("Processing Steps").

======================  =====================================================  ===========
input                   layers                                                 out (S=16)
======================  =====================================================  ===========
Image Reshape Layer     any ``rows x cols`` image -> ``S x S`` (area weights)  10 x S x S
explored image          Conv 1x1 x32, ReLU, MaxPool 2x2                        32 x 8 x 8
unexplored image        Conv 1x1 x32, ReLU, MaxPool 2x2                        32 x 8 x 8
own position image      Conv 1x1 x32, ReLU, MaxPool 2x2                        32 x 8 x 8
other agents image      Conv 1x1 x32, ReLU, MaxPool 2x2                        32 x 8 x 8
walls image (6 ch.)     Conv 5x5 x32, ReLU, MaxPool 4x4, Conv 5x5 x64, ReLU,   64 x 1 x 1
                        MaxPool 4x4
flatten + concatenate   all of the above                                       8256
local observation (18)  Dense 62, ReLU, Dense 32, ReLU                         32
aggregation             Dense 32, ReLU                                         32
action layer            Dense 6, linear: Q-values of the six moves             6
======================  =====================================================  ===========

Choices where the paper is silent (documented, tested):

* **Image Reshape Layer**: a fixed linear resampling by *area* weights: output pixel
  ``(s, t)`` is the area-weighted mean of the input pixels its footprint covers (the
  exact generalisation of average pooling to non-integer ratios; it upsamples G10 and
  downsamples G60 alike). Being linear and separable it is two small matrix products,
  ``A_rows @ X @ A_cols.T``, cached per grid shape, so one network serves every size.
* The four 1x1 branches are one grouped convolution (``groups=4``): mathematically the
  four separate convolutions of the table, one kernel call.
* 5x5 convolutions use ``padding=2`` ("same"); the walls image has six channels (one per
  side, see :mod:`bamax.features.observation`).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from bamax.features.observation import LOCAL_OBS_SIZE, NUM_IMAGE_CHANNELS

NUM_ACTIONS = 6
DEFAULT_IMAGE_SIZE = 16
#: Image channels shared by a maze's agents: explored, unexplored, walls E..SE.
NON_AGENT_CHANNELS = [0, 1, 4, 5, 6, 7, 8, 9]


def area_weights(source: int, target: int) -> np.ndarray:
    """``(target, source)`` float32: row ``s`` averages the source pixels output pixel ``s`` covers."""
    scale = source / target
    lo = np.arange(target)[:, None] * scale
    hi = lo + scale
    pixel = np.arange(source)[None, :]
    overlap = np.clip(np.minimum(hi, pixel + 1) - np.maximum(lo, pixel), 0.0, None)
    return (overlap / scale).astype(np.float32)


@lru_cache(maxsize=64)
def _area_tensor(source: int, target: int) -> torch.Tensor:
    return torch.from_numpy(area_weights(source, target))


class ImageReshape(nn.Module):
    """The paper's Image Reshape Layer: ``(n, c, rows, cols)`` -> ``(n, c, S, S)``."""

    def __init__(self, size: int):
        super().__init__()
        self.size = size

    def matrices(self, rows: int, cols: int) -> tuple[torch.Tensor, torch.Tensor]:
        return _area_tensor(rows, self.size), _area_tensor(cols, self.size)

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        a_rows, a_cols = self.matrices(images.shape[-2], images.shape[-1])
        return a_rows @ images @ a_cols.T

    def point_images(self, cells: torch.Tensor, rows: int, cols: int) -> torch.Tensor:
        """The resized image of a single 1 on each cell (flat index), ``(*cells.shape, S, S)``.

        Equal to ``forward`` of a one-hot image (the layer is linear and separable), at the
        cost of one outer product: how the explorer builds position images at G60 cheaply.
        """
        a_rows, a_cols = self.matrices(rows, cols)
        r, c = cells // cols, cells % cols
        return a_rows.T[r].unsqueeze(-1) * a_cols.T[c].unsqueeze(-2)


class BamaxQNetwork(nn.Module):
    """Q(s, .) for the six moves from the paper's six sub-states (see the module table)."""

    def __init__(self, image_size: int = DEFAULT_IMAGE_SIZE, local_size: int = LOCAL_OBS_SIZE):
        super().__init__()
        if image_size < 16 or image_size % 2:
            raise ValueError(f"image_size must be an even number >= 16, got {image_size}")
        self.image_size = s = image_size
        self.reshape = ImageReshape(s)
        # Explored, unexplored, own, other: Conv 1x1 x32 each, as one grouped convolution.
        self.maps = nn.Conv2d(4, 4 * 32, kernel_size=1, groups=4)
        self.walls1 = nn.Conv2d(6, 32, kernel_size=5, padding=2)
        self.walls2 = nn.Conv2d(32, 64, kernel_size=5, padding=2)
        self.local_size = local_size  # 18 (the paper) or 24 (extended, see observation)
        self.local1 = nn.Linear(local_size, 62)
        self.local2 = nn.Linear(62, 32)
        self.flat_size = 4 * 32 * (s // 2) ** 2 + 64 * (s // 4 // 4) ** 2
        self.aggregate = nn.Linear(self.flat_size + 32, 32)
        self.action = nn.Linear(32, NUM_ACTIONS)

    def forward(self, images: torch.Tensor, local: torch.Tensor) -> torch.Tensor:
        """``images (n, 10, rows, cols)`` of any grid shape, ``local (n, 18)`` -> ``(n, 6)``."""
        return self.forward_resized(self.reshape(images), local)

    def forward_resized(self, resized: torch.Tensor, local: torch.Tensor) -> torch.Tensor:
        """The network after the Image Reshape Layer: ``resized (n, 10, S, S)``."""
        index = torch.arange(len(resized))
        return self.forward_parts(resized[:, NON_AGENT_CHANNELS], resized[:, 2:4], local, index)

    def forward_parts(
        self, shared: torch.Tensor, positions: torch.Tensor, local: torch.Tensor, maze: torch.Tensor
    ) -> torch.Tensor:
        """The same network with the per-maze work done once per maze (identical result).

        Explored, unexplored and walls images are the same for every agent of a maze, so
        their branches run on ``shared (b, 8, S, S)`` (explored, unexplored, six walls) and
        are gathered per agent by ``maze (n,)``; only the own / other position branches and
        the dense layers run per agent (``positions (n, 2, S, S)``, ``local (n, 18)``).
        """
        weight, bias = self.maps.weight, self.maps.bias
        assert bias is not None  # nn.Conv2d has a bias unless built with bias=False
        maps_shared = pointwise_conv_relu_pool(shared[:, :2], weight[:64], bias[:64])
        maps_agent = pointwise_conv_relu_pool(positions, weight[64:], bias[64:])
        walls = F.max_pool2d(F.relu(self.walls1(shared[:, 2:])), 4)
        walls = F.max_pool2d(F.relu(self.walls2(walls)), 4).flatten(1)
        return self.head(maps_shared, maps_agent, walls, local, maze)

    def head(
        self, maps_shared: torch.Tensor, maps_agent: torch.Tensor, walls: torch.Tensor, local: torch.Tensor, maze
    ) -> torch.Tensor:
        """The dense layers after the image branches: the local branch, the aggregation and
        the action layer (``maps_shared``, ``walls`` per maze, the rest per agent)."""
        near = F.relu(self.local2(F.relu(self.local1(local))))
        # The aggregation layer is linear: its shared columns are applied once per maze.
        w_agg = self.aggregate.weight
        n_maps = maps_shared.shape[1]
        shared_part = maps_shared @ w_agg[:, :n_maps].T + walls @ w_agg[:, 2 * n_maps : 2 * n_maps + walls.shape[1]].T
        agent_part = maps_agent @ w_agg[:, n_maps : 2 * n_maps].T + near @ w_agg[:, 2 * n_maps + walls.shape[1] :].T
        hidden = F.relu(shared_part[maze] + agent_part + self.aggregate.bias)
        return self.action(hidden)


def pointwise_conv_relu_pool(x: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor) -> torch.Tensor:
    """``MaxPool2x2(ReLU(Conv1x1_grouped(x)))`` flattened, computed on the pooled input.

    Each of the 32 kernels per input channel is a scalar map ``w * x + b``, monotone in
    ``x``: its 2x2 maximum is ``w * max(x) + b`` for ``w >= 0`` and ``w * min(x) + b``
    otherwise, and ReLU commutes with max. So pooling the few input channels first gives
    bit-for-bit the table's result at 1/32 of the pooling work (float rounding is monotone).
    ``x (n, C, S, S)``, ``weight (32C, 1, 1, 1)`` -> ``(n, 32C * (S/2)^2)``.
    """
    n, c, h, w = x.shape
    hi = F.max_pool2d(x, 2).unsqueeze(2)  # (n, C, 1, S/2, S/2)
    lo = -F.max_pool2d(-x, 2).unsqueeze(2)
    kernels = weight.view(1, c, -1, 1, 1)
    out = torch.where(kernels >= 0, kernels * hi, kernels * lo) + bias.view(1, c, -1, 1, 1)
    return F.relu(out).flatten(1)


def architecture(net: BamaxQNetwork) -> dict:
    """What a checkpoint must say to rebuild ``net`` (checked on load)."""
    return {
        "name": "bamax-q",
        "image_size": net.image_size,
        "image_channels": NUM_IMAGE_CHANNELS,
        "local_size": net.local_size,
    }
