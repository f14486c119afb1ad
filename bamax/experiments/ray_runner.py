"""Sweeps on Ray: work units as Ray tasks, on a local Ray instance or an existing cluster.

Used by ``bamax benchmark --ray [ADDRESS]`` and ``bamax train-seeds --ray [ADDRESS]``.
Only the driver (the ``bamax`` process) writes files: tasks return their records, the
driver appends them to the partial results file and moves the progress bar as each
task ends, so ``--resume`` and the results file work exactly as in a local run (the
records do not depend on where or in which order units ran). A task whose worker dies
(a killed process, a lost node) is run again by Ray (``max_retries``); its units are pure
functions of their seeds, so a retry gives the same records.

``ADDRESS`` is anything ``ray.init(address=...)`` takes: omitted, Ray connects to the
cluster in ``RAY_ADDRESS`` or else starts a local instance for this run; ``auto`` joins
the cluster this machine is part of (after ``ray start``); ``ray://HEAD:10001`` reaches
a remote cluster through Ray Client. Every node needs the same bamax installed
(``pip install 'bamax[ray]'``). Ray is imported only here, only with ``--ray``.
"""

from __future__ import annotations

import socket
from collections.abc import Callable, Sequence

from bamax.core.errors import BamaxError

#: How often Ray reruns a task whose worker died before it finished.
MAX_RETRIES = 3


def connect(address: str | None):
    """The ``ray`` module, initialised (connect to ``address``, or start a local instance)."""
    try:
        import ray
    except ImportError:
        raise BamaxError("--ray needs Ray: pip install 'bamax[ray]'") from None
    if not ray.is_initialized():
        _check_reachable(address)
        try:
            # ray.init takes a level name too (its own default is "info"); its annotation says int
            ray.init(address=address or None, logging_level="ERROR", log_to_driver=False)  # type: ignore[arg-type]
        except (ConnectionError, ValueError, RuntimeError) as exc:
            raise BamaxError(f"cannot connect to Ray at {address or 'a local instance'}: {exc}") from None
    return ray


def _check_reachable(address: str | None) -> None:
    """Fail at once, with one clear error, when nothing listens at ``HOST:PORT`` (Ray itself
    would retry for a minute and log as it goes)."""
    target = (address or "").removeprefix("ray://")
    if target in ("", "auto", "local"):
        return
    host, _, port = target.rpartition(":")
    if not host or not port.isdigit():
        raise BamaxError(f"--ray takes HOST:PORT, ray://HOST:PORT or auto, got {address!r}")
    try:
        with socket.create_connection((host, int(port)), timeout=5):
            pass
    except OSError as exc:
        raise BamaxError(f"cannot reach a Ray cluster at {address}: {exc.strerror or exc}") from None


def cluster_cpus(ray) -> int:
    """CPUs of the connected cluster (at least 1): how many units are worth running at once."""
    return max(1, int(ray.cluster_resources().get("CPU", 1)))


def run_tasks(ray, function: Callable, items: Sequence, on_done: Callable, num_cpus: float = 1) -> None:
    """``on_done(function(item))`` for every item, each call a Ray task; ``on_done`` runs
    here, in the driver, in the order tasks finish. A task failing for good raises."""
    remote = ray.remote(num_cpus=num_cpus, max_retries=MAX_RETRIES)(function)
    pending = [remote.remote(item) for item in items]
    try:
        while pending:
            finished, pending = ray.wait(pending, num_returns=1)
            for ref in finished:
                on_done(ray.get(ref))
    except BaseException:
        for ref in pending:  # an error or Ctrl-C: stop what is still queued or running
            ray.cancel(ref, force=True)
        raise
