"""The inline executor: the call runs at once; its result or its exception is held in a done future."""

import threading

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
    InlineExecutor().shutdown(wait=False, cancel_futures=True)  # the thread pool's signature, a no-op
