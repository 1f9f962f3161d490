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

    def quiet_periods(self, step: int, n: int, dt: float) -> int:
        """How many of the periods ``step`` … ``step + n − 1`` (at ``step · dt`` s), from the first, can run as
        one compiled call (:meth:`run_quiet`): no drag, and the person either pushes nothing until then or is
        in the middle of a push (its start, its end and a push again run in Python); 0: none."""
        self._push = None
        if self.user_force is not None:
            return 0
        person = self.person
        if person is not None:
            quiet_until = getattr(person, "quiet_until", None)
            if quiet_until is None:  # a person who cannot tell: every period through force()
                return 0
            until = quiet_until()
            if until == -math.inf:
                self._push = getattr(person, "push_kernel_state", _none)()
                if self._push is None:
                    return 0
            else:
                while n > 0 and not (step + n - 1) * dt < until:
                    n -= 1
        return min(n, self.physics.quiet_room())

    def run_quiet(self, step: int, n: int, control: tuple) -> int:
        """Periods ``step`` … ``step + n − 1`` of command, push and physics in one compiled call
        (:mod:`nudgebot.sim.quiet_batch`), the control kernel's state ``control``
        (``CompliantController.kernel_args``); ``n`` from :meth:`quiet_periods`, called just before. Returns
        the periods run: fewer when a push ends at the next, which then runs in Python."""
        arm = self.physics.quiet_batch()
        _, done, self._applied = quiet_batch.run_periods(step, n, control, arm, self._push, self._applied)
        if self._push is not None:
            self.person.absorb_push_state(self._push[1])
        self.physics.quiet_done(done)
        return done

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
