"""A Franka FR3 through libfranka (pylibfranka), behind :class:`nudgebot.robot.base.Robot`.

``connect()`` opens the connection (``pylibfranka.Robot(host, RealtimeConfig.kIgnore)``), sets the
collision thresholds high enough for a person to push, loads libfranka's dynamics model and starts
torque control. Of the threads, only the loop's runs at the real-time priority libfranka grants
(:mod:`nudgebot.robot.franka.realtime`). From then on the FR3's clock drives the loop: ``read_unchecked()``
waits for the next state (``readOnce``, one per millisecond) and ``send_wrench_unchecked(w)`` answers it
(``writeOnce(Torques)``) with, per joint (7,) N·m (the shaping in :mod:`nudgebot.robot.franka.safety`)::

    τ = rate_limit(clip(Jᵀ sat(w) + τ_null + τ_limit))        no gravity: the FR3 adds it

Frames: the robot's base frame is the world frame; the EE point is libfranka's EE frame
(``O_T_EE``, the flange plus ``F_T_EE``: the Franka Hand's fingertip centre by default).
libfranka's matrices are column-major: ``O_T_EE`` (16,) is read as ``T[r, c] = O_T_EE[4c + r]``. The
Jacobian at the EE point, rows [v; ω] (what ``Model.zero_jacobian`` gives), comes from the compiled
kinematics of :mod:`nudgebot.robot.franka.jacobian`: one call into libfranka's model fewer per cycle.

The external wrench is the FR3's own estimate (``O_F_ext_hat_K``, from its joint torque sensors)
when it reports one; otherwise (franky-sim reports zeros) a momentum observer
(:mod:`nudgebot.robot.momentum_observer`) on libfranka's model: ``mass``, ``coriolis``, ``gravity``
and the measured joint torques ``tau_J``, less the joints' friction band (:mod:`nudgebot.robot.friction`:
what friction may explain is not a person). It is updated after each command is out, so the time from
state to command stays short; so is the null-space posture term (every ``posture_period_cycles``).

A payload (:meth:`FrankaRobot.set_payload`, the held object's mass) is carried by the command — its weight
``m g`` at the EE point is added as ``Jᵀ [0, 0, m g]`` — and taken out of either estimate. libfranka's own
load cannot change while torque control runs (``setLoad`` is refused during a motion), so the payload
goes into the model here instead.

``timing`` reads out the control timing: cycles, cycles whose compute (state in → command out)
exceeded ``compute_budget_s``, the largest wall-clock gap between states, states the arm sent that
the loop never saw, and libfranka errors.
"""

from __future__ import annotations

import math
import time
from array import array
from typing import Sequence

import numpy as np

from nudgebot._checks import finite_vector
from nudgebot.control.feedforward import regularised_inertia
from nudgebot.errors import NudgebotError
from nudgebot.robot import friction_kernel
from nudgebot.robot.base import Applied, Robot, RobotState
from nudgebot.robot.contact_estimate import ContactEstimate
from nudgebot.robot.franka.command_kernel import limit_rows, shape_wrench_command
from nudgebot.robot.franka.config import CONTROL_PERIOD_S, FrankaConfig
from nudgebot.robot.franka.jacobian import ee_state_into
from nudgebot.robot.franka.kinematics import fr3_link_origins
from nudgebot.robot.franka.lib import import_pylibfranka, one_line_cause, quat_from_column_major
from nudgebot.robot.franka.realtime import LoopScheduling
from nudgebot.robot.franka.safety import (
    LimitBands,
    limit_rate,
    limit_torques,
    saturate_wrench,
)
from nudgebot.robot.franka.timing import ComputeHistogram, ControlTiming
from nudgebot.robot.friction import BREAKAWAY_RAD_S2
from nudgebot.robot.posture import null_space_torque

__all__ = ["ControlTiming", "FrankaRobot", "import_pylibfranka", "one_line_cause", "quat_from_column_major"]

STANDARD_GRAVITY_M_S2 = (0.0, 0.0, -9.81)  # base frame, for a state that reports no base acceleration
_perf = time.perf_counter


