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

import contextlib
import os
import socket
import sys
import tempfile
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from bamax.core.errors import BamaxError

#: How often Ray reruns a task whose worker died before it finished.
MAX_RETRIES = 3
#: Seconds to open a TCP connection to ``ADDRESS`` and to hear its first gRPC frame.
PROBE_TIMEOUT = 5.0
#: Seconds ``ray.init`` may take to join the cluster at an ADDRESS before the run is given up.
CONNECT_TIMEOUT = 15.0
#: Seconds it may take to start a local instance (no ADDRESS): it starts processes, which
#: takes longer on a busy machine than joining a cluster that runs already.
START_TIMEOUT = 60.0
#: What a client sends first on an HTTP/2 connection (gRPC, which Ray's GCS and Ray Client
#: servers speak): the preface and an empty SETTINGS frame. A gRPC server answers with a
#: SETTINGS frame (frame type 4 in byte 3 of the 9-byte frame header).
_H2_PREFACE = b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n" + b"\x00\x00\x00\x04\x00\x00\x00\x00\x00"


def connect(address: str | None, verbose: bool = False):
    """The ``ray`` module, initialised (connect to ``address``, or start a local instance).

    Bounded and quiet: a ``HOST:PORT`` is first probed (:func:`probe`); ``ray.init`` gets
    :data:`CONNECT_TIMEOUT` seconds (:data:`START_TIMEOUT` to start a local instance); and
    unless ``verbose``, everything Ray prints while it connects (its own log lines, from
    Python or C++) goes to a log file instead of the terminal. A failure is one
    :class:`BamaxError` naming that file.
    """
    probe(address)  # before the import: importing Ray takes seconds, a wrong address takes none
    try:
        import ray
    except ImportError:
        raise BamaxError("--ray needs Ray: pip install 'bamax[ray]'") from None
    if not ray.is_initialized():
        where = address or "a local instance"
        with _quiet(verbose) as quiet:
            error, hung = _init_with_timeout(ray, address)
            quiet.keep = hung  # Ray's thread may go on printing: never over the error line
        if error:
            seen = f" (Ray's log: {quiet.log})" if quiet.log else ""
            raise BamaxError(f"cannot connect to Ray at {where}: {error}{seen}")
        if quiet.log:
            os.unlink(quiet.log)  # connected: what Ray said while it did is not worth keeping
    return ray


def _init_with_timeout(ray, address: str | None) -> tuple[str, bool]:
    """Run ``ray.init`` in a daemon thread: ('' when it connected, else why not; whether it hangs)."""
    outcome: list[BaseException | None] = []

    def init() -> None:
        try:
            # ray.init takes a level name too (its own default is "info")
            ray.init(address=address or None, logging_level="ERROR", log_to_driver=False)
            outcome.append(None)
        except BaseException as exc:  # noqa: BLE001 - reported as one line by the caller
            outcome.append(exc)

    thread = threading.Thread(target=init, name="ray-connect", daemon=True)
    thread.start()
    limit = CONNECT_TIMEOUT if address else START_TIMEOUT
    thread.join(limit)
    if not outcome:
        return f"no answer within {limit:g} s", True
    exc = outcome[0]
    if exc is None:
        return "", False
    text = " ".join(str(exc).split()) or type(exc).__name__
    return (text if len(text) <= 300 else text[:297] + "..."), False


@dataclass
class _Quiet:
    log: str | None = None  # where Ray's output went
    keep: bool = False  # leave descriptors 1 and 2 on the log afterwards


@contextlib.contextmanager
def _quiet(verbose: bool):
    """Send file descriptors 1 and 2 to a log file for the block, unless ``verbose``.

    Afterwards the descriptors point at the terminal again, unless the block set ``keep``
    (a connect given up while Ray's thread still runs): then they stay on the log, and
    ``sys.stdout``/``sys.stderr`` are rebound to the terminal, so bamax's own lines
    (the error) reach it and Ray's do not.
    """
    state = _Quiet()
    if verbose:
        yield state
        return
    handle = tempfile.NamedTemporaryFile("w", prefix="bamax-ray-", suffix=".log", delete=False)
    state.log = handle.name
    sys.stdout.flush()
    sys.stderr.flush()
    saved = {fd: os.dup(fd) for fd in (1, 2)}
    try:
        for fd in saved:
            os.dup2(handle.fileno(), fd)
        yield state
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
        if state.keep:
            sys.stdout = os.fdopen(saved[1], "w", buffering=1)
            sys.stderr = os.fdopen(saved[2], "w", buffering=1)
        else:
            for fd, copy in saved.items():
                os.dup2(copy, fd)
                os.close(copy)
        handle.close()


def probe(address: str | None) -> None:
    """Fail at once, with one clear error, unless something that speaks gRPC (as Ray's GCS and
    Ray Client do) listens at ``HOST:PORT``: Ray itself would retry for a minute, or hang on a
    server that accepts and never answers, logging as it goes."""
    target = (address or "").removeprefix("ray://")
    if target in ("", "auto", "local"):
        return
    host, _, port = target.rpartition(":")
    if not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise BamaxError(f"--ray takes HOST:PORT, ray://HOST:PORT or auto, got {address!r}")
    host = host.strip("[]")  # [::1]:6379
    try:
        with socket.create_connection((host, int(port)), timeout=PROBE_TIMEOUT) as connection:
            connection.sendall(_H2_PREFACE)
            head = _read(connection, 9)
    except TimeoutError:
        raise BamaxError(
            f"no Ray cluster at {address}: nothing answered within {PROBE_TIMEOUT:g} s (is the address right?)"
        ) from None
    except OSError as exc:
        raise BamaxError(f"cannot reach a Ray cluster at {address}: {exc.strerror or exc}") from None
    if len(head) < 9 or head[3] != 4:
        what = "an HTTP/1 server" if head.startswith(b"HTTP/") else "something that does not speak gRPC"
        raise BamaxError(f"{address} is not a Ray cluster: {what} answered (Ray's GCS or Ray Client port?)")


def _read(connection: socket.socket, size: int) -> bytes:
    """Up to ``size`` bytes (fewer if the peer closes first)."""
    data = b""
    while len(data) < size:
        chunk = connection.recv(size - len(data))
        if not chunk:
            break
        data += chunk
    return data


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
