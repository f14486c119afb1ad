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


#: The fixed files a training run writes in its ``--out`` folder (both recipes).
RUN_OUTPUTS = ("config.json", "summary.json", "model.safetensors", "model.json", "best.safetensors", "best.json")


def main(args) -> int:
    """``bamax train``: run the recipe ``args.recipe`` names, once its outputs are known writable."""
    from bamax.core.files import check_output_folder

    check_output_folder(args.out, RUN_OUTPUTS)
    return _recipe(args).main(args)
