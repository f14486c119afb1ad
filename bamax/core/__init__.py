"""The base layer every other one may use; it imports nothing of bamax.

- :mod:`~bamax.core.errors`: :class:`BamaxError` (bad input, a ``ValueError``) and its kinds;
- :mod:`~bamax.core.files`: atomic writes (write to a temporary file, then rename);
- :mod:`~bamax.core.rng`: seeded tie-break keys (splitmix64), in numpy and inside kernels;
- :mod:`~bamax.core.seeds`: the disjoint maze-seed ranges (training, evaluation, validation).
"""
