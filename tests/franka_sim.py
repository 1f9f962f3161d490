"""The simulated FR3 for the Franka tests: franky-sim's MuJoCo FR3 in a child process (franka_server.py).

Each server gets a loopback address of its own, 127.0.0.21, .22, … from a counter: never one used
before in the run (libfranka's port is fixed, 1337, so the address tells servers apart; an address
another run holds is skipped). The child is killed when pytest dies (Linux PR_SET_PDEATHSIG), and
stopped with SIGTERM after the test.
"""

from __future__ import annotations

import itertools
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Callable, Iterator, NamedTuple, Sequence

import pytest

from child_processes import PREEXEC

SERVER_SCRIPT = Path(__file__).parent / "robot" / "franka_server.py"
_addresses = (f"127.0.0.{n}" for n in itertools.count(21) if n < 255)
_ATTEMPTS = 8  # addresses tried when one is taken
_START_LIMIT_S = 90.0  # franky-sim imports pinocchio and compiles the MJCF: seconds on a loaded machine


class FrankaServer(NamedTuple):
    host: str
    process: subprocess.Popen
    log: Path


def _launch(folder: Path, host: str, extra: Sequence[str]) -> FrankaServer | None:
    """Start a server on ``host``; it once listens, or None if the address is taken."""
    log = folder / f"franka-server-{host}.log"
    with open(log, "w") as log_file:  # a file, not a pipe: an unread pipe would block the server
        process = subprocess.Popen([sys.executable, str(SERVER_SCRIPT), "--host", host, *extra],
                                   stdout=log_file, stderr=subprocess.STDOUT,
                                   preexec_fn=PREEXEC)
    server = FrankaServer(host, process, log)
    deadline = time.monotonic() + _START_LIMIT_S
    while time.monotonic() < deadline:
        text = log.read_text()
        if f"listening on {host}" in text:
            return server
        if process.poll() is not None:
            if "Could not find available hostname" in text:
                return None
            raise RuntimeError(f"franka_server.py on {host} exited with {process.returncode}: {text[-2000:]}")
        time.sleep(0.1)
    _stop(server)
    raise RuntimeError(f"franka_server.py did not listen on {host} within {_START_LIMIT_S:.0f} s: "
                       f"{log.read_text()[-2000:]}")


def _stop(server: FrankaServer) -> int | None:
    """SIGTERM, then SIGKILL if it lingers; the exit code (None if it had to be killed)."""
    if server.process.poll() is None:
        server.process.send_signal(signal.SIGTERM)
        try:
            return server.process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            server.process.kill()
            server.process.wait(timeout=10)
            return None
    return server.process.returncode


@pytest.fixture
def start_franka_server(tmp_path) -> Iterator[Callable[..., FrankaServer]]:
    """A function starting a simulated FR3 (keyword arguments: ``push`` (3,) N, ``onset_s``, ``duration_s``,
    ``joint_friction``, ``payload_kg``; or ``guide_to`` (3,) m with ``force_n``: a person leading the hand there) and
    returning it once it listens; every server is stopped after the test."""
    started: list[FrankaServer] = []

    def start(push: Sequence[float] | None = None, onset_s: float = 1.0, duration_s: float = 1.0,
              joint_friction: bool = True, guide_to: Sequence[float] | None = None,
              force_n: float = 15.0, payload_kg: float = 0.0) -> FrankaServer:
        extra: list[str] = ["--onset", str(onset_s), "--payload", str(payload_kg)]
        if push is not None:
            extra += ["--push", *map(str, push), "--duration", str(duration_s)]
        if guide_to is not None:
            extra += ["--guide-to", *map(str, guide_to), "--force", str(force_n)]
        if not joint_friction:
            extra.append("--no-joint-friction")
        for _ in range(_ATTEMPTS):
            server = _launch(tmp_path, next(_addresses), extra)
            if server is not None:
                started.append(server)
                return server
        raise RuntimeError(f"no free loopback address for franka_server.py after {_ATTEMPTS} tries")

    try:
        yield start
    finally:
        for server in started:
            _stop(server)


@pytest.fixture
def stop_franka_server() -> Callable[[FrankaServer], int | None]:
    """A function stopping a server now (SIGTERM); its exit code."""
    return _stop


@pytest.fixture
def unused_loopback_address() -> str:
    """A loopback address from the same counter, on which nothing is started."""
    return next(_addresses)


@pytest.fixture(scope="session")
def fr3_calibration(tmp_path_factory) -> Path:
    """A calibration file of franky-sim's FR3 as it ships (joint friction on): ``nudgebot calibrate`` run
    once against a server of its own."""
    folder = tmp_path_factory.mktemp("fr3-calibration")
    server = None
    for _ in range(_ATTEMPTS):
        server = _launch(folder, next(_addresses), [])
        if server is not None:
            break
    if server is None:
        raise RuntimeError(f"no free loopback address for franka_server.py after {_ATTEMPTS} tries")
    path = folder / "fr3.toml"
    try:
        done = subprocess.run([sys.executable, "-m", "nudgebot", "calibrate", "--robot", f"franka:{server.host}",
                               "--out", str(path), "--duration", "10"], capture_output=True, text=True, timeout=300)
    finally:
        _stop(server)
    if done.returncode != 0:
        raise RuntimeError(f"nudgebot calibrate failed ({done.returncode}): {done.stderr[-2000:]}")
    return path
