"""The simulated iiwa's part of a control period as compiled functions (numba, cached on disk), for a
caller that runs several periods in one compiled loop (:mod:`nudgebot.sim.quiet_batch`).

Each does what :class:`~nudgebot.robot.iiwa.arm.MujocoRobot` does in Python: :func:`read_period` its
``read_unchecked`` (``mj_jacSite``, the twist J q̇, the quaternion), :func:`send_period` its
``send_wrench_unchecked`` away from the joint limits (Jᵀ w + qfrc_bias + τ_null, the payload carried, the
friction compensation through ``mj_solveM``), :func:`step_period` one ``step`` (the external force at the
EE point, ``mj_step2``, ``mj_step1``, the momentum observer's sample through ``mj_fullM``). MuJoCo's
functions are called at their addresses (:mod:`nudgebot.robot.iiwa.mujoco_c`).

``arm`` (tuple, ``MujocoRobot.quiet_batch``): fns (6,) int64 the C functions (``mujoco_c.CFunctions``
order), mjModel*, mjData*, the EE site, whether the quaternion is the body's, then views of MjData and the
robot's buffers: q̇ (7,), qfrc_bias (7,), ctrl (7,), the EE position (3,), quaternion (4,), matrix (9,), the
last link's CoM (3,), its xfrc_applied (6,), J (8, nv) with its (6, 7) arm view, the twist (6,), τ_null
(7,), Jᵀ w (1, nv) with its (7,) view, M⁻¹ Jᵀ w likewise, the carried wrench (6,), friction rows (4, n),
the breakaway acceleration, M (nv, nv) with its (7, 7) arm view, the actuator force (7,), zeros (7,), the
known torque (7,), (M⁻¹ Jᵀ)ᵀ (6, nv). ``observer``: ``ContactEstimate.kernel_state()``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from nudgebot.control.kernel import task_inertia_into
from nudgebot.robot.friction_kernel import OK as CONTACT_OK
from nudgebot.robot.friction_kernel import add_friction_compensation, command_torques, contact_step
from nudgebot.robot.iiwa.mujoco_c import call_pp, call_ppp, call_ppppi


class QuietArm(NamedTuple):
    """What :meth:`MujocoRobot.quiet_batch` hands a compiled loop: ``arm`` and ``observer`` as
    :mod:`nudgebot.robot.iiwa.batch` takes them, whether to observe, the external wrench (6,) [N, N·m] world
    (live) and whether it is applied, the payload's and the hanging load's weight (N), whether friction is
    compensated, the period (s), a buffer for Λ."""

    arm: tuple
    observer: tuple
    observe: bool
    ext: np.ndarray
    ext_active: bool
    payload_n: float
    load_n: float
    compensate: bool
    dt: float
    inertia: np.ndarray  # (6, 6) Λ of the trailing period, out


_STEP1, _STEP2, _JAC_SITE, _FULL_M, _SOLVE_M, _MAT2QUAT = 0, 1, 2, 3, 4, 5


@njit(cache=True, error_model="numpy")
def read_period(arm):
    """J, the twist J q̇ and the quaternion of the current state into the arm's buffers."""
    (fns, model, data, site, quat_is_body, qvel, bias, ctrl, ee_pos, quat, ee_mat, com, xfrc, jac_full, jac, twist,
     tau_null, tau_w, tau_w_arm, qdd_w, qdd_arm, w_carried, friction_rows, breakaway, mass_full, mass_arm,
     actuator_force, zeros, known, minv_jt) = arm
    call_ppppi(fns[_JAC_SITE], model, data, jac_full[:3].ctypes.data, jac_full[3:6].ctypes.data, site)
    for r in range(6):
        acc = 0.0
        for j in range(qvel.shape[0]):
            acc += jac[r, j] * qvel[j]
        twist[r] = acc
    if not quat_is_body:
        call_pp(fns[_MAT2QUAT], quat.ctypes.data, ee_mat.ctypes.data)


