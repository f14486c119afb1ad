"""``--ray ADDRESS`` at something that is not Ray (issue 20, class 9): one ``error:`` line within
the connect timeout, Ray's own output kept off the terminal unless ``--verbose``. Fake servers
on local ports and a stand-in ``ray`` module: none of this needs Ray installed."""

from __future__ import annotations

import http.server
import os
import socket
import subprocess
import sys
import threading
import time
import types

import pytest

from bamax.core.errors import BamaxError
from bamax.experiments import ray_runner


def _serve(handler) -> tuple[str, socket.socket]:
    """A TCP server on a free local port that runs ``handler(connection)`` per client."""
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen()

    def loop():
        while True:
            try:
                connection, _ = server.accept()
            except OSError:
                return
            threading.Thread(target=handler, args=(connection,), daemon=True).start()

    threading.Thread(target=loop, daemon=True).start()
    return f"127.0.0.1:{server.getsockname()[1]}", server


def _silent(connection):
    time.sleep(30)  # accepts, never answers
    connection.close()


def _grpc_like(connection):
    connection.recv(100)
    connection.sendall(b"\x00\x00\x00\x04\x00\x00\x00\x00\x00")  # an HTTP/2 SETTINGS frame, as gRPC sends
    time.sleep(30)
    connection.close()


@pytest.fixture
def http_server():
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), http.server.SimpleHTTPRequestHandler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    yield f"127.0.0.1:{server.server_address[1]}"
    server.shutdown()


def test_an_http_server_is_not_a_ray_cluster(http_server):
    start = time.monotonic()
    for address in (http_server, "ray://" + http_server):
        with pytest.raises(BamaxError, match="is not a Ray cluster"):
            ray_runner.probe(address)
    assert time.monotonic() - start < 5


def test_a_server_that_never_answers_is_given_up(monkeypatch):
    address, server = _serve(_silent)
    monkeypatch.setattr(ray_runner, "PROBE_TIMEOUT", 0.5)
    start = time.monotonic()
    with pytest.raises(BamaxError, match="nothing answered within 0.5 s"):
        ray_runner.probe(address)
    assert time.monotonic() - start < 3
    server.close()


def test_bad_addresses(monkeypatch):
    for address in ("headnode", "host:port", "host:0", "host:70000"):
        with pytest.raises(BamaxError, match="HOST:PORT"):
            ray_runner.probe(address)
    closed = socket.socket()
    closed.bind(("127.0.0.1", 0))
    port = closed.getsockname()[1]
    closed.close()  # nothing listens there now
    with pytest.raises(BamaxError, match="cannot reach"):
        ray_runner.probe(f"127.0.0.1:{port}")


def _fake_ray(monkeypatch, init):
    fake = types.SimpleNamespace(is_initialized=lambda: False, init=init)
    monkeypatch.setitem(sys.modules, "ray", fake)
    return fake


def _noisy_hang(**kwargs):
    os.write(2, b"[ray] gcs_client.cc: Failed to get cluster ID\n" * 5)  # as Ray's C++ core logs
    time.sleep(30)


def test_a_hanging_ray_init_is_cut_off_and_its_logs_kept_off_the_terminal(monkeypatch, capfd):
    address, server = _serve(_grpc_like)  # passes the probe, like the sandbox's proxy or a wrong service
    _fake_ray(monkeypatch, _noisy_hang)
    monkeypatch.setattr(ray_runner, "CONNECT_TIMEOUT", 1.0)
    start = time.monotonic()
    with pytest.raises(BamaxError, match=r"no answer within 1 s \(Ray's log: ") as caught:
        ray_runner.connect(address)
    assert time.monotonic() - start < 4
    monkeypatch.setattr(sys, "stdout", sys.__stdout__)  # connect rebound them to the terminal
    monkeypatch.setattr(sys, "stderr", sys.__stderr__)
    out, err = capfd.readouterr()
    assert "gcs_client" not in out + err
    log = str(caught.value).split("Ray's log: ")[1].rstrip(")")
    time.sleep(0.2)
    assert "gcs_client" in open(log).read()
    server.close()


def test_verbose_lets_rays_output_through(monkeypatch, capfd):
    def noisy_init(**kwargs):
        os.write(2, b"[ray] started\n")
        raise ConnectionError("refused\nover two lines")

    _fake_ray(monkeypatch, noisy_init)
    for verbose, shown in ((False, False), (True, True)):
        with pytest.raises(BamaxError, match="cannot connect to Ray at a local instance: refused over two lines"):
            ray_runner.connect(None, verbose=verbose)
        assert ("[ray] started" in capfd.readouterr().err) is shown


def test_the_cli_gives_one_error_line_in_time(http_server, tmp_path):
    argv = ["benchmark", "--methods", "dfs", "--sizes", "4", "--mazes", "1", "--ray", http_server]
    start = time.monotonic()
    run = subprocess.run(
        [sys.executable, "-m", "bamax.cli", *argv, "--out", str(tmp_path / "r")], capture_output=True, text=True
    )
    assert run.returncode == 2 and run.stderr.count("\n") == 1 and "is not a Ray cluster" in run.stderr, run.stderr
    assert time.monotonic() - start < 60  # the process start dominates; the probe itself is instant
    assert not (tmp_path / "r").exists()
