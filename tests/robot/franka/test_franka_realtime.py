"""The loop thread's scheduling: a connect's real-time grant moves to the loop's thread only, and nothing
that thread starts inherits it. Runs on scratch threads; the real-time cases need the right to use
SCHED_FIFO (root, or an rtprio limit as a real-arm workstation has) and are skipped without it."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading

import pytest

from nudgebot.errors import NudgebotError
from nudgebot.robot.franka.realtime import LoopScheduling, ThreadPolicy, is_realtime, set_thread_policy, thread_policy
from realtime_rights import FIFO_1, ORDINARY, realtime_permitted

pytestmark = pytest.mark.skipif(not hasattr(os, "sched_getscheduler"), reason="Linux scheduling calls")

CHILD_POLICY = [sys.executable, "-c", "import os; print(os.sched_getscheduler(0) & ~os.SCHED_RESET_ON_FORK)"]


def in_thread(work):
    """Run ``work()`` in a new thread and return what it returned (or raise what it raised)."""
    out: dict = {}

    def run() -> None:
        try:
            out["value"] = work()
        except BaseException as exc:  # handed to the caller
            out["error"] = exc

    thread = threading.Thread(target=run)
    thread.start()
    thread.join()
    if "error" in out:
        raise out["error"]
    return out["value"]


def child_policy() -> int:
    return int(subprocess.run(CHILD_POLICY, capture_output=True, text=True, check=True).stdout)


def policy_of_a_new_thread() -> ThreadPolicy:
    return in_thread(thread_policy)


def test_the_calling_thread_reads_as_ordinary() -> None:
    assert thread_policy() == ORDINARY
    assert not is_realtime(thread_policy()) and not is_realtime(None)


def test_a_thread_that_does_not_exist_has_no_policy_and_cannot_be_set() -> None:
    with open("/proc/sys/kernel/pid_max") as f:
        thread_id = int(f.read())             # ids run below pid_max: never a thread
    assert thread_policy(thread_id) is None
    assert set_thread_policy(ORDINARY, thread_id) is False


def test_without_the_reset_flag_children_inherit_real_time_and_with_it_they_do_not() -> None:
    if not realtime_permitted():
        pytest.skip("this process may not use SCHED_FIFO")

    def spawn(reset_on_fork: bool) -> tuple[int, ThreadPolicy]:
        assert set_thread_policy(FIFO_1, reset_on_fork=reset_on_fork)
        return child_policy(), policy_of_a_new_thread()

    assert in_thread(lambda: spawn(False)) == (FIFO_1.policy, FIFO_1)       # what libfranka's grant does
    assert in_thread(lambda: spawn(True)) == (ORDINARY.policy, ORDINARY)    # what the loop's thread does


def test_a_connects_grant_moves_to_the_loops_thread_and_back() -> None:
    if not realtime_permitted():
        pytest.skip("this process may not use SCHED_FIFO")
    scheduling = LoopScheduling("prefer", FIFO_1.priority)

    def connect() -> ThreadPolicy:
        with scheduling.connecting():
            set_thread_policy(FIFO_1)         # a driver raising the thread that connects
        return thread_policy()

    assert in_thread(connect) == ORDINARY     # the connecting thread has its own policy back
    assert scheduling.granted == FIFO_1
    started = threading.Event()
    stop = threading.Event()
    seen: dict = {}

    def loop() -> None:
        scheduling.raise_loop_thread()
        seen["loop"] = thread_policy()
        seen["child"] = child_policy()
        seen["thread"] = policy_of_a_new_thread()
        started.set()
        stop.wait(30)
        seen["after"] = thread_policy()

    thread = threading.Thread(target=loop)
    thread.start()
    assert started.wait(30)
    scheduling.lower()                        # control ended, seen from another thread
    stop.set()
    thread.join()
    assert seen["loop"] == FIFO_1
    assert seen["child"] == ORDINARY.policy and seen["thread"] == ORDINARY
    assert seen["after"] == ORDINARY
    assert thread_policy() == ORDINARY


def test_without_a_grant_the_loops_thread_still_takes_the_configured_priority() -> None:
    if not realtime_permitted():
        pytest.skip("this process may not use SCHED_FIFO")
    scheduling = LoopScheduling("prefer", 3)
    with scheduling.connecting():
        pass                                  # a driver that grants nothing (libfranka without the right)
    assert scheduling.granted == ORDINARY

    def loop() -> tuple[ThreadPolicy, int, ThreadPolicy]:
        scheduling.raise_loop_thread()
        seen = thread_policy(), child_policy()
        scheduling.lower()
        return (*seen, thread_policy())

    assert in_thread(loop) == (ThreadPolicy(os.SCHED_FIFO, 3), ORDINARY.policy, ORDINARY)
    assert scheduling.loop_priority == 3


def test_off_keeps_the_loops_thread_ordinary_whatever_the_driver_sets() -> None:
    scheduling = LoopScheduling("off")

    def loop() -> ThreadPolicy | None:
        scheduling.raise_loop_thread()
        set_thread_policy(FIFO_1)             # a driver's start of control raising its thread, where it may
        scheduling.hold()
        return thread_policy()

    assert in_thread(loop) == ORDINARY
    assert scheduling.loop_priority == 0
    scheduling.lower()


def test_the_mode_and_priority_are_checked() -> None:
    with pytest.raises(NudgebotError, match="realtime mode: expected one of prefer, enforce, off, got 'on'"):
        LoopScheduling("on")
    with pytest.raises(NudgebotError, match=r"real-time priority: expected an integer in 1\.\.99"):
        LoopScheduling("prefer", 0)


# A child with no right to real time: RLIMIT_RTPRIO 0, and (for root) CAP_SYS_NICE out of its bounding set
REFUSED_CHILD = """
import json, os, threading, warnings
from nudgebot.errors import NudgebotError
from nudgebot.robot.franka.realtime import LoopScheduling, RealtimeWarning, thread_policy
out = {"permitted": True}
try:
    os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
