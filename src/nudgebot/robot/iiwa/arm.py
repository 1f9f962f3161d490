"""The KUKA LBR iiwa 14 R820 in MuJoCo, behind :class:`nudgebot.robot.base.Robot`.

Torque control at 1 kHz (timestep 1 ms, ``<motor>`` actuators, gear 1).
``send_wrench(w)`` applies, per joint (7,) N·m, clipped to the torque limits::

    τ = Jᵀ w + qfrc_bias + τ_null + τ_limit

- ``Jᵀ w``: the wrench (6,) [f, m] at the EE site, world axes (``mj_jacSite``).
- ``qfrc_bias``: exact gravity + Coriolis compensation: zero wrench holds still.
- ``τ_null`` (posture, in the null space) and ``τ_limit`` (out of the margin before
  each joint limit, with the resistance η9): :mod:`nudgebot.robot.iiwa.joint_terms`.

- friction compensation (:func:`nudgebot.robot.friction.friction_compensation`, compiled in
  :mod:`nudgebot.robot.friction_kernel`):
  the joints have Coulomb friction (``frictionloss``) and viscous damping in the
  MJCF, as a real arm's do; the command adds back what the friction model is
  sure of, as a real arm's identified model would.

``send_torques(τ)`` applies τ + the limit spring, clipped, with no compensation
added (τ may hold gravity compensation, so it is not resisted).

The external-wrench estimate is a real arm's by default (``force_estimate="observer"``):
a momentum observer (:mod:`nudgebot.robot.momentum_observer`) on MuJoCo's model of
the arm without its friction — mass matrix, ``qfrc_bias``, the actuator torques —
less the friction band, mapped to the EE point. So the session meets the lag, the
friction and the blind spots a real arm's estimate has. ``force_estimate="exact"``
reports the applied external wrench instead (the idealised check).

Stepping runs ``mj_step2`` then ``mj_step1``, so after ``step()`` kinematics,
Jacobian and ``qfrc_bias`` belong to the new ``qpos``; the last command is held
over the n steps of ``step(n)``. ``apply_external_force(f, m)`` (the human)
acts at the EE site point — ``xfrc_applied`` on the last link with the moment
shifted to its CoM, redone every physics step — until changed or cleared.
"""


from __future__ import annotations

import mujoco
import numpy as np

from nudgebot._checks import finite_vector
from nudgebot.control import kernel as control_kernel
from nudgebot.control.feedforward import INERTIA_REGULARISATION, regularised_inertia
from nudgebot.errors import NudgebotError
from nudgebot.robot import friction_kernel, limits
from nudgebot.robot.base import Applied, Robot, RobotState
from nudgebot.robot.contact_estimate import ContactEstimate
from nudgebot.robot.friction import BREAKAWAY_RAD_S2, JointFriction
from nudgebot.robot.iiwa import mujoco_c
from nudgebot.robot.iiwa.batch import QuietArm
from nudgebot.robot.iiwa.hand_forces import HandForces
from nudgebot.robot.iiwa.joint_terms import JointTerms
from nudgebot.robot.iiwa.model import HOME_Q, TORQUE_LIMITS_NM, arm_indices, load_model
from nudgebot.robot.momentum_observer import MomentumObserverConfig

__all__ = ["FORCE_ESTIMATES", "MujocoRobot"]

FORCE_ESTIMATES = ("observer", "exact")
# The friction model the arm's controller and estimate use: the MJCF's own frictionloss and damping, known
# as an identification on the arm would know them (docs/design.md "Contact means a person").
FRICTION_SPREAD = 0.05
FRICTION_MARGIN_NM = 0.1

# module globals: one attribute lookup less per call at 1 kHz
_step1, _step2, _jac_site, _mat2quat = mujoco.mj_step1, mujoco.mj_step2, mujoco.mj_jacSite, mujoco.mju_mat2Quat
_dot = np.dot


