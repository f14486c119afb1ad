"""The base layer every other one may use; it imports nothing of bamax.

- :mod:`~bamax.core.errors`: :class:`BamaxError` (bad input, a ``ValueError``) and its kinds;
- :mod:`~bamax.core.files`: atomic writes (write to a temporary file, then rename);
- :mod:`~bamax.core.untrusted`: the one way to read a file someone else made (limits, JSON depth, field types);
- :mod:`~bamax.core.rng`: seeded tie-break keys (splitmix64), in numpy and inside kernels;
- :mod:`~bamax.core.seeds`: the disjoint maze-seed ranges (training, evaluation, validation).
"""
