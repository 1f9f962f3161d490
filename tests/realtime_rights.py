"""Scheduling values and the real-time right, shared by the tests of the loop thread's scheduling."""

from __future__ import annotations

import os
import threading

from nudgebot.robot.franka.realtime import ThreadPolicy, set_thread_policy

FIFO_1 = ThreadPolicy(getattr(os, "SCHED_FIFO", 1), 1)   # the lowest real-time priority: harmless here
ORDINARY = ThreadPolicy(getattr(os, "SCHED_OTHER", 0), 0)


def realtime_permitted() -> bool:
    """This process may use SCHED_FIFO (root, or an rtprio limit as a real-arm workstation has); tried on
    a scratch thread, which ends with it."""
    permitted: list[bool] = []
    thread = threading.Thread(target=lambda: permitted.append(set_thread_policy(FIFO_1)))
    thread.start()
    thread.join()
    return permitted[0]
