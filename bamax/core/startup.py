"""A ``bamax`` command's own process: its cyclic garbage collector during start-up and at exit.

Start-up allocates about 120 000 tracked objects that live as long as the process (numpy's,
numba's and bamax's modules, numba's typing registries, the loaded kernels) and frees almost
none of them in cycles. Python's cyclic collector still walks them: each full collection
during the imports and each of the interpreter's last collections at exit visits every one.
For ``bamax episode --size 10 --method bamax`` that was about 0.25 s of collections during
start-up and 0.6-0.7 s of wall time from the end of the command to the exit of the process
on a loaded machine (0.1 s now), out of 1.5-3 s (docs/architecture.md, "Start-up").

So a command's own process (the ``bamax`` console script, ``python -m bamax.cli``; not a
test or a program calling :func:`bamax.cli.main` with arguments) holds the collector while it
imports, moves what the imports made to the permanent generation (:func:`gc.freeze`, which
later collections skip, and which ``fork``-started benchmark workers share without copying), and
freezes again before it exits. Objects are still freed by reference counting all along; only
the search for unreachable cycles among start-up objects is skipped. Nothing here changes
what a command computes or writes.

It also loads numba's compiler context (:func:`load_compiler_context`) before the first
kernel, without the one import in it that costs most and serves no bamax kernel.
"""

from __future__ import annotations

import gc
import sys

#: The module ``numba.np.arraymath`` imports, once, to learn whether ``np.dot`` and its kin may
#: call BLAS: importing it imports all of ``scipy.linalg`` first (and with it ``numpy.f2py`` and
#: ``numpy.testing``), about 0.3 s of a 1 s ``bamax episode``.
BLAS_PROBE = "scipy.linalg.cython_blas"


def hold_collector() -> None:
    """Before the imports: no cyclic collection while start-up builds its long-lived objects."""
    gc.disable()


def release_collector() -> None:
    """After the imports: what they made goes to the permanent generation, then collect as usual."""
    gc.freeze()
    gc.enable()


def skip_final_collections() -> None:
    """At the end: every live object to the permanent generation, so the interpreter's last
    collections do not walk (and tear down) start-up's objects one by one. The collector is
    left on, as it was before :func:`hold_collector` (a command that failed during its
    imports never reached :func:`release_collector`)."""
    gc.freeze()
    gc.enable()


def load_compiler_context() -> None:
    """Before the first kernel of a command that imports numba: build numba's target context
    (its first compile or cache load would, ~0.45 s, once per process) with :data:`BLAS_PROBE`
    hidden, so ``numba.np.arraymath`` finds no BLAS and does not import ``scipy.linalg``.

    What that changes: inside compiled code only ``np.correlate`` and ``np.convolve`` of floats
    would use a plain loop instead of BLAS; no bamax kernel calls them. ``np.dot`` and
    ``np.linalg`` in compiled code, and ``scipy.linalg`` itself, still import what they need
    when they are first used (the probe is hidden only while the context loads). Forked
    benchmark workers inherit the loaded context.
    """
    if "numba" not in sys.modules or "numba.np.arraymath" in sys.modules or BLAS_PROBE in sys.modules:
        return  # no kernels to come, the context already built, or scipy.linalg already paid for
    from numba.core.registry import cpu_target

    sys.modules[BLAS_PROBE] = None  # type: ignore[assignment]  # importing it raises ImportError at once
    try:
        cpu_target.target_context.refresh()
    finally:
        del sys.modules[BLAS_PROBE]
