"""Which control periods a simulated session can run as one compiled call (``Harness.run_quiet``), and
which must go through its Python tick (:class:`nudgebot.session.session.Session`); and that call made."""

from __future__ import annotations

from typing import NamedTuple, Sequence

from nudgebot.robot.base import Robot
from nudgebot.session.controller import CompliantController
from nudgebot.session.executor import ActionExecutor
from nudgebot.session.interfaces import Harness

__all__ = ["QuietCall", "quiet_periods", "run_quiet"]


class QuietCall(NamedTuple):
    """What :func:`run_quiet` did: ``steps`` the periods begun now; ``slower``: the arguments of the last
    one's slower work after ``step`` and ``t`` (state, ramp, desired, confidence, g_trans, g_rot, wrench,
    inertia; its command sent, its physics step not yet taken), or None; ``tick``: the next period must go
    through the Python tick (a push ends in it)."""

    steps: int
    slower: tuple | None
    tick: bool


def run_quiet(step: int, end_step: int, report_every: int, periods: Sequence[int], belief_every: int, dt: float,
              harness: Harness, executor: ActionExecutor, controller: CompliantController, robot: Robot,
              pending: bool, feedforward: bool) -> QuietCall | None:
    """The quiet periods from ``step`` (:func:`quiet_periods`; ``belief_every``: the belief's periods,
    ``feedforward``: Λ wanted at its periods) as one call of :meth:`Harness.run_quiet`, the next period's
    command with them when it can be (the robot's own send if its slower terms fall due then), or None:
    the next period goes through the Python tick (after the pending step, if ``pending``)."""
    planning = executor.planning
    n, trailing, trailing_send = quiet_periods(step, end_step, report_every, periods, dt, harness,
                                               executor.running is None, planning.thinking, planning.next_query_s,
                                               pending)
    if not (n or trailing):
        return None
    done, trailed, inertia = harness.run_quiet(step, n, controller.kernel_args(
        executor.tracked, executor.watch.touching, executor.carry.gain), pending, trailing, trailing_send,
        feedforward and (step + n) % belief_every == 0)
    if not trailed:
        return QuietCall(done, None, done < n or trailing)
    t = (step + done) * dt
    command, desired, confidence, g_trans, g_rot = controller.last_command()
    if not trailing_send:  # the robot's slower terms fall due with this command: its own send
        robot.send_wrench_unchecked(command)
    return QuietCall(done, (robot.read_unchecked(), controller.ramp(t), desired, confidence, g_trans, g_rot,
                            harness.last_wrench(), inertia), False)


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
