"""What an agent sees, as arrays: the inputs of the learned explorers and of the pocket rule.

- :mod:`~bamax.features.observation`: the paper's observation (its six sub-states), batched;
- :mod:`~bamax.features.moves`: per-move features of the move scorer - the pocket counts, the
  two-step look-ahead, nearby agents and cells.

numpy only: no torch, no explorer. An observation mode of the environments starts here.
"""
