"""One replay buffer shared by every agent (the paper's centralized training).

A numpy ring buffer of transitions ``(s, a, R, gamma^tau, s', done)`` from the steps where
the **network** chose the move; backtracking steps are planner moves and never stored
(their rewards are folded into the transition of the network's last choice, see
:mod:`bamax.learner.paper.train`). States are stored compactly (:class:`CompactState`:
explored bits, known wall bytes, agent cells, whose view) plus the 18-value local
observation and the action mask, so 100 000 G10 transitions take about 50 MB; images
are rebuilt for each sampled batch. Sampling draws from a seeded ``numpy.random.Generator``
owned by the caller, so a run is reproducible and resumable (:meth:`state_dict`).
"""

from __future__ import annotations

import numpy as np

from bamax.features.observation import LOCAL_OBS_SIZE, CompactState

_STATE_FIELDS = ("explored", "walls", "pos", "agent", "local", "mask")


class ReplayBuffer:
    """Ring buffer of ``capacity`` transitions on a grid of ``num_cells`` cells, ``k`` agents."""

    def __init__(self, capacity: int, num_cells: int, num_agents: int, local_size: int = LOCAL_OBS_SIZE):
        if capacity < 1:
            raise ValueError("replay capacity must be positive")
        self.capacity = capacity
        self.size = 0
        self.cursor = 0
        self.arrays: dict[str, np.ndarray] = {}
        for prefix in ("s_", "next_"):
            self.arrays[prefix + "explored"] = np.zeros((capacity, num_cells), dtype=bool)
            self.arrays[prefix + "walls"] = np.zeros((capacity, num_cells), dtype=np.uint8)
            self.arrays[prefix + "pos"] = np.zeros((capacity, num_agents), dtype=np.int32)
            self.arrays[prefix + "agent"] = np.zeros(capacity, dtype=np.int16)
            self.arrays[prefix + "local"] = np.zeros((capacity, local_size), dtype=np.uint8)
            self.arrays[prefix + "mask"] = np.zeros((capacity, 6), dtype=bool)
        self.arrays["action"] = np.zeros(capacity, dtype=np.int64)
        self.arrays["reward"] = np.zeros(capacity, dtype=np.float32)
        self.arrays["discount"] = np.zeros(capacity, dtype=np.float32)
        self.arrays["done"] = np.zeros(capacity, dtype=bool)

    def __len__(self) -> int:
        return self.size

    def add(self, state: dict, action, reward, discount, next_state: dict, done) -> None:
        """Append ``n`` transitions; ``state``/``next_state`` map field -> ``(n, ...)`` rows."""
        n = len(action)
        if n == 0:
            return
        slots = (self.cursor + np.arange(n)) % self.capacity
        for field in _STATE_FIELDS:
            self.arrays["s_" + field][slots] = state[field]
            self.arrays["next_" + field][slots] = next_state[field]
        self.arrays["action"][slots] = action
        self.arrays["reward"][slots] = reward
        self.arrays["discount"][slots] = discount
        self.arrays["done"][slots] = done
        self.cursor = int((self.cursor + n) % self.capacity)
        self.size = int(min(self.size + n, self.capacity))

    def sample(self, rng: np.random.Generator, batch_size: int) -> dict:
        """``batch_size`` transitions drawn uniformly (with replacement) by ``rng``."""
        if self.size == 0:
            raise ValueError("cannot sample from an empty replay buffer")
        index = rng.integers(0, self.size, size=batch_size)
        return {name: array[index] for name, array in self.arrays.items()}

    @staticmethod
    def compact(batch: dict, prefix: str) -> CompactState:
        """The :class:`CompactState` of a sampled batch's ``s_`` or ``next_`` states."""
        return CompactState(*(batch[prefix + f] for f in ("explored", "walls", "pos", "agent")))

    # -- checkpointing (plain arrays: saved with numpy, no pickle) --------------------------
    def state_dict(self) -> dict[str, np.ndarray]:
        state = {name: array[: self.size] for name, array in self.arrays.items()}
        state["_meta"] = np.array([self.capacity, self.size, self.cursor], dtype=np.int64)
        return state

    def load_state_dict(self, state: dict[str, np.ndarray]) -> None:
        capacity, size, cursor = (int(v) for v in state["_meta"])
        if capacity != self.capacity:
            raise ValueError(f"replay capacity {capacity} does not match {self.capacity}")
        for name, array in self.arrays.items():
            if state[name].shape[1:] != array.shape[1:]:
                raise ValueError(f"replay field {name} has the wrong shape")
            array[:size] = state[name]
        self.size, self.cursor = size, cursor
