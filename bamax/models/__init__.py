"""The networks, their checkpoint format, and the shipped weights (``*.safetensors`` here).

- :mod:`~bamax.models.paper_network`: the paper's Q-network (its table of layers);
- :mod:`~bamax.models.move_scorer`: this project's move scorer (one small MLP per move, torch);
- :mod:`~bamax.models.move_weights`: the same scorer as numpy arrays and a compiled forward
  pass (inference without torch);
- :mod:`~bamax.models.checkpoint`: ``bamax-policy/1`` files - safetensors weights and a JSON
  sidecar, read as untrusted input (SPEC section 7).

``bamax_g12.safetensors`` (``bamax``) and ``bamax_paper_g10.safetensors`` (``bamax-paper``) are
the shipped models. Training lives above the explorers, in :mod:`bamax.learner`.
"""
