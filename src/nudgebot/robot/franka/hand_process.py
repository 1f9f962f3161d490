"""The Franka Hand in a process of its own, so that its blocking commands never stall the control loop.

pylibfranka's gripper calls hold the interpreter lock until the fingers stop (about 0.5–1 s): from a
thread of the control process they freeze the 1 kHz loop, so the hand runs here, behind JSON lines on
its stdin and stdout. :class:`HandProcess` is the control process's side: ``request`` returns at
once, results arrive through ``results``.

    python -m nudgebot.robot.franka.hand_process HOST
"""

from __future__ import annotations

import json
import subprocess
import sys
import threading
from typing import Any

from nudgebot.errors import NudgebotError

_READY_TIMEOUT_S = 30.0


class HandProcess:
    """The hand at ``host`` served by a child process; commands run one after another, in order."""

    def __init__(self, host: str) -> None:
        self.host = host
        self.results: list[dict[str, Any]] = []  # {"done": name, "ok": bool, "width_m": float} or {"error": text}
        self._process: subprocess.Popen | None = None
        self._ready = threading.Event()
        self._lock = threading.Lock()
        self._startup_error: str | None = None

    def start(self) -> None:
        """Start the child and wait until it holds the hand; a NudgebotError naming the host if it cannot."""
        self._process = subprocess.Popen([sys.executable, "-m", "nudgebot.robot.franka.hand_process", self.host],
                                         stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, bufsize=1)
        threading.Thread(target=self._read, name="hand-results", daemon=True).start()
        if not self._ready.wait(_READY_TIMEOUT_S) or self._startup_error is not None:
            self.close()
            raise NudgebotError(self._startup_error or f"the Franka Hand at {self.host} did not answer within "
                                                       f"{_READY_TIMEOUT_S:.0f} s")

    def request(self, command: str, **arguments: float) -> None:
        """Queue ``"open"`` (``width_m`` optional) or ``"grasp"`` (``width_m``, ``force_n``); returns at once."""
        if self._process is None or self._process.poll() is not None:
            raise NudgebotError(f"the Franka Hand at {self.host} is not running")
        self._process.stdin.write(json.dumps({"do": command, **arguments}) + "\n")
        self._process.stdin.flush()

    def close(self) -> None:
        process, self._process = self._process, None
        if process is None:
            return
        try:
            process.stdin.close()  # the child ends at end of input, after the commands queued
            process.wait(timeout=10.0)
        except (OSError, subprocess.TimeoutExpired):
            process.kill()
            process.wait()

    def _read(self) -> None:
        for line in self._process.stdout:
            message = json.loads(line)
            if "ready" in message:
                self._ready.set()
                continue
            if not self._ready.is_set():
                self._startup_error = message.get("error", str(message))
                self._ready.set()
                continue
            with self._lock:
                self.results.append(message)


def _serve(host: str) -> int:
    from nudgebot.robot.franka.hand import FrankaHand

    def say(message: dict) -> None:
        sys.stdout.write(json.dumps(message) + "\n")
        sys.stdout.flush()

    hand = FrankaHand(host)
    try:
        hand.connect()
    except NudgebotError as error:
        say({"error": str(error)})
        return 2
    say({"ready": True})
    try:
        for line in sys.stdin:
            command = json.loads(line)
            try:
                if command["do"] == "open":
                    ok = hand.open(command.get("width_m"))
                elif command["do"] == "grasp":
                    ok = hand.grasp(command["width_m"], force_n=command.get("force_n", 20.0))
                else:
                    raise NudgebotError(f"unknown hand command {command['do']!r}; expected open or grasp")
                say({"done": command["do"], "ok": bool(ok), "width_m": round(hand.width_m, 4)})
            except NudgebotError as error:
                say({"error": str(error)})
    finally:
        hand.disconnect()
    return 0


if __name__ == "__main__":
    raise SystemExit(_serve(sys.argv[1]))
