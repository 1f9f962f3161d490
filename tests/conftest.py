"""Fixtures shared across the suite: the embedded model behind a real OpenAI-compatible server, and
the simulated Franka FR3 (franka_sim.py).

``nudgebot serve-model`` (the README's server command) runs in a child process on a
free loopback port; on Linux the child is killed when pytest dies, so no server
outlives the run. The session-wide server is shared; ``start_model_server`` makes
one a test may kill.
"""

from __future__ import annotations

import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path
from typing import Callable, Iterator, NamedTuple

import pytest

from child_processes import PREEXEC
from franka_sim import (  # noqa: F401 (fixtures)
    fr3_calibration,
    start_franka_server,
    stop_franka_server,
    unused_loopback_address,
)
from nudgebot.robot.franka.realtime import is_realtime, set_thread_policy, thread_policy
from realtime_rights import ORDINARY


class ModelServer(NamedTuple):
    url: str                      # ".../v1"
    process: subprocess.Popen
    log: Path


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _wait_until_up(server: ModelServer, limit_s: float) -> None:
    deadline = time.monotonic() + limit_s
    while time.monotonic() < deadline:
        if server.process.poll() is not None:
            raise RuntimeError(f"nudgebot serve-model exited with {server.process.returncode}: "
                               f"{server.log.read_text()[-2000:]}")
        try:
            with urllib.request.urlopen(f"{server.url}/models", timeout=2) as response:
                if response.status == 200:
                    return
        except OSError:
            time.sleep(0.5)
    raise RuntimeError(f"nudgebot serve-model did not answer at {server.url} within {limit_s:.0f} s")


def _start(folder: Path) -> ModelServer:
    port = _free_port()
    log = folder / f"server-{port}.log"
    with open(log, "w") as log_file:   # a file, not a pipe: an unread pipe would block the server
        process = subprocess.Popen(
            [sys.executable, "-m", "nudgebot", "serve-model", "--host", "127.0.0.1", "--port", str(port)],
            stdout=log_file, stderr=subprocess.STDOUT,
            preexec_fn=PREEXEC)
    server = ModelServer(f"http://127.0.0.1:{port}/v1", process, log)
    try:
        _wait_until_up(server, limit_s=180)
    except BaseException:
        process.kill()
        process.wait(timeout=30)
        raise
    return server


def _stop(server: ModelServer) -> None:
    if server.process.poll() is None:
        server.process.kill()
    server.process.wait(timeout=30)


@pytest.fixture(autouse=True)
def no_real_time_left_behind() -> Iterator[None]:
    """A test that leaves the main thread real-time (libfranka raises a connecting thread) makes every
    later child real-time too: a browser spinning at that priority stalls the machine."""
    yield
    policy = thread_policy()
    if is_realtime(policy):
        set_thread_policy(ORDINARY)
        pytest.fail(f"the test left the main thread at real-time {policy}; it is lowered again")


@pytest.fixture
def free_port() -> Callable[[], int]:
    """A function giving a loopback TCP port nothing listens on (at the time of the call)."""
    return _free_port


@pytest.fixture(scope="session")
def model_server(tmp_path_factory) -> Iterator[ModelServer]:
    pytest.importorskip("llama_cpp", reason="llama-cpp-python is not installed")
    pytest.importorskip("uvicorn", reason="llama-cpp-python[server] extras are not installed")
    server = _start(tmp_path_factory.mktemp("model_server"))
    try:
        yield server
    finally:
        _stop(server)


@pytest.fixture
def start_model_server(tmp_path) -> Iterator[Callable[[], ModelServer]]:
    pytest.importorskip("llama_cpp", reason="llama-cpp-python is not installed")
    pytest.importorskip("uvicorn", reason="llama-cpp-python[server] extras are not installed")
    started: list[ModelServer] = []

    def start() -> ModelServer:
        started.append(_start(tmp_path))
        return started[-1]

    try:
        yield start
    finally:
        for server in started:
            _stop(server)
