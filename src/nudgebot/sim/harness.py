"""The simulated world around the session's loop (:class:`nudgebot.session.interfaces.Harness`): the
simulated person's push and a user's drag as one external wrench on the arm, the physics step, and the
person's callbacks."""

from __future__ import annotations

import math
from typing import Callable, Iterable, Sequence

import numpy as np

from nudgebot.scenario import PushRule
from nudgebot.session.interfaces import ZERO_WRENCH, Person, Physics, PushRecord
from nudgebot.sim import quiet_batch
from nudgebot.task.actions import SemanticAction

__all__ = ["SimHarness"]


class SimHarness:
    """``physics`` (the simulated arm's world) and, if given, ``person``; ``user_force`` (3,) N world, or
    None, is a force others add at the end effector (the viewer's mouse drag), read every period."""

    def __init__(self, physics: Physics, person: Person | None = None) -> None:
        self.physics, self.person = physics, person
        self.user_force: np.ndarray | None = None
        self._applied = False  # the physics holds a nonzero wrench from an earlier period
        self._push = None  # the push on, for the compiled periods (quiet_periods sets it)
        self._wrench = np.zeros(6)  # (6,) the compiled periods' wrench of the person
        self._last = ZERO_WRENCH

    @property
    def pushes(self) -> Sequence[PushRecord]:
        return self.person.records if self.person is not None else ()

    def wrench(self, t: float, dt: float, state, desired: Sequence[float]) -> np.ndarray:
        wrench = ZERO_WRENCH
        if self.person is not None:
            wrench = self.person.force(t, dt, state.ee_position, state.ee_quat, state.ee_twist, desired)
        if self.user_force is not None:
            wrench = wrench + np.concatenate((self.user_force, np.zeros(3)))
        if self._applied or (wrench is not ZERO_WRENCH and wrench.any()):  # nobody pushing: no call at 1 kHz
            self._applied = self.physics.apply_external_wrench_unchecked(wrench)
        return wrench

    def step(self) -> None:
        self.physics.step()

    def quiet_periods(self, step: int, n: int, dt: float, pending: bool = False) -> tuple[int, int]:
        """How many of the periods ``step`` … ``step + n − 1`` (at ``step · dt`` s), from the first, can run as
        one compiled call (:meth:`run_quiet`) as far as the person goes: no drag, and the person either pushes
        nothing until then or is in the middle of a push (its start, its end and a push again run in Python);
        and how many commands the physics can send compiled (``MujocoRobot.quiet_room``). ``pending``: the
        period before ``step`` is sent, not yet stepped (:meth:`run_quiet`'s ``first_step``)."""
        self._push = None
        if self.user_force is not None:
            return 0, 0
        person = self.person
        if person is not None:
            quiet_until = getattr(person, "quiet_until", None)
            if quiet_until is None:  # a person who cannot tell: every period through force()
                return 0, 0
            until = quiet_until()
            if until == -math.inf:
                self._push = getattr(person, "push_kernel_state", _none)()
                if self._push is None:
                    return 0, 0
            else:
                while n > 0 and not (step + n - 1) * dt < until:
                    n -= 1
        return n, max(0, self.physics.quiet_room() - pending)

    def run_quiet(self, step: int, n: int, control: tuple, first_step: bool = False, trailing: bool = False,
                  trailing_send: bool = True, trailing_inertia: bool = False) -> tuple[int, bool, np.ndarray | None]:
        """In one compiled call (:mod:`nudgebot.sim.quiet_batch`): the physics step of the period before
        ``step`` if ``first_step`` (its command out, not stepped), periods ``step`` … ``step + n − 1`` of
        command, push and physics, and if ``trailing`` the command of period ``step + n`` without its step
        (made, not sent, unless ``trailing_send``: the caller sends it);
        the control kernel's state ``control`` (``CompliantController.kernel_args``); ``n`` and ``trailing``
        within :meth:`quiet_periods`, called just before (over n + 1 periods for ``trailing``). Returns the
        periods run whole (fewer when a push ends at the next, which then runs in Python), whether the
        trailing command is made (:meth:`last_wrench` its wrench), and the arm's task inertia Λ (6, 6) at its
        state if ``trailing_inertia`` asked for it and it could be computed (else None; a buffer, overwritten
        by the next call)."""
        arm = self.physics.quiet_batch()
        status, done, self._applied = quiet_batch.run_periods(first_step, step, n, trailing, trailing_send,
                                                              trailing_inertia, control, arm, self._push,
                                                              self._applied, self._wrench)
        if self._push is not None:
            self.person.absorb_push_state(self._push[1])
        self.physics.quiet_done(done + bool(first_step))
        trailed = status == quiet_batch.TRAILED or status == quiet_batch.TRAILED_INERTIA
        if trailed:
            self._last = self._wrench.copy() if self._push is not None else ZERO_WRENCH
        return done, trailed, arm.inertia if status == quiet_batch.TRAILED_INERTIA else None

    def last_wrench(self) -> np.ndarray:
        """The wrench (6,) [f N, m N·m] world others applied in the trailing period of :meth:`run_quiet`."""
        return self._last

    def action_started(self, action: SemanticAction, t: float,
                       aim_of: Callable[[PushRule], tuple[np.ndarray, np.ndarray | None]]) -> None:
        if self.person is not None:
            self.person.on_action_started(action, t, aim_of)

    def action_completed(self, action: SemanticAction, t: float) -> None:
        if self.person is not None:
            self.person.on_action_completed(action, t)

    def hand(self, t: float, dt: float,
             position_of: Callable[[str], np.ndarray]) -> tuple[np.ndarray, np.ndarray] | None:
        return None if self.person is None else self.person.step_hand(t, dt, position_of)

    def push_events(self) -> Iterable[tuple[str, float, dict]]:
        return () if self.person is None else self.person.push_events()


def _none():
    return None
