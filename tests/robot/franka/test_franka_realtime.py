"""The loop thread's scheduling: a connect's real-time grant moves to the loop's thread only, and nothing
that thread starts inherits it. Runs on scratch threads; the real-time cases need the right to use
SCHED_FIFO (root, or an rtprio limit as a real-arm workstation has) and are skipped without it."""

from __future__ import annotations

import os
import subprocess
import sys
import threading

import pytest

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
    scheduling = LoopScheduling()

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


def test_an_ordinary_grant_changes_nothing() -> None:
    scheduling = LoopScheduling()
    with scheduling.connecting():
        pass
    assert scheduling.granted == ORDINARY

    def loop() -> ThreadPolicy:
        scheduling.raise_loop_thread()
        return thread_policy()

    assert in_thread(loop) == ORDINARY
    scheduling.lower()
    assert thread_policy() == ORDINARY
