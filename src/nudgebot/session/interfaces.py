"""What a session sees besides the robot (:class:`nudgebot.robot.base.Robot`) and the world
(:class:`nudgebot.task.world.World`): in simulation only, a :class:`Harness` (the physics stepper and
the person behind one external-wrench source; ``nudgebot.sim.harness``).

A real arm has neither: its own clock drives the loop (each ``read_unchecked`` waits for the next
state) and the real person's force reaches the session only through the arm's external-wrench estimate.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Iterable, Protocol, Sequence

import numpy as np

from nudgebot.scenario import PushRule
from nudgebot.task.actions import SemanticAction

ZERO_WRENCH = np.zeros(6)  # (6,) what Person.force returns while nobody pushes (the loop skips the force path)
ZERO_WRENCH.setflags(write=False)


class Physics(Protocol):
    """A simulator that advances the robot's world by one control period."""

    def apply_external_wrench_unchecked(self, wrench_world: np.ndarray) -> bool:
        """Apply (6,) [f N, m N·m] world at the end effector until changed; returns whether it is nonzero."""

    def step(self) -> None:
        """Advance by one control period, holding the last command."""

    def quiet_room(self) -> int:
        """How many periods a compiled loop may run now (0: none)."""

    def quiet_batch(self):
        """What a compiled loop of periods needs (``nudgebot.robot.iiwa.arm.QuietArm``)."""

    def quiet_done(self, periods: int) -> None:
        """``periods`` ran in a compiled loop since :meth:`quiet_batch`."""


@dataclass
class PushRecord:
    """What one push did: times in s (sim), force in N, impulse in N·s."""

    target: str
    during: str                      # the robot action that triggered it
    bump: bool
    t_start: float
    t_end: float | None = None
    peak_force_n: float = 0.0
    impulse_ns: float = 0.0


class Person(Protocol):
    """A simulated person: pushes the arm (a force source) and moves a hand the session watches."""

    records: Sequence[PushRecord]

    def on_action_started(self, action: SemanticAction, t: float,
                          aim_of: Callable[[PushRule], tuple[np.ndarray, np.ndarray | None]]) -> None:
        """The robot started ``action`` at time t (s); ``aim_of(rule)`` is where a push per ``rule``
        wants the hand: position (3,) m and orientation (4,) wxyz or None, world."""

    def on_action_completed(self, action: SemanticAction, t: float) -> None:
        """The robot completed ``action`` at time t (s)."""

    def force(self, t: float, dt: float, ee_position: np.ndarray, ee_quat: np.ndarray, ee_twist: np.ndarray,
              robot_heading: Sequence[float]) -> np.ndarray:
        """The wrench (6,) [f N, m N·m] world the person applies during [t, t + dt); ZERO_WRENCH when none."""

    def step_hand(self, t: float, dt: float, position_of: Callable[[str], np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """Advance the hand by dt (s); its position (3,) m and velocity (3,) m/s, world."""

    def push_events(self) -> Iterable[tuple[str, float, dict]]:
        """Push starts and ends not reported before: (event name, time s, fields)."""


class Harness(Protocol):
    """The simulated world around the loop: one external-wrench source, the physics step, and the
    person's side of each action. A real arm has none."""

    @property
    def pushes(self) -> Sequence[PushRecord]:
        """The simulated person's pushes so far (empty without one)."""

    def wrench(self, t: float, dt: float, state, desired: Sequence[float]) -> np.ndarray:
        """The wrench (6,) [f N, m N·m] world others apply at the end effector during [t, t + dt), given the
        arm's ``state`` (a RobotState) and its commanded twist ``desired`` (6 floats); applied to the physics."""

    def step(self) -> None:
        """Advance the physics by one control period, holding the last command."""

    def quiet_periods(self, step: int, n: int, dt: float, pending: bool = False) -> tuple[int, int]:
        """How many of the periods ``step`` … ``step + n − 1`` (from the first) can run as one compiled call
        (:meth:`run_quiet`) as far as others' forces go, and how many commands the physics can send in one;
        ``pending``: the period before ``step`` is sent, not yet stepped."""

    def run_quiet(self, step: int, n: int, control: tuple, first_step: bool = False, trailing: bool = False,
                  trailing_send: bool = True, trailing_inertia: bool = False) -> tuple[int, bool, np.ndarray | None]:
        """The pending step if ``first_step``, periods ``step`` … ``step + n − 1`` of command and physics, and
        the next one's command if ``trailing`` (sent if ``trailing_send``), in one compiled call (``control``: the control kernel's
        state, ``CompliantController.kernel_args``); returns the periods run whole (the next one, if fewer,
        must run through :meth:`wrench` and :meth:`step`), whether the trailing command is out, and the arm's
        task inertia Λ (6, 6) at its state if ``trailing_inertia`` (None if not computed)."""

    def last_wrench(self) -> np.ndarray:
        """The wrench (6,) others applied in the trailing period of :meth:`run_quiet`."""

    def action_started(self, action: SemanticAction, t: float,
                       aim_of: Callable[[PushRule], tuple[np.ndarray, np.ndarray | None]]) -> None:
        """The robot started ``action`` at time t (s) (:meth:`Person.on_action_started`)."""

    def action_completed(self, action: SemanticAction, t: float) -> None:
        """The robot completed ``action`` at time t (s)."""

    def hand(self, t: float, dt: float,
             position_of: Callable[[str], np.ndarray]) -> tuple[np.ndarray, np.ndarray] | None:
        """The person's hand advanced by dt (s): position (3,) m and velocity (3,) m/s, world; None without one."""

    def push_events(self) -> Iterable[tuple[str, float, dict]]:
        """Push starts and ends not reported before: (event name, time s, fields)."""