except PermissionError:
    out["permitted"] = False

def prefer():
    scheduling = LoopScheduling("prefer", 80, "FrankaRobot at 172.16.0.2")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        scheduling.raise_loop_thread()
    out["warnings"] = [(w.category.__name__, str(w.message)) for w in caught]
    out["policy"] = list(thread_policy())
    out["priority"] = scheduling.loop_priority
    scheduling.lower()

def enforce():
    try:
        LoopScheduling("enforce", 80, "FrankaRobot at 172.16.0.2").raise_loop_thread()
    except NudgebotError as exc:
        out["error"] = str(exc)
    out["policy_after_error"] = list(thread_policy())

if not out["permitted"]:
    for work in (prefer, enforce):
        thread = threading.Thread(target=work)
        thread.start()
        thread.join()
print(json.dumps(out))
"""


def _no_realtime_rights() -> None:
    import ctypes
    import resource

    resource.setrlimit(resource.RLIMIT_RTPRIO, (0, 0))
    libc = ctypes.CDLL(None, use_errno=True)
    libc.prctl(24, 23, 0, 0, 0)  # PR_CAPBSET_DROP CAP_SYS_NICE: the exec'd child has no such capability


def test_where_the_os_refuses_prefer_warns_once_and_enforce_raises() -> None:
    done = subprocess.run([sys.executable, "-c", REFUSED_CHILD], capture_output=True, text=True, timeout=120,
                          preexec_fn=_no_realtime_rights)
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout)
    if out["permitted"]:
        pytest.skip("this machine grants real time even with an rtprio limit of 0 (a capability held)")
    assert len(out["warnings"]) == 1
    category, message = out["warnings"][0]
    assert category == "RealtimeWarning" and "\n" not in message
    assert message.startswith("FrankaRobot at 172.16.0.2: the OS refuses SCHED_FIFO priority 80")
    assert "it runs as an ordinary thread" in message
    assert out["policy"] == [ORDINARY.policy, 0] and out["priority"] == 0  # the fallback
    assert "realtime='prefer'" in out["error"] and "refuses SCHED_FIFO priority 80" in out["error"]
    assert out["policy_after_error"] == [ORDINARY.policy, 0]
