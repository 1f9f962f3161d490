"""An executor that runs each call at once, in the caller's thread, for work that must not depend
on a thread's timing (the session's planner, for a backend that answers at once)."""

from __future__ import annotations

from concurrent.futures import Future


class InlineExecutor:
    """The planner's executor for a backend that answers at once: ``submit`` makes the call now, in
    zero sim time, so a run does not depend on a thread's timing; its future is done on return."""

    def submit(self, fn, *args) -> Future:
        future: Future = Future()
        try:
            future.set_result(fn(*args))
        except Exception as exc:  # held for result(), as a thread's future would hold it
            future.set_exception(exc)
        return future

    def shutdown(self, wait: bool = True, cancel_futures: bool = False) -> None:
        """Nothing runs in the background."""