class MujocoRobot(Robot):
    """The simulated iiwa14. Call ``connect()`` (resets to ``home_q``) first.

    ``model`` may be any compiled model that contains the iiwa14 joints,
    motors and the ``ee`` site (e.g. a kitchen built on :func:`iiwa14_spec`);
    the arm's 7 dofs and 7 motors must be contiguous.
    """

    def __init__(
        self,
        model: mujoco.MjModel | None = None,
        *,
        home_q: np.ndarray = HOME_Q,
        posture_stiffness: float = 10.0,  # N·m/rad, null space only
        posture_damping: float = 2.0,  # N·m·s/rad, null space only
        null_space_period_steps: int = 40,
        limit_margin_rad: float = 0.15,
        limit_resistance: float = limits.JOINT_LIMIT_RESISTANCE,  # η9, in [0, 1]; 1: none
        force_estimate: str = "observer",
        observer: MomentumObserverConfig = MomentumObserverConfig(),
    ) -> None:
        if model is not None and not isinstance(model, mujoco.MjModel):
            raise NudgebotError(f"model must be a mujoco.MjModel (or None for the iiwa14), got {type(model)}")
        m = self._m = load_model() if model is None else model
        self._d = mujoco.MjData(m)
        self._dt = float(m.opt.timestep)  # s; cached, m.opt is slow to reach from Python
        self._half_dt = 0.5 * self._dt  # s: the divergence check's tolerance on the clock
        self._connected = False
        arm = arm_indices(m)
        self._joint_ids, self._site, self._body = arm.joint_ids, arm.site, arm.body
        self._qsl, self._dsl, self._asl = arm.qpos, arm.dof, arm.actuator

        self._lo = m.jnt_range[self._joint_ids, 0].copy()  # (7,) rad
        self._hi = m.jnt_range[self._joint_ids, 1].copy()  # (7,) rad
        self._home = finite_vector(home_q, 7, "home_q")
        self._check_in_range(self._home, "home_q")
        if force_estimate not in FORCE_ESTIMATES:
            raise NudgebotError(f"force_estimate: expected one of {FORCE_ESTIMATES}, got {force_estimate!r}")
        self.force_estimate = force_estimate
        self.friction = JointFriction(tuple(m.dof_frictionloss[self._dsl].tolist()),
                                      tuple(m.dof_damping[self._dsl].tolist()), (FRICTION_MARGIN_NM,) * 7,
                                      FRICTION_SPREAD, source="the model's frictionloss and damping")
        self._contact = ContactEstimate(self.friction, observer) if force_estimate == "observer" else None
        self._tau_max = TORQUE_LIMITS_NM.copy()  # (7,) N·m
        self._tau_min = -self._tau_max

        d = self._d
        # Views into MjData (stable for the data's lifetime).
        self._qpos = d.qpos[self._qsl]  # (7,) rad
        self._qvel = d.qvel[self._dsl]  # (7,) rad/s
        self._bias = d.qfrc_bias[self._dsl]  # (7,) N·m
        self._ctrl = d.ctrl[self._asl]  # (7,) N·m
        self._actuator_force = d.actuator_force[self._asl]  # (7,) N·m, what the motors applied last step
        self._mass_full = np.zeros((m.nv, m.nv))  # (nv, nv) kg·m², the observer's M
        self._tau_w = np.zeros((1, m.nv))  # (1, nv) N·m, Jᵀ w of the command
        self._qdd_w = np.zeros((1, m.nv))  # (1, nv) rad/s², M⁻¹ Jᵀ w
        self._ee_pos = d.site_xpos[self._site]  # (3,) world
        self._ee_mat = d.site_xmat[self._site]  # (9,) world
        self._com = d.xipos[self._body]  # (3,) world, last link CoM
        self._xfrc = d.xfrc_applied[self._body]  # (6,) world, at CoM
        # Preallocated work arrays.
        # (8, nv): the EE Jacobian (6 rows, world [lin; ang]), then a spare row and τ_null (τ = Jᵀ w + qfrc_bias
        # + τ_null is one compiled call: friction_kernel.command_torques)
        self._jac_full = np.zeros((8, m.nv))
        self._jacp, self._jacr = self._jac_full[:3], self._jac_full[3:6]
        self._jac = self._jac_full[:6, self._dsl]  # (6, 7) world, a view
        self._jac_fresh = False
        self._minv_jt = np.zeros((6, m.nv))  # (6, nv): (M⁻¹ Jᵀ)ᵀ, for task_inertia
        # (4,) wxyz world: a site fixed unrotated on its body turns with it, so the body's quaternion
        # (a view) is the site's; otherwise it is converted from the site's matrix on every read
        self._quat_is_body = bool(m.site_bodyid[self._site] == self._body and
                                  np.array_equal(m.site_quat[self._site], (1.0, 0.0, 0.0, 0.0)))
        self._quat = d.xquat[self._body] if self._quat_is_body else np.zeros(4)
        self._twist = np.zeros(6)  # (6,) world
        self._tau = np.zeros(7)  # (7,) N·m, before clipping
        self._diff = np.zeros(7)  # (7,) N·m, commanded − applied
        self._zeros7 = np.zeros(7)
        self._tau_null = self._jac_full[7, self._dsl]  # (7,) N·m view, held between refreshes
        self._terms = JointTerms(self._lo, self._hi, self._home, posture_stiffness, posture_damping, limit_margin_rad,
                                 limit_resistance, self._tau_max, self._dt, null_space_period_steps, self._tau_null)
        self._command = np.zeros(7)  # (7,) N·m, Jᵀ w + τ_null while near a limit
        self._steps = 0
        self._forces = HandForces(float(-m.opt.gravity[2]), self._ee_pos, self._com, self._xfrc)
        self._w_carried = np.zeros(6)  # (6,) the command's wrench with the payload's weight carried
        self._warn_qacc = d.warning[int(mujoco.mjtWarning.mjWARN_BADQACC)]  # live view
        self._link_bodies = [i for i in range(1, m.nbody) if m.body_mocapid[i] < 0]  # the arm's links
        self._observe = self._observe_step if self._contact is not None else None
        self._compensate = max(self.friction.coulomb_nm) > 0.0 or max(self.friction.viscous_nms_rad) > 0.0
        self._friction_rows = friction_kernel.friction_rows(self.friction)
        self._add_compensation = friction_kernel.add_friction_compensation
        self._command_torques = friction_kernel.command_torques
        self._tau_w_arm, self._qdd_arm = self._tau_w[0, self._dsl], self._qdd_w[0, self._dsl]  # (7,) views
        self._known = np.zeros(7)  # (7,) N·m, the payload's weight as joint torques (the batch's observer)
        functions = mujoco_c.c_functions()
        # the buffers of the compiled periods (nudgebot.robot.iiwa.batch, in its order)
        self._batch_arm = (
            np.array(functions, dtype=np.int64), mujoco_c.model_address(m), mujoco_c.data_address(d), int(self._site),
            self._quat_is_body, self._qvel, self._bias, self._ctrl, self._ee_pos, self._quat, self._ee_mat, self._com,
            self._xfrc, self._jac_full, self._jac, self._twist, self._tau_null, self._tau_w, self._tau_w_arm,
            self._qdd_w, self._qdd_arm, self._w_carried, self._friction_rows, float(BREAKAWAY_RAD_S2),
            self._mass_full, self._mass_full[self._dsl, self._dsl], self._actuator_force, self._zeros7, self._known,
            self._minv_jt)
        self._batch_observer = (self._contact.kernel_state() if self._contact is not None else
                                ContactEstimate(self.friction, observer).kernel_state())  # unused placeholder
        self._quiet_t0 = 0.0
        self._quiet_inertia = np.empty((6, 6))  # Λ of a compiled trailing period

    # -- properties ---------------------------------------------------------

    model = property(lambda self: self._m, doc="The ``mujoco.MjModel`` (for viewers).")
    data = property(lambda self: self._d, doc="The ``mujoco.MjData`` (for viewers; do not step it).")
    home_q = property(lambda self: self._home.copy(), doc="(7,) rad, a copy.")
    joint_limits = property(lambda self: (self._lo.copy(), self._hi.copy()), doc="(lower, upper) (7,) rad.")
    torque_limits = property(lambda self: self._tau_max.copy(), doc="(7,) N·m, symmetric, a copy.")
    timestep_s = property(lambda self: self._dt, doc="Physics step, s (0.001).")
    quat_from_body = property(lambda self: self._quat_is_body,
                              doc="The EE quaternion is its body's (an unrotated site), not converted from the site.")

    # -- Robot interface ----------------------------------------------------

    def connect(self) -> None:
        """Reset the simulation to the home pose, at rest, time 0."""
        self.reset()
        self._connected = True

    def disconnect(self) -> None:
        self._ctrl[:] = 0.0
        self.clear_external_force()
        self._connected = False

    def read(self) -> RobotState:
        s = self.read_unchecked()
        return RobotState(s.ee_position.copy(), s.ee_quat.copy(), s.ee_twist.copy(), s.jacobian.copy(), s.q.copy(),
                          s.qd.copy(), float(s.time_s))

    def read_unchecked(self) -> RobotState:
        """:meth:`read` without the copies: views of MjData and of the robot's buffers, valid until
        the next step (the Jacobian and twist until the next read)."""
        if not self._connected:
            self._require_connected()
        self._refresh_jacobian()
        _dot(self._jac, self._qvel, out=self._twist)
        if not self._quat_is_body:
            _mat2quat(self._quat, self._ee_mat)
        return RobotState(self._ee_pos, self._quat, self._twist, self._jac, self._qpos, self._qvel, self._d.time)

    def send_wrench(self, wrench_world: np.ndarray) -> Applied:
        """τ = Jᵀ w + qfrc_bias + τ_null + τ_limit, clipped (see module doc)."""
        if not self._connected:
            self._require_connected()
        w = finite_vector(wrench_world, 6, "wrench_world (f N, m N·m)")
        self._joint_torques(w, self._tau)
        terms = self._terms
        return self._apply(self._tau, w, self._tau_null + terms.tau_lim if terms.near_joints else self._tau_null)

    def send_wrench_unchecked(self, wrench_world: np.ndarray) -> None:
        """:meth:`send_wrench` without validation or report: the same torques, unclipped, into ctrl.

        MuJoCo clips them to the motors' ctrlrange, the torque limits, as it applies them
        (``data.actuator_force``), so the arm moves exactly as under :meth:`send_wrench`.
        """
        if not self._connected:
            self._require_connected()
        self._joint_torques(wrench_world, self._ctrl)

    def send_torques(self, tau: np.ndarray) -> Applied:
        """τ + τ_limit, clipped; no gravity compensation is added.

        ``Applied.wrench`` is the EE wrench these torques exert beyond
        gravity/Coriolis compensation, ``J⁺ᵀ (τ_applied − qfrc_bias − τ_limit)``.
        """
        self._require_connected()
        t = finite_vector(tau, 7, "tau (N·m)")
        self._refresh_jacobian()
        terms = self._terms
        if self._steps >= terms.check_due:
            terms.refresh(self._steps, self._qpos, self._qvel, self._jac, with_null_space=False)
        self._tau[:] = t
        extra = terms.limit_torque(self._qpos) if terms.near_joints else self._zeros7
        self._tau += extra
        return self._apply(self._tau, None, extra)

    # -- simulation ---------------------------------------------------------

    def reset(self, q: np.ndarray | None = None) -> None:
        """Time 0, at rest at ``q`` (default home), no command, no external force."""
        mujoco.mj_resetData(self._m, self._d)
        self._steps = 0
        self._terms.restart(0, clear=True)
        self.clear_external_force()
        self.set_joint_positions(self._home if q is None else q)

    def set_payload(self, mass_kg: float) -> None:
        """What the arm's model says its hand holds weighs ``mass_kg`` (kg, 0..14, the iiwa14's payload):
        the command carries that weight at the EE point (``Jᵀ [0, 0, m g]``) and the force estimate
        leaves it out, as a real arm's load model does. What actually hangs on the hand is
        :meth:`set_hand_load`'s; the difference reads as an external force (a person lifting, or not)."""
        self._forces.set_payload(mass_kg)

    def set_hand_load(self, mass_kg: float) -> None:
        """The simulation: an item of ``mass_kg`` (kg, 0..14) hangs on the hand; its weight acts at the
        EE point on every physics step (a force only: the item's own inertia is not simulated)."""
        self._forces.set_hand_load(mass_kg)

    payload_kg = property(lambda self: self._forces.payload_kg, doc="kg, as set_payload set it.")
    hand_load_kg = property(lambda self: self._forces.hand_load_kg, doc="kg, as set_hand_load set it.")

    def set_joint_positions(self, q: np.ndarray, qd: np.ndarray | None = None) -> None:
        """Teleport the arm to ``q`` (7,) rad with velocity ``qd`` (7,) rad/s (default 0)."""
        q = finite_vector(q, 7, "q (rad)")
        self._check_in_range(q, "q")
        v = np.zeros(7) if qd is None else finite_vector(qd, 7, "qd (rad/s)")
        self._qpos[:] = q
        self._qvel[:] = v
        mujoco.mj_forward(self._m, self._d)
        self._jac_fresh = False
        self._terms.restart(self._steps)  # posture/limit terms recomputed at the new q
        if self._contact is not None:  # a teleport: the momentum integral restarts at the new state
            self._contact.reset()

    def apply_external_force(self, force_world: np.ndarray, torque_world: np.ndarray | None = None) -> None:
        """Set the human's force (3,) N and moment (3,) N·m, world, acting at the EE point.

        Persists over later steps until changed or :meth:`clear_external_force`.
        """
        f = finite_vector(force_world, 3, "force_world (N)")
        t = np.zeros(3) if torque_world is None else finite_vector(torque_world, 3, "torque_world (N·m)")
        self.apply_external_wrench_unchecked(np.concatenate((f, t)))

    def apply_external_wrench_unchecked(self, wrench_world: np.ndarray) -> bool:
        """:meth:`apply_external_force` for a wrench (6,) [f N, m N·m] world, without validation: the
        simulated person's force at 1 kHz (a non-finite one shows up as a diverged simulation).
        Returns whether any force or moment is now applied."""
        return self._forces.apply(wrench_world)

    def clear_external_force(self) -> None:
        self._forces.clear()

    external_wrench = property(lambda self: self._forces.ext.copy(), doc="(6,) [f N, m N·m] world, at the EE.")

    def link_positions(self) -> np.ndarray:
        """(L, 3) m world: the origins of the model's bodies that are not mocap markers (the arm's links)."""
        return self._d.xpos[self._link_bodies]

    def task_inertia(self) -> np.ndarray:
        """Λ (6, 6) world [lin; ang] at the EE site: (J M⁻¹ Jᵀ + ε I)⁻¹ (nudgebot.control.feedforward; compiled:
        nudgebot.control.kernel.task_inertia_into), from MuJoCo's factorised mass matrix of the current state
        (``mj_solveM``: no inverse of M formed)."""
        self._require_connected()
        self._refresh_jacobian()
        jac = self._jac_full[:6]  # (6, nv) world
        mujoco.mj_solveM(self._m, self._d, self._minv_jt, jac)  # rows: (M⁻¹ Jᵀ)ᵀ
        inertia = np.empty((6, 6))
        if control_kernel.task_inertia_into(jac, self._minv_jt, INERTIA_REGULARISATION, inertia) != control_kernel.OK:
            return regularised_inertia(jac @ self._minv_jt.T)  # raises, naming what is wrong
        return inertia

    def external_wrench_estimate(self) -> np.ndarray:
        """(6,) [f N, m N·m] world at the EE: the momentum observer's, beyond the friction band (default), or
        the applied external wrench itself (``force_estimate="exact"``)."""
        if self._contact is None:
            return self._forces.exact()
        self._refresh_jacobian()
        return self._contact.wrench(self._jac)

    def step(self, n: int = 1) -> None:
        """Advance physics by n × timestep (1 ms), holding the last command."""
        if n.__class__ is not int and not isinstance(n, np.integer) or n < 1:  # the exact type first: 1 kHz
            raise NudgebotError(f"step(n) needs an integer n ≥ 1, got {n!r}")
        m, d = self._m, self._d
        t0 = d.time
        # MuJoCo resets the data (time 0) when it diverges: the clock then
        # disagrees, except for a reset in the very first step from t = 0,
        # which only the qacc warning counter reveals.
        qacc_warnings = self._warn_qacc.number if t0 == 0.0 else 0
        observe = self._observe
        forces = self._forces
        push = forces.active or forces.load_n != 0.0  # neither changes while stepping
        for _ in range(n):
            if push:
                forces.push()
            _step2(m, d)
            _step1(m, d)
            if observe is not None:
                observe()
        self._steps += n
        self._jac_fresh = False
        if abs(d.time - t0 - n * self._dt) > self._half_dt or (t0 == 0.0 and self._warn_qacc.number != qacc_warnings):
            raise NudgebotError("simulation diverged (MuJoCo reset the state); reduce gains or forces")

    def quiet_room(self) -> int:
        """How many commands a compiled loop may send now (:meth:`quiet_batch`): 0 while a joint is near its
        limit, else the periods until the near-limit check and the posture term fall due (they run in
        :meth:`send_wrench_unchecked`)."""
        terms = self._terms
        return 0 if terms.near_joints or not self._connected else max(0, terms.check_due - self._steps)

    def quiet_batch(self) -> QuietArm:
        """The buffers and settings of the compiled periods (:mod:`nudgebot.robot.iiwa.batch`) for up to
        :meth:`quiet_room` periods; call :meth:`quiet_done` after them."""
        self._quiet_t0 = self._d.time
        forces = self._forces
        return QuietArm(self._batch_arm, self._batch_observer, self._observe is not None, forces.ext, forces.active,
                        forces.payload_n, forces.load_n, self._compensate, self._dt, self._quiet_inertia)

    def quiet_done(self, periods: int) -> None:
        """``periods`` compiled periods (each a read, a send and a step) ran since :meth:`quiet_batch`: the
        robot's clock and caches follow, the external wrench as they left it; raises as :meth:`step` does
        if MuJoCo reset a diverged state."""
        self._steps += periods
        self._jac_fresh = False
        self._forces.settle()
        if abs(self._d.time - self._quiet_t0 - periods * self._dt) > self._half_dt:
            raise NudgebotError("simulation diverged (MuJoCo reset the state); reduce gains or forces")

    # -- internals ----------------------------------------------------------

    def _observe_step(self) -> None:
        """One observer sample after a physics step: the motors' torque over the step, M and C q̇ + g of the
        new state (``qfrc_bias``; so Cᵀ q̇ − g = Ṁ q̇ − qfrc_bias, the observer's own identity)."""
        mujoco.mj_fullM(self._m, self._d, self._mass_full)
        dsl, qd = self._dsl, self._qvel
        known = None
        payload_n = self._forces.payload_n
        if payload_n:  # the payload's weight is an external torque the model knows: Jᵀ [0, 0, −m g]
            self._jac_fresh = False
            self._refresh_jacobian()
            known = self._jac[2] * -payload_n
        self._contact.update(self._mass_full[dsl, dsl], self._bias, self._zeros7, self._actuator_force, qd, self._dt,
                             known)

    def _joint_torques(self, w: np.ndarray, tau: np.ndarray) -> None:
        """τ = Jᵀ w + qfrc_bias + τ_null + τ_limit into ``tau`` (7,) N·m, before clipping, for the
        wrench w (6,) world (τ_limit also in the terms' ``tau_lim`` while near a limit)."""
        if not self._jac_fresh:
            self._refresh_jacobian()
        terms = self._terms
        if self._steps >= terms.check_due:
            terms.refresh(self._steps, self._qpos, self._qvel, self._jac, with_null_space=True)
        payload_n = self._forces.payload_n
        if payload_n:  # the payload's weight, carried
            self._w_carried[:] = w
            self._w_carried[2] += payload_n
            w = self._w_carried
        self._command_torques(w, self._jac, self._bias, self._tau_null, tau, self._tau_w_arm)  # Jᵀ w + bias + τ_null
        if self._compensate:  # what the joints' friction takes, given back; sticking, toward M⁻¹ (Jᵀ w + τ_null)
            if payload_n:  # the payload's carried weight meets the load on the hand: it accelerates nothing
                self._tau_w_arm -= self._jac[2] * payload_n
            mujoco.mj_solveM(self._m, self._d, self._qdd_w, self._tau_w)
            self._add_compensation(self._qvel, self._qdd_arm, self._friction_rows, BREAKAWAY_RAD_S2, tau)
        if terms.near_joints:
            np.subtract(tau, self._bias, out=self._command)  # Jᵀ w + τ_null: what the resistance acts on
            tau += terms.limit_torque(self._qpos, self._command)

    def _apply(self, tau: np.ndarray, wrench: np.ndarray | None, extra: np.ndarray) -> Applied:
        """Clip ``tau`` (7,) into ctrl and report what was applied.

        ``extra`` (7,) N·m is the part of ``tau`` that is neither Jᵀw nor
        qfrc_bias (null-space and limit terms), removed when the applied
        wrench has to be recovered from clipped torques.
        """
        ctrl = self._ctrl
        np.minimum(tau, self._tau_max, out=ctrl)
        np.maximum(ctrl, self._tau_min, out=ctrl)
        diff = self._diff
        np.subtract(tau, ctrl, out=diff)
        clipped = float(np.dot(diff, diff)) != 0.0
        if wrench is None or clipped:
            # Least squares: the EE wrench the applied torques exert beyond
            # compensation (τ_null lies in J's null space, so it drops out).
            rhs = ctrl - self._bias
            rhs -= extra
            wrench = np.linalg.lstsq(self._jac.T, rhs, rcond=None)[0]
        else:
            wrench = wrench.copy()
        return Applied(wrench, ctrl.copy(), clipped)

    def _refresh_jacobian(self) -> None:
        if not self._jac_fresh:
            _jac_site(self._m, self._d, self._jacp, self._jacr, self._site)
            self._jac_fresh = True

    def _require_connected(self) -> None:
        if not self._connected:
            raise NudgebotError("MujocoRobot is not connected: call connect() first")

    def _check_in_range(self, q: np.ndarray, name: str) -> None:
        bad = (q < self._lo) | (q > self._hi)
        if np.any(bad):
            raise NudgebotError(
                f"{name} outside the joint limits at joints {np.flatnonzero(bad) + 1}: "
                f"expected {np.round(self._lo, 4)} ≤ {name} ≤ {np.round(self._hi, 4)} rad"
            )

