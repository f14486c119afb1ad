"""``bamax train``: the two training recipes behind one command.

- ``bamax`` (the default): the move scorer trained on rollouts (:mod:`bamax.learner.rollouts`);
- ``paper``: the paper's DQN (:mod:`bamax.learner.paper.train`).
"""

from __future__ import annotations

from bamax.learner import rollouts
from bamax.learner.paper import train


def _recipe(args):
    """The module of the recipe ``args.recipe`` names (``paper`` when the flag is absent)."""
    return rollouts if getattr(args, "recipe", "paper") == "bamax" else train


def config_from_args(args, size: int, seed: int):
    """The checked config of the recipe ``args`` names (bad input: BamaxError, nothing written)."""
    return _recipe(args).config_from_args(args, size=size, seed=seed)


def main(args) -> int:
    """``bamax train``: run the recipe ``args.recipe`` names."""
    return _recipe(args).main(args)
