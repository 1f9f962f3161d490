"""The simulated iiwa's joint torques for a commanded wrench, what a clipped command applied, and the
task-space inertia Λ at its hand that the feed-forward uses.

τ = Jᵀ w + qfrc_bias + τ_null + τ_limit (:class:`~nudgebot.robot.iiwa.joint_terms.JointTerms`), the
payload's weight carried, plus the friction compensation (:func:`nudgebot.robot.friction.friction_compensation`,
compiled in :mod:`nudgebot.robot.friction_kernel`): the joints have Coulomb friction (``frictionloss``) and
viscous damping in the MJCF, as a real arm's do; the command adds back what the friction model is sure of,
as a real arm's identified model would. Clipped to the torque limits, the wrench applied is recovered by
least squares.
"""

from __future__ import annotations

import mujoco
import numpy as np

from nudgebot.control import kernel as control_kernel
from nudgebot.control.feedforward import INERTIA_REGULARISATION, regularised_inertia
from nudgebot.robot import friction_kernel
from nudgebot.robot.base import Applied
from nudgebot.robot.friction import BREAKAWAY_RAD_S2, JointFriction
from nudgebot.robot.iiwa.hand_forces import HandForces
from nudgebot.robot.iiwa.joint_terms import JointTerms

__all__ = ["JointTorques", "task_inertia"]


class JointTorques:
    """The torque law of the arm in ``m``, ``d`` (its dofs ``dsl``): ``jac`` (6, 7) world, ``bias``
    (7,) qfrc_bias, ``qpos``, ``qvel`` (7,), ``tau_null`` (7,): views the robot keeps current; ``terms``
    its posture and limit terms, ``forces`` what acts at its hand, ``friction`` its joints' model,
    ``tau_max`` (7,) N·m the torque limits. The buffers are public for the compiled periods
    (:mod:`nudgebot.robot.iiwa.batch`)."""

    def __init__(self, m: mujoco.MjModel, d: mujoco.MjData, dsl: slice, jac: np.ndarray, bias: np.ndarray,
                 qpos: np.ndarray, qvel: np.ndarray, tau_null: np.ndarray, terms: JointTerms, forces: HandForces,
                 friction: JointFriction, tau_max: np.ndarray) -> None:
        self._m, self._d = m, d
        self._jac, self._bias, self._qpos, self._qvel, self._tau_null = jac, bias, qpos, qvel, tau_null
        self._terms, self._forces = terms, forces
        self._tau_max, self._tau_min = tau_max, -tau_max
        self.tau_w = np.zeros((1, m.nv))  # (1, nv) N·m, Jᵀ w of the command
        self.qdd_w = np.zeros((1, m.nv))  # (1, nv) rad/s², M⁻¹ Jᵀ w
        self.tau_w_arm, self.qdd_arm = self.tau_w[0, dsl], self.qdd_w[0, dsl]  # (7,) views
        self.w_carried = np.zeros(6)  # (6,) the command's wrench with the payload's weight carried
        self._command = np.zeros(7)  # (7,) N·m, Jᵀ w + τ_null while near a limit
        self._diff = np.zeros(7)  # (7,) N·m, commanded − applied
        self.compensate = max(friction.coulomb_nm) > 0.0 or max(friction.viscous_nms_rad) > 0.0
        self.friction_rows = friction_kernel.friction_rows(friction)
        self._add_compensation = friction_kernel.add_friction_compensation
        self._command_torques = friction_kernel.command_torques

    def joint_torques(self, w: np.ndarray, tau: np.ndarray) -> None:
        """τ = Jᵀ w + qfrc_bias + τ_null + τ_limit into ``tau`` (7,) N·m, before clipping, for the
        wrench w (6,) world (τ_limit also in the terms' ``tau_lim`` while near a limit); J and the terms
        current."""
        terms, jac = self._terms, self._jac
        payload_n = self._forces.payload_n
        if payload_n:  # the payload's weight, carried
            self.w_carried[:] = w
            self.w_carried[2] += payload_n
            w = self.w_carried
        self._command_torques(w, jac, self._bias, self._tau_null, tau, self.tau_w_arm)  # Jᵀ w + bias + τ_null
        if self.compensate:  # what the joints' friction takes, given back; sticking, toward M⁻¹ (Jᵀ w + τ_null)
            if payload_n:  # the payload's carried weight meets the load on the hand: it accelerates nothing
                self.tau_w_arm -= jac[2] * payload_n
            mujoco.mj_solveM(self._m, self._d, self.qdd_w, self.tau_w)
            self._add_compensation(self._qvel, self.qdd_arm, self.friction_rows, BREAKAWAY_RAD_S2, tau)
        if terms.near_joints:
            np.subtract(tau, self._bias, out=self._command)  # Jᵀ w + τ_null: what the resistance acts on
            tau += terms.limit_torque(self._qpos, self._command)

    def apply(self, tau: np.ndarray, ctrl: np.ndarray, wrench: np.ndarray | None, extra: np.ndarray) -> Applied:
        """Clip ``tau`` (7,) into ``ctrl`` and report what was applied.

        ``extra`` (7,) N·m is the part of ``tau`` that is neither Jᵀw nor
        qfrc_bias (null-space and limit terms), removed when the applied
        wrench has to be recovered from clipped torques.
        """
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


def task_inertia(m: mujoco.MjModel, d: mujoco.MjData, jac: np.ndarray, minv_jt: np.ndarray) -> np.ndarray:
    """Λ (6, 6) world [lin; ang] at the EE site: (J M⁻¹ Jᵀ + ε I)⁻¹ (nudgebot.control.feedforward; compiled:
    nudgebot.control.kernel.task_inertia_into) for ``jac`` (6, nv) world of the current state, from MuJoCo's
    factorised mass matrix (``mj_solveM``: no inverse of M formed); ``minv_jt`` (6, nv): a buffer, out."""
    mujoco.mj_solveM(m, d, minv_jt, jac)  # rows: (M⁻¹ Jᵀ)ᵀ
    inertia = np.empty((6, 6))
    if control_kernel.task_inertia_into(jac, minv_jt, INERTIA_REGULARISATION, inertia) != control_kernel.OK:
        return regularised_inertia(jac @ minv_jt.T)  # raises, naming what is wrong
    return inertia
