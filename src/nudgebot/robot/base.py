"""The robot interface: what the controller reads and what it sends.

In the spirit of lerobot's ``Robot``: ``connect()``, ``read()``, ``send_*()``,
``disconnect()``, and every ``send_*`` returns what was *actually* applied
after clipping, so the caller can log and react to saturation.

Conventions: SI units, world frame (z up, robot base at the origin),
quaternions wxyz, twists and wrenches ordered [linear, angular] — a twist is
``[v (m/s), ω (rad/s)]``, a wrench ``[f (N), m (N·m)]``, both at the
end-effector (EE) point and expressed in world axes.

How a real arm plugs in
-----------------------
Two ways, matching how the paper runs its KUKA:

1. Implement this interface over the arm's driver (e.g. KUKA FRI in torque
   mode, or a ros2_control effort interface): ``read()`` fills a
   ``RobotState`` from the measured joints and the driver's (or your own)
   forward kinematics and Jacobian at the EE point; ``send_wrench()`` maps
   ``τ = Jᵀ w`` (+ gravity compensation, unless the robot's controller
   already adds it, as FRI does) and clips to the joint torque limits. The
   session then runs its 1 kHz loop against the real arm unchanged.
2. The paper's split: a 200 Hz–1 kHz impedance controller runs on the robot
   side (C++), and Python sends it only the DS parameters ``(x*, A)`` and the
   gains ``D(c)`` at the belief rate. Then ``read()`` still reports the state
   and ``send_wrench`` is not used in the fast loop; the same
   ``nudgebot.control.impedance`` law is what the robot-side controller implements.
"""

from __future__ import annotations

import abc
from typing import NamedTuple

import numpy as np

__all__ = ["Applied", "Robot", "RobotState"]


class RobotState(NamedTuple):
    """One snapshot of the arm, all in the world frame, SI units."""

    ee_position: np.ndarray  # (3,) m, world
    ee_quat: np.ndarray  # (4,) wxyz, world; EE z axis points out of the flange
    ee_twist: np.ndarray  # (6,) [v m/s, ω rad/s], world axes, at the EE point
    jacobian: np.ndarray  # (6, 7) world, rows [linear; angular], at the EE point
    q: np.ndarray  # (7,) rad
    qd: np.ndarray  # (7,) rad/s
    time_s: float  # s since connect / reset


class Applied(NamedTuple):
    """What the robot actually applied after clipping to its limits."""

    wrench: np.ndarray  # (6,) [f N, m N·m], world axes, at the EE point
    joint_torques: np.ndarray  # (7,) N·m, the torques the motors produce
    clipped: bool  # True if any joint torque hit its limit


class Robot(abc.ABC):
    """A torque-controlled 7-DoF arm seen from the controller.

    Subclasses implement the four abstract methods; ``send_wrench`` and
    ``send_torques`` validate their input (raising
    :class:`nudgebot.errors.NudgebotError`) before touching hardware.
    """

    n_joints: int = 7
    timestep_s: float = 0.001  # s, the control period: one state in, one command out

    @abc.abstractmethod
    def connect(self) -> None:
        """Open the connection (or start the simulation); idempotent."""

    @abc.abstractmethod
    def read(self) -> RobotState:
        """Return the latest state without waiting for a new one (any thread may ask); arrays are
        fresh copies the caller may keep."""

    @abc.abstractmethod
    def send_wrench(self, wrench_world: np.ndarray) -> Applied:
        """Command a wrench (6,) [f N, m N·m] at the EE point, world axes.

        The robot maps it to joint torques (``Jᵀ w`` plus its own gravity
        compensation), clips them to the torque limits and returns what it
        applied.
        """

    @abc.abstractmethod
    def send_torques(self, tau: np.ndarray) -> Applied:
        """Command joint torques (7,) N·m (no gravity compensation added)."""

    @abc.abstractmethod
    def disconnect(self) -> None:
        """Stop commanding torques and release the arm; idempotent."""

    # -- the 1 kHz path: the session's loop, no validation, no copies ---------------------------------
    def read_unchecked(self) -> RobotState:
        """:meth:`read` for the control loop, once per control period: the arrays may be the robot's own
        buffers, valid until the next ``send_*`` or step — read them, do not keep or modify them.

        A real arm returns its *next* state here, waiting for it: the arm's clock then paces the loop
        (libfranka's ``readOnce``, FRI's monitoring message). A simulator returns the state its last
        step left. Default: :meth:`read`."""
        return self.read()

    def send_wrench_unchecked(self, wrench_world: np.ndarray) -> None:
        """:meth:`send_wrench` for the control loop: ``wrench_world`` (6,) [f N, m N·m] world must be
        finite (the caller computed it); applies the same torques, reports nothing.
        Default: :meth:`send_wrench`."""
        self.send_wrench(wrench_world)

    def external_wrench_estimate(self) -> np.ndarray | None:
        """The wrench (6,) [f N, m N·m] world others apply at the EE, if the arm can tell.

        A real iiwa estimates it from its joint torque sensors (FRI's external torques
        mapped through J⁺ᵀ). None means unknown; the session then falls back on the
        tracking error to tell a push from a bump.
        """
        return None

    def task_inertia(self) -> np.ndarray | None:
        """Λ (6, 6) [kg, kg·m, kg·m²] world: the end effector's operational-space inertia
        (J M⁻¹ Jᵀ)⁻¹ at the current joints, if the arm can tell.

        A real iiwa or FR3 gives its joint-space mass matrix M (FRI, libfranka). The session
        uses Λ to feed the DS's own acceleration forward (nudgebot.control.feedforward); None means
        unknown, and the controller is then the paper's damping-only law.
        """
        return None

    def set_payload(self, mass_kg: float) -> None:
        """What the hand holds weighs ``mass_kg`` (kg; 0: nothing): an arm that can carries its weight and
        leaves it out of its force estimate. Default: nothing to do (an arm without a payload model)."""

    def link_positions(self) -> np.ndarray | None:
        """(L, 3) m world: the arm's link origins from the base to the flange, for viewers; None if unknown."""
        return None

    def __enter__(self) -> "Robot":
        self.connect()
        return self

    def __exit__(self, *exc: object) -> None:
        self.disconnect()
