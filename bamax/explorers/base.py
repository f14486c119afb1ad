"""One interface for every explorer, classical or learned, batched over mazes.

An explorer decides for all ``k`` agents of all ``B`` mazes of a :class:`~bamax.world.World`
at once: :meth:`Explorer.act` returns a ``(B, k)`` array of directions ``0..5`` (or
``STAY``). It may read the world's *known* state (``explored``, ``visited``,
``known_open``, ``pos``, ``occupied``) but never the true maze beyond the sides of
explored cells: exploration is of an unknown environment.

Ties are broken from ``keys`` (one uint64 stream per maze, :func:`bamax.core.rng.method_keys`),
so a maze's episode is the same whether it runs alone or inside a batch.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from bamax.world.lockstep import StepInfo, World


class Explorer(ABC):
    """Base class: ``reset`` once per world, then ``act`` / ``update`` every step."""

    #: The method's name in SPEC section 5 / the CLI.
    name: str = ""
    #: Whether ``run_until(world, stop)`` plays whole episodes in compiled code, with the
    #: same results as ``act`` / ``update`` step by step (:func:`bamax.runner.run_world`).
    compiled_episodes: bool = False
    #: The compiled code its episodes run (methods naming the same share their kernels, so
    #: compiling one compiles the others; ``bamax benchmark`` compiles each once, first).
    compiled_code: str | None = None
    #: Whether the method decides from each agent's own map, so that it can play a finite
    #: communication range (SPEC section 10); the others refuse one (``check_comm_range_method``).
    own_maps: bool = False

    def reset(self, world: World, keys: np.ndarray) -> None:
        """Start a new batch of episodes; ``keys`` are ``(B,)`` uint64 tie-break streams."""
        self.keys = np.asarray(keys, dtype=np.uint64)

    @abstractmethod
    def act(self, world: World) -> np.ndarray:
        """``(B, k)`` int actions for the world's current state."""

    def update(self, world: World, info: StepInfo) -> None:
        """Learn what the last step did (successful moves, collisions); default: nothing."""
