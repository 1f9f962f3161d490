"""Which control periods a simulated session can run as one compiled call (``Harness.run_quiet``), and
which must go through its Python tick (:class:`nudgebot.session.session.Session`)."""

from __future__ import annotations

from typing import Sequence

from nudgebot.session.interfaces import Harness

__all__ = ["quiet_periods"]


def quiet_periods(step: int, end_step: int, report_every: int, periods: Sequence[int], dt: float, harness: Harness,
                  between_actions: bool, planner_thinking: bool, query_due_s: float | None,
                  pending: bool) -> tuple[int, bool, bool]:
    """How many periods from ``step`` can run as one compiled call, whether the next one's command can
    join it, and whether its send can too ((0, False, False): the next goes through the Python tick).

    None of them runs a slower rate (``periods``: each rate's periods between its runs; the one joined
    runs them in Python after its command), reaches ``end_step``, reports progress (every
    ``report_every`` periods, 0: never), asks the planner or waits for it (``between_actions``: no action
    runs; the planner's query is due at ``query_due_s`` s, None: not until told), or needs the person in
    Python (:meth:`Harness.quiet_periods`; ``pending``: the period before ``step`` is sent, not stepped).
    ``dt``: the period (s)."""
    n = end_step - step
    for every in periods:
        n = min(n, every - step % every if step % every else 0)
    if report_every:
        n = min(n, report_every - step % report_every)
    # the period after them joins if a slower rate, not the run's end or a report, stops them
    joins = step + n < end_step and not (report_every and (step + n) % report_every == 0)
    joins = joins and any((step + n) % every == 0 for every in periods)
    total = n + joins
    if between_actions:  # the planner's poll does nothing until its query
        if planner_thinking:
            return 0, False, False
        while query_due_s is not None and total > 0 and not (step + total - 1) * dt < query_due_s:
            total -= 1
    quiet, room = harness.quiet_periods(step, total, dt, pending) if total > 0 else (0, 0)
    if joins and quiet == n + 1 and room >= n:
        return n, True, room > n
    return min(quiet, room, n), False, False