@njit(cache=True, error_model="numpy")
def send_period(arm, wrench, payload_n, compensate):
    """τ = Jᵀ w + qfrc_bias + τ_null (+ the friction compensation) into ctrl for ``wrench`` (6,) world, J
    of the last :func:`read_period`; no joint near its limit."""
    (fns, model, data, site, quat_is_body, qvel, bias, ctrl, ee_pos, quat, ee_mat, com, xfrc, jac_full, jac, twist,
     tau_null, tau_w, tau_w_arm, qdd_w, qdd_arm, w_carried, friction_rows, breakaway, mass_full, mass_arm,
     actuator_force, zeros, known, minv_jt) = arm
    for i in range(6):
        w_carried[i] = wrench[i]
    w_carried[2] += payload_n
    command_torques(w_carried, jac, bias, tau_null, ctrl, tau_w_arm)
    if compensate:
        if payload_n != 0.0:  # the payload's carried weight meets the load on the hand: it accelerates nothing
            for j in range(tau_w_arm.shape[0]):
                tau_w_arm[j] -= jac[2, j] * payload_n
        call_ppppi(fns[_SOLVE_M], model, data, qdd_w.ctypes.data, tau_w.ctypes.data, 1)
        add_friction_compensation(qvel, qdd_arm, friction_rows, breakaway, ctrl)


@njit(cache=True, error_model="numpy")
def step_period(arm, observer, observe, ext, ext_active, load_n, payload_n, dt):
    """One physics step holding ctrl, the external wrench ``ext`` (6,) [N, N·m] at the EE point (applied when
    ``ext_active`` or a load hangs), then the observer's sample if ``observe``; returns the observer's status."""
    (fns, model, data, site, quat_is_body, qvel, bias, ctrl, ee_pos, quat, ee_mat, com, xfrc, jac_full, jac, twist,
     tau_null, tau_w, tau_w_arm, qdd_w, qdd_arm, w_carried, friction_rows, breakaway, mass_full, mass_arm,
     actuator_force, zeros, known, minv_jt) = arm
    if ext_active or load_n != 0.0:
        fx, fy, fz, tx, ty, tz = ext[0], ext[1], ext[2] - load_n, ext[3], ext[4], ext[5]
        rx, ry, rz = ee_pos[0] - com[0], ee_pos[1] - com[1], ee_pos[2] - com[2]
        xfrc[0], xfrc[1], xfrc[2] = fx, fy, fz
        xfrc[3], xfrc[4], xfrc[5] = tx + ry * fz - rz * fy, ty + rz * fx - rx * fz, tz + rx * fy - ry * fx
    call_pp(fns[_STEP2], model, data)
    call_pp(fns[_STEP1], model, data)
    if not observe:
        return CONTACT_OK
    call_ppp(fns[_FULL_M], model, data, mass_full.ctypes.data)
    has_known = payload_n != 0.0
    if has_known:  # the payload's weight, a torque the model knows: Jᵀ [0, 0, −m g] at the new state
        call_ppppi(fns[_JAC_SITE], model, data, jac_full[:3].ctypes.data, jac_full[3:6].ctypes.data, site)
        for j in range(known.shape[0]):
            known[j] = jac[2, j] * -payload_n
    gain, friction, p_hat, residual, mass_prev, band, flags, raw, external = observer
    return contact_step(mass_arm, bias, zeros, actuator_force, qvel, dt, gain, known if has_known else zeros,
                        has_known, friction, p_hat, residual, mass_prev, band, flags, raw, external)


@njit(cache=True, error_model="numpy")
def inertia_period(arm, regularisation, out):
    """Λ (6, 6) world into ``out`` as ``MujocoRobot.task_inertia`` computes it, J of the last
    :func:`read_period`; returns the status of :func:`~nudgebot.control.kernel.task_inertia_into`."""
    fns, model, data, jac_full, minv_jt = arm[0], arm[1], arm[2], arm[13], arm[29]
    jac = jac_full[:6]
    call_ppppi(fns[_SOLVE_M], model, data, minv_jt.ctypes.data, jac.ctypes.data, 6)
    return task_inertia_into(jac, minv_jt, regularisation, out)
