"""The scheduling of the thread that runs an arm's 1 kHz loop (Linux; elsewhere these do nothing).

A real FR3 setup runs libfranka's control thread under ``SCHED_FIFO`` (``RealtimeConfig::kEnforce``):
a real-time thread is never made to wait for an ordinary one, so the desktop, a compiler or a model
server on the same PC cannot stretch a control cycle. :class:`LoopScheduling` gives the loop's thread
that policy at :class:`RealtimeMode`'s choice: ``prefer`` (when the OS refuses, a one-line
:class:`RealtimeWarning` and an ordinary thread), ``enforce`` (a :class:`NudgebotError` instead) or
``off``.

libfranka raises the thread that constructs its ``Robot`` to ``SCHED_FIFO`` 99 whenever the process
may, even with ``RealtimeConfig.kIgnore``. Every thread and process that thread starts afterwards
inherits it: the planner's threads, a belief worker, the viewer's browser. A real-time task that
spins never lets an ordinary one run, so one such child stalls the whole machine, the control loop
included. The rule here: the connecting thread gets its own policy back at once, and only the
thread that runs the loop runs in real time, with ``SCHED_RESET_ON_FORK`` so that whatever it starts
begins as an ordinary task; when torque control ends that thread gets its policy back.
"""

from __future__ import annotations

import contextlib
import os
import threading
import warnings
from typing import Iterator, Literal, NamedTuple

from nudgebot.errors import NudgebotError

__all__ = ["REALTIME_MODES", "LoopScheduling", "RealtimeMode", "RealtimeWarning", "ThreadPolicy", "is_realtime",
           "set_thread_policy", "thread_policy"]

RealtimeMode = Literal["prefer", "enforce", "off"]
REALTIME_MODES: tuple[RealtimeMode, ...] = ("prefer", "enforce", "off")

_SUPPORTED = hasattr(os, "sched_getscheduler") and hasattr(os, "SCHED_RESET_ON_FORK")
_REALTIME = {getattr(os, name) for name in ("SCHED_FIFO", "SCHED_RR") if hasattr(os, name)}


class RealtimeWarning(UserWarning):
    """The loop's thread runs as an ordinary one: the OS refused it real-time scheduling."""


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
    return _refusal(policy, thread_id, reset_on_fork) is None


def _refusal(policy: ThreadPolicy, thread_id: int, reset_on_fork: bool) -> str | None:
    """:func:`set_thread_policy`; None once done, else why not (the OS's words)."""
    if not _SUPPORTED:
        return "this platform has no per-thread scheduling calls"
    flags = os.SCHED_RESET_ON_FORK if reset_on_fork else 0
    try:
        os.sched_setscheduler(thread_id, policy.policy | flags, os.sched_param(policy.priority))
    except OSError as exc:  # PermissionError: no real-time rights; ProcessLookupError: the thread is gone
        return exc.strerror or type(exc).__name__
    return None


class LoopScheduling:
    """The loop thread's real-time policy: ``SCHED_FIFO`` at ``priority`` (1–99) as ``mode`` says, only for
    that thread, whatever a driver's connect gave the thread that connected."""

    def __init__(self, mode: RealtimeMode = "prefer", priority: int = 80, owner: str = "LoopScheduling") -> None:
        if mode not in REALTIME_MODES:
            raise NudgebotError(f"{owner}: realtime mode: expected one of {', '.join(REALTIME_MODES)}, got {mode!r}")
        if not (isinstance(priority, int) and 1 <= priority <= 99):
            raise NudgebotError(f"{owner}: real-time priority: expected an integer in 1..99 (SCHED_FIFO), "
                                f"got {priority!r}")
        self.mode = mode
        self.priority = priority
        self.owner = owner
        self.granted: ThreadPolicy | None = None  # what the connect left its thread with
        self._target: ThreadPolicy | None = None  # the loop thread's policy while control runs
        self._raised: tuple[int, ThreadPolicy] | None = None  # (native thread id, its own policy)

    @property
    def loop_priority(self) -> int:
        """The SCHED_FIFO priority the loop's thread was last given; 0: it ran as an ordinary thread."""
        return self._target.priority if is_realtime(self._target) else 0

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
        """Call in the loop's thread before control starts: ``SCHED_FIFO`` at the priority, reset on fork;
        if the OS refuses, a :class:`RealtimeWarning` (``prefer``) or a :class:`NudgebotError` (``enforce``)
        and the thread stays as it is; ``off``: the thread's own policy, whatever the driver does."""
        if self._raised is not None:
            return
        own = thread_policy()
        if own is None:  # no scheduling calls here
            self._target = None
            if self.mode == "enforce":
                raise NudgebotError(f"{self.owner}: realtime='enforce', but this platform has no real-time "
                                    "scheduling calls for a thread")
            return
        self._raised = (threading.get_native_id(), own)
        if self.mode == "off":
            self._target = own
            return
        target = ThreadPolicy(os.SCHED_FIFO, self.priority)
        refused = _refusal(target, 0, True)
        if refused is None:
            self._target = target
            return
        self._target = own
        what = (f"{self.owner}: the OS refuses SCHED_FIFO priority {self.priority} to the control loop's thread "
                f"({refused}); grant this user an rtprio limit (Franka's setup guide)")
        if self.mode == "enforce":
            self._raised = None
            raise NudgebotError(f"{what}, or set realtime='prefer' to run it as an ordinary thread")
        warnings.warn(f"{what}; it runs as an ordinary thread, so other work can delay its cycles",
                      RealtimeWarning, stacklevel=2)

    def hold(self) -> None:
        """Call in the loop's thread once control has started: its policy again, if the driver changed it."""
        if self._raised is not None and self._target is not None:
            set_thread_policy(self._target, reset_on_fork=is_realtime(self._target))

    def lower(self) -> None:
        """Control has ended: the loop's thread gets its own policy back (callable from any thread)."""
        if self._raised is not None:
            thread_id, own = self._raised
            self._raised = None
            set_thread_policy(own, thread_id)
