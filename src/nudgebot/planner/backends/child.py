"""A backend in a child process of its own, at a lower priority: the planner out of the control process.

An embedded model generating in the control process competes with the 1 kHz loop for the interpreter
(llama-cpp-python holds it between its native calls) and for the cores; on an FR3 that cost cycles
and states (docs/real-arms.md "The loop on an FR3"). :class:`ChildBackend` builds the named backend
(:func:`nudgebot.planner.backends.create`) in a ``spawn``-ed child, niced by ``nice`` steps, and
forwards ``complete``, ``prefetch`` and ``close`` over a pipe: the same backend, the same replies,
none of its work in this process. A NudgebotError in the child comes back as one here; a child that
dies is one too, naming its exit code.
"""

from __future__ import annotations

import multiprocessing
import os
import threading
from typing import Any

from nudgebot.errors import NudgebotError
from nudgebot.planner.backends.base import Backend, BackendReply, PlannerRequest

__all__ = ["ChildBackend"]


def _serve(connection, name: str, options: dict[str, Any], nice: int) -> None:
    """The child: build the backend, then answer ("complete" | "prefetch" | "finished" | "close", payload)."""
    from nudgebot.planner.backends import create

    try:
        os.nice(nice)
    except OSError:  # not allowed to lower it: runs at the parent's priority
        pass
    try:
        backend = create(name, **options)
    except NudgebotError as error:
        connection.send(("error", str(error)))
        return
    connection.send(("ready", backend.immediate))
    while True:
        try:
            kind, payload = connection.recv()
        except EOFError:  # the parent is gone
            break
        if kind == "close":
            break
        try:
            if kind == "complete":
                connection.send(("reply", backend.complete(payload)))
            elif kind == "prefetch":
                backend.prefetch(payload)
            elif kind == "finished":
                connection.send(("finished", backend.finished))
        except NudgebotError as error:
            connection.send(("error", str(error)))
    backend.close()
    connection.close()


class ChildBackend(Backend):
    """The backend ``name`` with ``options``, run in a child process niced by ``nice`` (0–19)."""

    def __init__(self, name: str, options: dict[str, Any] | None = None, nice: int = 10,
                 start_timeout_s: float = 120.0) -> None:
        if not (isinstance(nice, int) and 0 <= nice <= 19):
            raise NudgebotError(f"ChildBackend: expected nice in 0..19, got {nice!r}")
        self.name = name
        context = multiprocessing.get_context("spawn")  # no fork of a process that may hold a real-time thread
        self._connection, child = context.Pipe()
        self._process = context.Process(target=_serve, args=(child, name, dict(options or {}), nice),
                                        name=f"nudgebot-{name}-backend", daemon=True)
        self._process.start()
        child.close()
        self._lock = threading.Lock()  # one request at a time on the pipe
        self._closed = False
        kind, payload = self._receive(start_timeout_s, "starting")
        if kind == "error":
            self.close()
            raise NudgebotError(payload)
        self.immediate = False  # a reply crosses processes: never asked inside the control loop

    @property
    def pid(self) -> int:
        """The child's process id."""
        return self._process.pid

    def _receive(self, timeout_s: float | None, what: str):
        if not self._connection.poll(timeout_s):
            raise NudgebotError(f"the {self.name} backend's process did not answer {what} within {timeout_s:.0f} s")
        try:
            return self._connection.recv()
        except (EOFError, OSError):  # the pipe closed or reset: the child is gone
            self._process.join(1.0)
            raise NudgebotError(f"the {self.name} backend's process ended (exit code {self._process.exitcode}) "
                                f"while {what}") from None

    def complete(self, request: PlannerRequest) -> BackendReply:
        with self._lock:
            self._send("complete", request)
            kind, payload = self._receive(None, "a decision")
        if kind == "error":
            raise NudgebotError(payload)
        return payload

    def prefetch(self, request: PlannerRequest) -> None:
        with self._lock:
            self._send("prefetch", request)

    @property
    def finished(self) -> str | None:
        with self._lock:
            self._send("finished", None)
            kind, payload = self._receive(30.0, "whether it is finished")
        return payload if kind == "finished" else None

    def _send(self, kind: str, payload) -> None:
        if self._closed:
            raise NudgebotError(f"the {self.name} backend is closed")
        try:
            self._connection.send((kind, payload))
        except (BrokenPipeError, OSError):
            raise NudgebotError(f"the {self.name} backend's process is gone (exit code "
                                f"{self._process.exitcode})") from None

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        try:
            self._connection.send(("close", None))
        except (BrokenPipeError, OSError):
            pass
        self._process.join(10.0)
        if self._process.is_alive():
            self._process.kill()
            self._process.join(5.0)
        self._connection.close()
