"""``bamax``'s Q-network: one small MLP that scores each of the six moves.

=====================  ==============================================  ============
input                  layers                                          out
=====================  ==============================================  ============
move features (6, F)   :func:`bamax.features.moves.move_features`  F per move
per move, shared       Dense ``hidden[0]``, ReLU                       32
weights                Dense ``hidden[1]``, ReLU                       32
                       Dense 1, linear: Q of that move                 1
=====================  ==============================================  ============

The same weights score all six moves, from features that do not depend on the
direction's name or the grid's size, so the network treats the hex grid's six
directions alike and plays any grid size. Q estimates minus the *team's* episode length
after the move (see :mod:`bamax.learner.rollouts`), up to a per-state constant: only the
ranking of a state's moves is used.
"""

from __future__ import annotations

import torch
from torch import nn

from bamax.features.moves import NUM_FEATURES

ARCHITECTURE = "bamax-move-q"


class MoveQNetwork(nn.Module):
    """``(n, 6, F')`` move features -> ``(n, 6)`` Q-values, from the first ``features`` columns."""

    def __init__(self, hidden: tuple[int, int] = (32, 32), features: int = NUM_FEATURES):
        super().__init__()
        self.hidden, self.features = tuple(int(h) for h in hidden), int(features)
        self.body = nn.Sequential(
            nn.Linear(self.features, self.hidden[0]),
            nn.ReLU(),
            nn.Linear(self.hidden[0], self.hidden[1]),
            nn.ReLU(),
            nn.Linear(self.hidden[1], 1),
        )

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        return self.body(features[..., : self.features]).squeeze(-1)

    def architecture(self) -> dict:
        """What a checkpoint must say to rebuild this network (checked on load)."""
        return {"name": ARCHITECTURE, "features": self.features, "hidden": list(self.hidden)}


def build(arch: dict) -> MoveQNetwork:
    """The network an architecture dict describes (``ValueError`` if it is not one)."""
    from bamax.models.move_weights import check_architecture

    features, hidden = check_architecture(arch)
    return MoveQNetwork(hidden, features)
