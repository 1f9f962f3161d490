"""Control periods of the simulated iiwa between the loop's slower work, as one compiled call (numba,
cached on disk).

Each period does what the session's tick, its controller, the harness and
:class:`~nudgebot.robot.iiwa.arm.MujocoRobot` do one Python call at a time: the arm's read
(:func:`nudgebot.robot.iiwa.batch.read_period`), the start ramp, the control law
(:func:`nudgebot.control.kernel.control_step`), the person's push if one is on
(:func:`nudgebot.sim.push_kernel.push_force`), the command's torques
(:func:`~nudgebot.robot.iiwa.batch.send_period`) and the physics step with the observer's sample
(:func:`~nudgebot.robot.iiwa.batch.step_period`). What the slower rates do (the belief, the supervision,
the hand, the trace), the start and end of a push and the periods near a joint limit stay in Python: the
caller sizes the run (:meth:`nudgebot.sim.harness.SimHarness.quiet_periods`).

``control`` (tuple): ``CompliantController.kernel_args``: ds (13,), ramp_until s, ramp_from, start_ramp_s s,
held, gain_scale, Λ (6, 6), feedforward, impedance (8,), limits (6,), monitor (8,), errors (2, W), out (17,).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from nudgebot.control.feedforward import INERTIA_REGULARISATION
from nudgebot.control.kernel import OK as CONTROL_OK
from nudgebot.control.kernel import OUT_DESIRED, control_step
from nudgebot.errors import NudgebotError
from nudgebot.robot.friction_kernel import OK as CONTACT_OK
from nudgebot.robot.iiwa.batch import QuietArm, inertia_period, read_period, send_period, step_period
from nudgebot.sim.push_kernel import push_ends, push_force

__all__ = ["OK", "PUSH_ENDS", "TRAILED", "TRAILED_INERTIA", "run_periods"]

OK, BAD_TWIST, BAD_OBSERVER_PERIOD, PUSH_ENDS, TRAILED, TRAILED_INERTIA = 0, 1, 2, 3, 4, 5


@njit(cache=True, error_model="numpy")
def _periods(first_step, step0, n, trailing, trailing_send, trailing_inertia, dt, control, arm, observer, observe, ext,
             ext_active, payload_n, load_n, compensate, pushing, push_params, push_state, wrench, applied, inertia_out):
    """The step of the period before ``step0`` if ``first_step``, ``n`` periods from the session's period
    ``step0``, then the command of the next one (read to send, no step; the send too if ``trailing_send``)
    if ``trailing``, and Λ of its state into ``inertia_out`` if ``trailing_inertia``; returns (status, periods
    done, applied); status TRAILED once that command is made (TRAILED_INERTIA with Λ)."""
    (ds, ramp_until, ramp_from, start_ramp_s, held, gain_scale, inertia, feedforward, impedance, limits,
     monitor, errors, out) = control
    ee_pos, quat, twist = arm[8], arm[9], arm[15]
    ramp_rate = (1.0 - ramp_from) / start_ramp_s
    desired = out[OUT_DESIRED:OUT_DESIRED + 6]
    if first_step and step_period(arm, observer, observe, ext, ext_active, load_n, payload_n, dt) != CONTACT_OK:
        return BAD_OBSERVER_PERIOD, 0, applied
    for k in range(n + 1 if trailing else n):
        t = (step0 + k) * dt
        if pushing and push_ends(t, push_params, push_state):
            return PUSH_ENDS, k, applied
        read_period(arm)
        if t >= ramp_until:
            ramp = 1.0
        else:
            rest = 1.0 - (ramp_until - t) / start_ramp_s
            ramp = ramp_from + (1.0 - ramp_from) * (rest if rest > 0.0 else 0.0)
        if control_step(ee_pos, quat, twist, ds, ramp, ramp_rate, held, gain_scale, inertia, feedforward,
                        impedance, limits, monitor, errors, out) != CONTROL_OK:
            return BAD_TWIST, k, applied
        nonzero = False
        if pushing:
            push_force(t, dt, ee_pos, quat, twist, desired, push_params, push_state, wrench)
            for i in range(6):
                nonzero = nonzero or wrench[i] != 0.0
        if applied or nonzero:  # the harness's rule: nobody pushing and nothing applied, no call
            for i in range(6):
                ext[i] = wrench[i] if pushing else 0.0
            ext_active = nonzero
            if not ext_active:
                for i in range(6):
                    arm[12][i] = 0.0  # xfrc_applied
            applied = ext_active
        if k == n:
            if trailing_send:
                send_period(arm, out, payload_n, compensate)
            if trailing_inertia and inertia_period(arm, INERTIA_REGULARISATION, inertia_out) == CONTROL_OK:
                return TRAILED_INERTIA, n, applied
            return TRAILED, n, applied
        send_period(arm, out, payload_n, compensate)
        if step_period(arm, observer, observe, ext, ext_active, load_n, payload_n, dt) != CONTACT_OK:
            return BAD_OBSERVER_PERIOD, k + 1, applied
    return OK, n, applied


def run_periods(first_step: bool, step0: int, n: int, trailing: bool, trailing_send: bool, trailing_inertia: bool,
                control: tuple, arm: QuietArm,
                push: tuple[np.ndarray, np.ndarray] | None, applied: bool, wrench: np.ndarray) -> tuple[int, int, bool]:
    """The pending step if ``first_step``, up to ``n`` periods from ``step0``, and the next one's command if
    ``trailing`` (sent if ``trailing_send``, with Λ into ``arm.inertia`` if ``trailing_inertia``; module doc); ``push``: the push on, (params, state) of :mod:`nudgebot.sim.push_kernel`, or
    None; ``applied``: the physics holds a wrench from an earlier period; ``wrench`` (6,): the person's
    wrench of the last period run, out. Returns (OK, PUSH_ENDS or TRAILED, periods done, whether a wrench is
    applied now); raises for a non-finite twist or a bad observer period, as the Python periods do."""
    pushing = push is not None
    params, state = push if pushing else (_NO_PARAMS, _NO_STATE)
    status, done, applied = _periods(bool(first_step), step0, n, bool(trailing), bool(trailing_send),
                                     bool(trailing_inertia), arm.dt, control, arm.arm, arm.observer, arm.observe,
                                     arm.ext, arm.ext_active, arm.payload_n, arm.load_n, arm.compensate, pushing,
                                     params, state, wrench, bool(applied), arm.inertia)
    if status == BAD_TWIST:
        raise NudgebotError("CompliantController.command: expected finite twists (6,)")
    if status == BAD_OBSERVER_PERIOD:
        raise NudgebotError(f"MomentumObserver.update: expected 0 < K_O·dt < 1, got dt = {arm.dt!r} s")
    return status, done, applied


_NO_PARAMS, _NO_STATE = np.zeros(31), np.zeros(4)
