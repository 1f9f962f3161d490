"""The scheduling of the thread that runs an arm's 1 kHz loop (Linux; elsewhere these do nothing).

libfranka raises the thread that constructs its ``Robot`` to ``SCHED_FIFO`` 99 whenever the process
may, even with ``RealtimeConfig.kIgnore``. Every thread and process that thread starts afterwards
inherits it: the planner's threads, a belief worker, the viewer's browser. A real-time task that
spins never lets an ordinary one run, so one such child stalls the whole machine, the control loop
included. The rule here: the connecting thread gets its own policy back at once, and only the
thread that runs the loop takes libfranka's policy, with ``SCHED_RESET_ON_FORK`` so that whatever
it starts begins as an ordinary task; when torque control ends that thread gets its policy back.
"""

from __future__ import annotations

import contextlib
import os
import threading
from typing import Iterator, NamedTuple

__all__ = ["LoopScheduling", "ThreadPolicy", "is_realtime", "set_thread_policy", "thread_policy"]

_SUPPORTED = hasattr(os, "sched_getscheduler") and hasattr(os, "SCHED_RESET_ON_FORK")
_REALTIME = {getattr(os, name) for name in ("SCHED_FIFO", "SCHED_RR") if hasattr(os, name)}


class ThreadPolicy(NamedTuple):
    """A thread's scheduling policy (``os.SCHED_*``, without the reset-on-fork flag) and priority."""

    policy: int
    priority: int


def thread_policy(thread_id: int = 0) -> ThreadPolicy | None:
    """The policy of the thread with native id ``thread_id`` (0: the calling thread); None where the
    platform has no such call or the thread has ended."""
    if not _SUPPORTED:
        return None
    try:
        policy = os.sched_getscheduler(thread_id) & ~os.SCHED_RESET_ON_FORK
        return ThreadPolicy(policy, os.sched_getparam(thread_id).sched_priority)
    except OSError:
        return None


def is_realtime(policy: ThreadPolicy | None) -> bool:
    """``SCHED_FIFO`` or ``SCHED_RR``."""
    return policy is not None and policy.policy in _REALTIME


def set_thread_policy(policy: ThreadPolicy, thread_id: int = 0, reset_on_fork: bool = False) -> bool:
    """Give the thread (0: the calling one) ``policy``; with ``reset_on_fork`` the threads and processes
    it starts begin as ordinary tasks. False if the process may not, or the thread has ended."""
    if not _SUPPORTED:
        return False
    flags = os.SCHED_RESET_ON_FORK if reset_on_fork else 0
    try:
        os.sched_setscheduler(thread_id, policy.policy | flags, os.sched_param(policy.priority))
    except OSError:  # PermissionError: no real-time rights; ProcessLookupError: the thread is gone
        return False
    return True


class LoopScheduling:
    """Moves the real-time policy a driver's connect gave its thread to the thread that runs the loop."""

    def __init__(self) -> None:
        self.granted: ThreadPolicy | None = None  # what the connect left its thread with
        self._raised: tuple[int, ThreadPolicy] | None = None  # (native thread id, its own policy)

    @contextlib.contextmanager
    def connecting(self) -> Iterator[None]:
        """Around the driver's connect, in the connecting thread: note the policy the connect grants and
        give the thread its own back."""
        own = thread_policy()
        try:
            yield
        finally:
            self.granted = thread_policy()
            if own is not None and self.granted != own:
                set_thread_policy(own)

    def raise_loop_thread(self) -> None:
        """Call in the loop's thread as control starts: the granted policy, if real time, reset on fork."""
        if not is_realtime(self.granted) or self._raised is not None:
            return
        own = thread_policy()
        if own is not None and set_thread_policy(self.granted, reset_on_fork=True):
            self._raised = (threading.get_native_id(), own)

    def lower(self) -> None:
        """Control has ended: the loop's thread gets its own policy back (callable from any thread)."""
        if self._raised is not None:
            thread_id, own = self._raised
            self._raised = None
            set_thread_policy(own, thread_id)
