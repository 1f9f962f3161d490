"""A session on a real arm, in the arm's real time, with one stop path.

Whatever ends the run — its duration, the planner giving up or failing, Ctrl-C, SIGTERM, a lost
connection or any other error — the loop stops after a complete control cycle and the caller's
``finally`` closes the session, which ends torque control with the motion finished
(:meth:`nudgebot.robot.base.Robot.disconnect`). The arm is never left under a stale command.
"""

from __future__ import annotations

import gc
import signal
import threading
from typing import Callable

from nudgebot.errors import NudgebotError
from nudgebot.session.session import Session


def parse_robot(spec: str) -> tuple[str, str | None]:
    """``"sim"`` or ``"franka:HOST"`` → (kind, host), else a NudgebotError naming the forms."""
    kind, _, host = spec.partition(":")
    if kind == "sim" and not host:
        return "sim", None
    if kind == "franka" and host:
        return "franka", host
    raise NudgebotError(f"--robot {spec!r}: expected sim or franka:HOST (the arm's address, e.g. franka:172.16.0.2)")


def run_on_arm(session: Session, duration_s: float | None = None,
               progress: Callable[[Session], None] | None = None,
               until_idle: bool = True) -> tuple[str, NudgebotError | None]:
    """Run until ``duration_s`` (default: the scenario's), until the planner has nothing left to do
    (``until_idle``; else the arm holds, compliant) or a stop; returns why it ended and the error that
    ended it, if one did (the caller writes the summary, closes the session, then raises it)."""
    reason = {"text": ""}

    def on_event(event: dict) -> None:
        if event["type"] == "planner_error" and not event.get("finished"):
            reason["text"] = f"the planner failed: {event.get('error')}"
            session.stop_requested = True

    def on_sigterm(signum, frame) -> None:
        reason["text"] = "stopped (SIGTERM)"
        session.stop_requested = True

    session.events.listeners.append(on_event)
    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM, on_sigterm)
    error = None
    # no cyclic garbage collection inside a control cycle: everything built so far is frozen out of it,
    # and the loop's own garbage is acyclic (reference counting frees it)
    gc.freeze()
    collecting = gc.isenabled()
    gc.disable()
    try:
        session.run(duration_s, until_idle=until_idle, progress=progress)
    except KeyboardInterrupt:
        reason["text"] = "interrupted (Ctrl-C)"
    except NudgebotError as exc:  # the connection lost, the arm's reflex, a bad state
        reason["text"], error = f"stopped: {exc}", exc
    finally:
        if collecting:
            gc.enable()
        gc.unfreeze()
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
        session.events.listeners.remove(on_event)
    if not reason["text"]:
        reason["text"] = "the planner has nothing left to do" if session.idle else "duration reached"
    return reason["text"], error
