"""The inline executor: the call runs at once; its result or its exception is held in a done future."""

import inspect
import threading
from concurrent.futures import ThreadPoolExecutor

import pytest

from nudgebot.session.inline_executor import InlineExecutor


def test_the_call_runs_now_in_the_callers_thread():
    ran_in = []
    future = InlineExecutor().submit(lambda a, b: (ran_in.append(threading.get_ident()), a + b)[1], 2, 3)
    assert future.done() and future.result() == 5
    assert ran_in == [threading.get_ident()]


def test_an_exception_is_held_for_result():
    def fail():
        raise ValueError("no")

    future = InlineExecutor().submit(fail)
    assert future.done()
    with pytest.raises(ValueError, match="no"):
        future.result()


def test_shutdown_takes_the_thread_pools_arguments_and_leaves_done_futures_alone():
    executor = InlineExecutor()
    future = executor.submit(lambda: 7)
    assert (inspect.signature(InlineExecutor.shutdown).parameters.keys()
            == inspect.signature(ThreadPoolExecutor.shutdown).parameters.keys())
    assert executor.shutdown(wait=False, cancel_futures=True) is None
    # nothing ran in the background, so nothing is cancelled: the future holds its result
    assert future.done() and not future.cancelled() and future.result() == 7