class FrankaRobot(Robot):
    """A Franka FR3 at ``host`` (its FCI address; franky-sim serves one on a loopback address)."""

    timestep_s = CONTROL_PERIOD_S

    def __init__(self, host: str, config: FrankaConfig = FrankaConfig()) -> None:
        if not isinstance(host, str) or not host:
            raise NudgebotError(f"FrankaRobot: expected the robot's host (its address) as a non-empty string, "
                                f"got {host!r}")
        if not isinstance(config, FrankaConfig):
            raise NudgebotError(f"FrankaRobot: config must be a FrankaConfig, got {type(config).__name__}")
        self.host = host
        self.config = config
        self._bands = LimitBands.of(config)
        self._max_step_nm = config.max_torque_rate_nm_s * CONTROL_PERIOD_S
        self._limits = limit_rows(self._bands, config.max_force_n, config.max_moment_nm, self._max_step_nm)  # (7, 7)
        # the EE point (3,) m in the flange frame (F_T_EE's, set at connect), then (cos, sin) of half the tool's
        # turn about its z axis: q ⊗ (c, 0, 0, s)
        self._tool = np.array([0.0, 0.0, 0.0, math.cos(0.5 * config.tool_yaw_rad), math.sin(0.5 * config.tool_yaw_rad)])
        self._lib = self._torques = None  # pylibfranka, its Torques
        self._robot = None  # pylibfranka.Robot
        self._model = None  # pylibfranka.Model
        self._control = None  # pylibfranka.ActiveControlBase while torque control runs
        self._started = False  # torque control was started since connect
        self._histogram = ComputeHistogram()  # the cycles' compute
        # real time for the loop's thread only
        self._scheduling = LoopScheduling(config.realtime, config.realtime_priority, f"FrankaRobot at {host}")
        self._state = None  # the latest pylibfranka.RobotState
        self._contact = ContactEstimate(config.friction, config.observer)  # used while the arm reports none
        self._friction_rows = friction_kernel.friction_rows(config.friction)
        self._payload_n = 0.0  # N, the weight of what the hand holds beyond libfranka's load
        self._period_s = CONTROL_PERIOD_S  # s, the robot's clock between the last two states read
        # the state's buffers (read_unchecked hands out views of them)
        # q (7,) rad, q̇ (7,) rad/s and O_T_EE (16,) column-major, as libfranka sends them: one buffer, filled
        # from the state's lists at once
        self._read = np.zeros(30)
        self._q, self._qd, self._pose = self._read[:7], self._read[7:14], self._read[14:]
        self._read_view = memoryview(self._read)
        self._ee = np.zeros(13)  # the three below, filled by one compiled call
        self._position = self._ee[:3]  # (3,) m base frame
        self._quat = self._ee[3:7]  # (4,) wxyz base frame
        self._twist = self._ee[7:]  # (6,) [v m/s, ω rad/s] base frame
        self._jac_t = np.zeros((7, 6))  # (7, 6) Jᵀ, base frame, rows: joints; libfranka's column-major J as is
        self._time_s = 0.0
        self._t0_s = 0.0  # the robot's clock at connect, s
        self._q_list: list[float] = [0.0] * 7
        self._qd_list: list[float] = [0.0] * 7
        self._last_tau = np.zeros(7)  # (7,) N·m, the previous command (the rate limit's reference)
        self._tau = np.zeros(7)  # (7,) N·m, the command being shaped (swapped with _last_tau once sent)
        self._tau_null: list[float] = [0.0] * 7  # N·m, held between refreshes
        # N·m, added to every wrench command: τ_null, the friction compensation and the payload's weight,
        # computed after each command for the next
        self._tau_extra = np.zeros(7)  # (7,)
        self._tau_wrench = np.zeros(7)  # (7,) N·m, Jᵀ w of the last wrench command
        self._posture: list[float] = [0.0] * 7  # rad
        self._own_estimate = False  # the arm reports O_F_ext_hat_K
        self._gravity_fixed = False  # the arm reports no base acceleration (O_ddP_O): standard gravity put in
        self._reset_timing()

    # -- Robot interface ----------------------------------------------------

    def connect(self) -> None:
        """Connect, set the collision thresholds, load the model and read the first state; idempotent.
        Torque control starts with the control loop's first :meth:`read_unchecked`, so whatever is set
        up in between (a planner, a filter process) costs the arm no missed commands."""
        if self._robot is not None:
            return
        lib = self._lib = import_pylibfranka()
        self._torques = lib.Torques
        try:
            with self._scheduling.connecting():
                robot = lib.Robot(self.host, lib.RealtimeConfig.kIgnore)
        except Exception as exc:  # e.g. NetworkException: refused, unknown host
            raise NudgebotError(f"FrankaRobot: cannot connect to {self.host}: {one_line_cause(exc)}") from None
        try:
            c = self.config
            robot.set_collision_behavior(list(c.collision_torque_nm), list(c.collision_torque_nm),
                                         list(c.collision_force_n), list(c.collision_force_n))
            self._model = robot.load_model()
            first = robot.read_once()
        except Exception as exc:
            raise NudgebotError(f"FrankaRobot: cannot set up {self.host}: {one_line_cause(exc)}") from None
        self._robot = robot
        self._tool[:3] = first.F_T_EE[12:15]  # fixed while a motion runs (setEE is refused then)
        self._t0_s = first.time.to_sec()
        self._last_tau[:] = first.tau_J_d
        self._posture = list(first.q) if c.posture_q is None else list(c.posture_q)
        self._gravity_fixed = not any(first.O_ddP_O)
        self._tau_null = [0.0] * 7
        self._tau_extra = np.zeros(7)
        self._contact.reset()
        self._reset_timing()
        self._started = False
        self._fill(first, 0.0)
        self._warm_up(first)

    def disconnect(self) -> None:
        """End torque control (a final zero command marked ``motion_finished``), stop, close; idempotent."""
        control, robot = self._control, self._robot
        self._control = self._robot = self._model = self._state = None
        if control is not None:
            try:
                control.readOnce()
                finished = self._lib.Torques([0.0] * 7)
                finished.motion_finished = True
                control.writeOnce(finished)
            except Exception:  # the motion already ended (a reflex, a lost connection): nothing to finish
                self._errors += 1
        if robot is not None:
            try:
                robot.stop()
            except Exception:
                self._errors += 1
        self._scheduling.lower()

    def read(self) -> RobotState:
        """A copy of the latest state (the one read at connect, before the loop); it does not wait (the
        control loop's ``read_unchecked`` does)."""
        self._require_state()
        return RobotState(self._position.copy(), self._quat.copy(), self._twist.copy(), self._jac_t.T.copy(),
                          self._q.copy(), self._qd.copy(), self._time_s)

    def read_unchecked(self) -> RobotState:
        """Wait for the FR3's next state (``readOnce``) and fill the robot's buffers from it (views,
        valid until the next read)."""
        control = self._control
        if control is None:
            control = self._start_control()
        try:
            state, period = control.readOnce()
        except Exception as exc:
            raise self._failure("reading the state", exc) from None
        now = _perf()
        if self._pending is not None:  # a state read and not answered: its bookkeeping now
            self._account()
        period_s = period.to_sec()  # 0 for the first state of a motion
        self._t_previous, self._t_state, self._pending = self._t_state, now, period_s
        # the arm's clock: its periods since the motion's first state (one call fewer than state.time)
        return self._fill(state, self._time_s + period_s if period_s else state.time.to_sec() - self._t0_s)

    def _account(self) -> None:
        """The gap and the states missed before the state last read, and its period: once its command is out."""
        if self._pending is None:
            return
        period_s, self._pending = self._pending, None
        if self._t_previous:
            gap = self._t_state - self._t_previous
            if gap > self._max_gap_s:
                self._max_gap_s = gap
            missed = round(period_s / CONTROL_PERIOD_S) - 1
            if missed > 0:
                self._missed += missed
        self._period_s = period_s or CONTROL_PERIOD_S  # 0 for the first state of a motion

    def _fill(self, state, time_s: float) -> RobotState:
        """The robot's buffers from a pylibfranka state at ``time_s`` on the arm's clock since connect; views
        of them."""
        self._state = state
        q, qd, pose = state.q, state.dq, state.O_T_EE
        self._q_list, self._qd_list = q, qd
        self._read_view[:] = array("d", q + qd + pose)  # one copy, cheaper than numpy converting lists
        ee_state_into(self._read, self._tool, self._ee, self._jac_t)  # the pose, J q̇ and Jᵀ
        jac = self._jac_t.T  # (6, 7) view
        self._time_s = time_s
        return RobotState(self._position, self._quat, self._twist, jac, self._q, self._qd, self._time_s)

    def send_wrench(self, wrench_world: np.ndarray) -> Applied:
        """Command the wrench (6,) [f N, m N·m] at the EE, base frame, for the state just read."""
        self._require_state()
        w = finite_vector(wrench_world, 6, "wrench_world (f N, m N·m)")
        applied = saturate_wrench(w.tolist(), self.config.max_force_n, self.config.max_moment_nm)
        self._tau_wrench[:] = self._jac_t.dot(applied)
        tau = (self._tau_wrench + self._tau_extra).tolist()
        clipped = self._command(tau)
        return self._report(tau, applied, clipped, with_null=True)

    def send_wrench_unchecked(self, wrench_world: Sequence[float]) -> None:
        """:meth:`send_wrench` for the control loop: ``wrench_world``, 6 finite floats [f N, m N·m] base frame
        (a tuple, list or (6,) array), is not checked; nothing is reported."""
        if wrench_world.__class__ is not np.ndarray:  # the session's kernel output is one already
            wrench_world = np.array(wrench_world, dtype=float)
        tau = self._tau
        shape_wrench_command(wrench_world, self._read, self._jac_t, self._tau_extra, self._last_tau, self._limits,
                             self._tau_wrench, tau)
        self._send(tau.tolist())
        self._tau, self._last_tau = self._last_tau, tau

    def send_torques(self, tau: np.ndarray) -> Applied:
        """Command joint torques (7,) N·m beyond the FR3's own gravity compensation (limit springs,
        clipping and the rate limit still apply)."""
        self._require_state()
        t = finite_vector(tau, 7, "tau (N·m)").tolist()
        self._tau_wrench[:] = 0.0  # joint torques are the caller's: no friction break-away added
        clipped = self._command(t)
        return self._report(t, None, clipped, with_null=False)

    def external_wrench_estimate(self) -> np.ndarray | None:
        """(6,) [f N, m N·m] base frame at the EE: the FR3's ``O_F_ext_hat_K`` when it reports one,
        else the momentum observer's τ_ext through the pseudo-inverse of Jᵀ. None before the first state."""
        state = self._state
        if state is None:
            return None
        if self._own_estimate:
            wrench = np.array(state.O_F_ext_hat_K)
            wrench[2] += self._payload_n  # the payload's weight (0, 0, −m g) acts on the arm: not a person
            return wrench
        return self._contact.wrench(self._jac_t.T)

    def set_payload(self, mass_kg: float) -> None:
        """What the hand holds weighs ``mass_kg`` (kg, ≥ 0; 0: nothing): the command carries its weight at
        the EE point and the force estimate leaves it out."""
        if not (isinstance(mass_kg, (int, float)) and math.isfinite(mass_kg) and 0.0 <= mass_kg <= 3.0):
            raise NudgebotError(f"FrankaRobot.set_payload: expected a mass in kg within 0..3 (the FR3's payload), "
                                f"got {mass_kg!r}")
        self._payload_n = float(mass_kg) * -STANDARD_GRAVITY_M_S2[2]

    def task_inertia(self) -> np.ndarray | None:
        """Λ (6, 6) base frame at the EE: (J M⁻¹ Jᵀ + ε I)⁻¹ from libfranka's mass matrix of the latest
        state. None before the first state."""
        state = self._state
        if state is None:
            return None
        mass = np.reshape(self._model.mass(state), (7, 7))  # symmetric: column-major is row-major
        jac_t = self._jac_t
        return regularised_inertia(jac_t.T @ np.linalg.solve(mass, jac_t))

    def link_positions(self) -> np.ndarray | None:
        """(9, 3) m base frame: the base, joints 1..7 and the flange at the latest state, from the FR3's
        DH parameters (pylibfranka gives no per-link pose). None before the first state."""
        if self._state is None:
            return None
        return fr3_link_origins(self._q_list)

    joint_residual = property(lambda self: self._contact.residual,
                              doc="(7,) N·m: the momentum observer's residual less the payload, before the friction "
                                  "band (what friction and a person together exert; zeros while the arm reports "
                                  "an estimate of its own).")

    @property
    def timing(self) -> ControlTiming:
        quantile = self._histogram.quantile
        return ControlTiming(self._cycles, self._slow, self._max_compute_s, self._total_compute_s, self._max_gap_s,
                             self._missed, self._errors, quantile(0.5), quantile(0.99), quantile(0.999),
                             self._scheduling.loop_priority)

    @property
    def connected(self) -> bool:
        """Connected, and torque control not ended by a libfranka error."""
        return self._robot is not None and not (self._started and self._control is None)

    # -- internals ----------------------------------------------------------

    def _command(self, tau: list[float]) -> bool:
        """Shape ``tau`` (7 floats N·m, in place), send it, then do the cycle's deferred work.
        Returns whether the limits clipped it."""
        clipped = limit_torques(tau, self._q_list, self._qd_list, self._bands)
        clipped |= limit_rate(tau, self._last_tau, self._max_step_nm)
        self._send(tau)
        self._last_tau[:] = tau
        return clipped

    def _send(self, tau: list[float]) -> None:
        """Send the shaped ``tau`` (7 floats N·m), count the cycle's compute, then do its deferred work."""
        try:
            self._control.writeOnce(self._torques(tau))
        except Exception as exc:
            raise self._failure("sending the command", exc) from None
        compute = _perf() - self._t_state
        self._cycles += 1
        if compute > self._budget_s:
            self._slow += 1
        if compute > self._max_compute_s:
            self._max_compute_s = compute
        self._total_compute_s += compute
        self._histogram.add(compute)
        self._account()
        self._after_command()

    def _after_command(self) -> None:
        """The work that can wait until the command is out: the observer and the posture term."""
        state = self._state
        cycle = self._cycles
        if (cycle - 1) % self.config.posture_period_cycles == 0:
            self._refresh_posture()
            ext = state.O_F_ext_hat_K
            self._own_estimate = any(ext)
        model = self._model
        mass = np.reshape(model.mass(state), (7, 7))  # symmetric: column-major is row-major
        friction = self.config.friction
        extra = np.array(self._tau_null)
        if friction.spread < 1.0:  # sticking joints break away toward M⁻¹ (Jᵀ w + τ_null): the whole command
            friction_kernel.add_friction_compensation(self._qd, np.linalg.solve(mass, self._tau_wrench + extra),
                                                      self._friction_rows, BREAKAWAY_RAD_S2, extra)
        if self._payload_n:
            extra += self._payload_tau()
        self._tau_extra = extra
        if self._own_estimate:
            return
        if self._gravity_fixed:
            state.O_ddP_O = STANDARD_GRAVITY_M_S2  # libfranka's gravity() takes gravity from the state
        dt = self._period_s
        contact = self._contact
        if contact.restarts_after(dt):  # a long gap: the momentum integral restarts from this state
            contact.reset()
            dt = CONTROL_PERIOD_S
        # the payload's weight is an external torque the model knows: Jᵀ [0, 0, −m g]
        contact.update(mass, np.array(model.coriolis(state)), np.array(model.gravity(state)), np.array(state.tau_J),
                       self._qd, dt, -self._payload_tau() if self._payload_n else None)

    def _warm_up(self, state) -> None:
        """Load the compiled kernels of the cycle (the observer, its wrench, the friction compensation, the
        command's shaping; the Jacobian's loaded with the first state) on scratch copies with this state's
        arrays, before torque control starts: numba compiles or reads its cache on a kernel's first call
        (0.1–2 s), which a 1 kHz cycle must never wait for."""
        mass = np.reshape(self._model.mass(state), (7, 7))
        scratch = ContactEstimate(self.config.friction, self.config.observer)
        arrays = (np.array(self._model.coriolis(state)), np.array(self._model.gravity(state)), np.array(state.tau_J))
        scratch.update(mass, *arrays, self._qd, CONTROL_PERIOD_S, None)
        scratch.update(mass, *arrays, self._qd, CONTROL_PERIOD_S, -self._payload_tau())  # as with a payload
        scratch.wrench(self._jac_t.T)
        extra = np.array(self._tau_null)
        friction_kernel.add_friction_compensation(self._qd, np.linalg.solve(mass, self._tau_wrench + extra),
                                                  self._friction_rows, BREAKAWAY_RAD_S2, extra)
        shape_wrench_command(np.zeros(6), self._read, self._jac_t, extra, self._last_tau.copy(), self._limits,
                             np.zeros(7), np.zeros(7))

    def _payload_tau(self) -> np.ndarray:
        """Jᵀ [0, 0, m g] (7,) N·m: the joint torques that carry the payload's weight at the EE point."""
        return self._jac_t[:, 2] * self._payload_n

    def _refresh_posture(self) -> None:
        c = self.config
        tau = null_space_torque(self._jac_t.T, self._q_list, self._qd_list, self._posture, c.posture_stiffness,
                                c.posture_damping)
        self._tau_null = [0.0] * 7 if tau is None else tau

    def _report(self, tau: list[float], wrench: list[float] | None, clipped: bool, with_null: bool) -> Applied:
        """What was sent: the torques, and the EE wrench they exert beyond the posture and limit terms."""
        torques = np.array(tau)
        if wrench is None or clipped:
            rhs = torques - np.array(self._tau_extra) if with_null else torques
            w = np.linalg.lstsq(self._jac_t, rhs, rcond=None)[0]
        else:
            w = np.array(wrench)
        return Applied(w, torques, clipped)

    def _failure(self, what: str, exc: Exception) -> NudgebotError:
        """A libfranka exception during control: counted; the motion has ended."""
        self._errors += 1
        self._control = None
        self._scheduling.lower()
        errors = ""
        state = self._state
        if state is not None and state.last_motion_errors:
            errors = f" (last motion errors: {state.last_motion_errors})"
        return NudgebotError(f"FrankaRobot at {self.host}: libfranka error while {what}: "
                             f"{one_line_cause(exc)}{errors}")

    def _reset_timing(self) -> None:
        self._budget_s = self.config.compute_budget_s
        self._cycles = self._slow = self._missed = self._errors = 0
        self._max_compute_s = self._total_compute_s = self._max_gap_s = 0.0
        self._t_state = self._t_previous = 0.0
        self._pending = None  # the period, s, of the state last read, until it is answered
        self._histogram.clear()

    def _start_control(self):
        """Torque control, once per connect: after a libfranka error it stays ended."""
        self._require_connected()
        if self._started:
            raise NudgebotError(f"FrankaRobot at {self.host}: torque control has ended; connect again to restart it")
        self._started = True
        self._scheduling.raise_loop_thread()  # before the motion: realtime='enforce' refused starts none
        try:
            self._control = self._robot.start_torque_control()
        except Exception as exc:
            self._scheduling.lower()
            raise NudgebotError(f"FrankaRobot: cannot start torque control on {self.host}: "
                                f"{one_line_cause(exc)}") from None
        self._scheduling.hold()  # libfranka's start sets a policy of its own on the calling thread
        return self._control

    def _require_connected(self) -> None:
        if self._robot is None:
            raise NudgebotError(f"FrankaRobot at {self.host} is not connected: call connect() first")

    def _require_state(self) -> None:
        self._require_connected()
        if self._state is None:
            raise NudgebotError(f"FrankaRobot at {self.host}: read() a state before sending a command")
