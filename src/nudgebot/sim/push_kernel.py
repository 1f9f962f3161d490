"""The simulated person's push at the control rate, compiled (numba, cached on disk): one period of
:meth:`nudgebot.sim.human.SimulatedHuman.force` while a push is on, for the compiled periods of
:mod:`nudgebot.sim.quiet_batch`. The Python method is the reference it is tested against.

Only the periods in the middle of a push run here: its start (a new record), its end (the bump's time is up,
or the released force has faded out) and a push again stay in Python; :func:`push_ends` tells the end before
a period starts, so a period is either run here whole or not at all.

``params`` (:data:`PARAMS_SIZE`,): the push (``P_*``) and the person's settings; ``state`` (4,): the time
the robot was first seen heading right (NaN: not), the release's time (NaN: not released), the record's
peak force N and impulse N·s.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from nudgebot.control.kernel import bounded3, rotation_vector

(P_BUMP, P_FORCE_N, P_RAMP_S, P_DURATION_S, P_T_START, P_DIR, P_TARGET, P_TURN, P_TARGET_Q, P_GUIDE_SPEED,
 P_APPROACH_RATE, P_GUIDE_GAIN, P_HOLD_GAIN, P_ARRIVED, P_SATISFIED_FORCE, P_SATISFIED_SPEED, P_SATISFIED_HOLD,
 P_COS_SATISFIED, P_AGREE, P_RELEASE_S, P_GUIDE_SPEED_ROT, P_GUIDE_GAIN_ROT, P_MAX_TORQUE, P_TURN_DONE) = (
    0, 1, 2, 3, 4, 5, 8, 11, 12, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30)
PARAMS_SIZE = 31
S_SATISFIED_SINCE, S_RELEASED_AT, S_PEAK_N, S_IMPULSE_NS = 0, 1, 2, 3


def pack(rule, config, cos_satisfied: float, turn_done_rad: float, record, direction, target_xyz, target_wxyz,
         satisfied_since: float | None, released_at: float | None) -> tuple[np.ndarray, np.ndarray]:
    """``params`` and ``state`` of a push on: its ``rule`` (a PushRule), the person's ``config`` (HumanConfig)
    with the cosine of its satisfied angle and the turn it counts as done (rad), the push's ``record``
    (PushRecord), a bump's ``direction`` (3,), the aim (3 floats, and 4 or None), the times it was first
    satisfied and released (s, or None)."""
    params = np.zeros(PARAMS_SIZE)
    params[P_BUMP] = rule.duration_s is not None
    params[P_FORCE_N], params[P_RAMP_S] = rule.force_n, rule.ramp_s
    params[P_DURATION_S] = 0.0 if rule.duration_s is None else rule.duration_s
    params[P_T_START] = record.t_start
    params[P_DIR:P_DIR + 3] = direction
    params[P_TARGET:P_TARGET + 3] = target_xyz
    if target_wxyz is not None:
        params[P_TURN] = 1.0
        params[P_TARGET_Q:P_TARGET_Q + 4] = target_wxyz
    c = config
    params[P_GUIDE_SPEED:] = (c.guide_speed_m_s, c.approach_rate_per_s, c.guide_gain_n_s_m, c.hold_gain_n_s_m,
                              c.arrived_m, c.satisfied_force_n, c.satisfied_speed_m_s, c.satisfied_hold_s, cos_satisfied,
                              c.agree_m, c.release_s, c.guide_speed_rad_s, c.guide_gain_nm_s_rad, c.max_torque_nm,
                              turn_done_rad)
    state = np.array([math.nan if satisfied_since is None else satisfied_since,
                      math.nan if released_at is None else released_at, record.peak_force_n, record.impulse_ns])
    return params, state


def unpack_state(state: np.ndarray) -> tuple[float | None, float | None, float, float]:
    """(first satisfied s or None, released s or None, peak force N, impulse N·s) from ``state`` (4,)."""
    since, released, peak, impulse = state.tolist()
    return None if since != since else since, None if released != released else released, peak, impulse


@njit(cache=True, error_model="numpy", inline="always")
def _norm3(x, y, z):
    return math.sqrt(x * x + y * y + z * z)


@njit(cache=True, error_model="numpy", inline="always")
def _aligned(cx, cy, cz, wx, wy, wz, wanted_size, done, min_speed, cos_limit):
    speed = _norm3(cx, cy, cz)
    along = cx * wx + cy * wy + cz * wz
    return wanted_size < done or (speed > min_speed and along >= cos_limit * speed * wanted_size)


@njit(cache=True, error_model="numpy")
def push_ends(t, params, state):
    """The push ends (or may: its first instant) in the period at ``t`` s: that period must run in Python."""
    elapsed = t - params[P_T_START]
    if params[P_BUMP] != 0.0:
        return elapsed >= params[P_DURATION_S]
    fade = min(1.0, elapsed / params[P_RAMP_S])
    if fade <= 0.0:  # a release at the very start would end it at once
        return True
    released = state[S_RELEASED_AT]
    return released == released and fade * (1.0 - (t - released) / params[P_RELEASE_S]) <= 0.0


@njit(cache=True, error_model="numpy")
def push_force(t, dt, position, quat, twist, heading, params, state, out):
    """The person's wrench (6,) [N, N·m] world into ``out`` for the period at ``t`` s (``push_ends`` false):
    the EE's position (3,), quaternion (4,) wxyz and twist (6,), the robot's commanded twist ``heading`` (6,);
    ``state`` updated."""
    elapsed = t - params[P_T_START]
    px, py, pz = position[0], position[1], position[2]
    vx, vy, vz, wx, wy, wz = twist[0], twist[1], twist[2], twist[3], twist[4], twist[5]
    tox, toy, toz = params[P_TARGET] - px, params[P_TARGET + 1] - py, params[P_TARGET + 2] - pz
    distance = _norm3(tox, toy, toz)
    mx, my, mz = 0.0, 0.0, 0.0
    if params[P_BUMP] != 0.0:
        ramp = min(params[P_RAMP_S], params[P_DURATION_S] / 3.0)
        scale = min(1.0, elapsed / ramp)
        force_n = params[P_FORCE_N]
        fx = params[P_DIR] * force_n * scale
        fy = params[P_DIR + 1] * force_n * scale
        fz = params[P_DIR + 2] * force_n * scale
    else:
        fade = min(1.0, elapsed / params[P_RAMP_S])
        turn = params[P_TURN] != 0.0
        rx = ry = rz = 0.0
        if turn:  # geometry.orientation_error_floats(target, ee quat): the rotation vector from the EE to the aim
            rx, ry, rz = rotation_vector(params[P_TARGET_Q], params[P_TARGET_Q + 1], params[P_TARGET_Q + 2],
                                         params[P_TARGET_Q + 3], quat[0], quat[1], quat[2], quat[3])
        inv = max(distance, 1e-9)
        speed = min(params[P_GUIDE_SPEED], params[P_APPROACH_RATE] * distance)
        wanted_x, wanted_y, wanted_z = tox / inv * speed, toy / inv * speed, toz / inv * speed
        arrived = params[P_ARRIVED]
        far, near = params[P_GUIDE_GAIN], params[P_HOLD_GAIN]
        gain = far if distance >= arrived else near + (far - near) * distance / arrived
        nx, ny, nz = gain * (wanted_x - vx), gain * (wanted_y - vy), gain * (wanted_z - vz)
        effortless = _norm3(nx, ny, nz) < params[P_SATISFIED_FORCE]
        released = state[S_RELEASED_AT]
        if released != released:  # not yet: satisfied? (SimulatedHuman._satisfied)
            rate, cos_limit, min_speed = params[P_APPROACH_RATE], params[P_COS_SATISFIED], params[P_SATISFIED_SPEED]
            if distance < arrived:
                ok = _norm3(heading[0] / rate - tox, heading[1] / rate - toy,
                            heading[2] / rate - toz) <= params[P_AGREE]
            else:
                ok = effortless and _aligned(heading[0], heading[1], heading[2], tox, toy, toz, distance, 0.0,
                                             min_speed, cos_limit)
            if turn:
                ok = ok and _aligned(heading[3], heading[4], heading[5], rx, ry, rz, _norm3(rx, ry, rz),
                                     params[P_TURN_DONE], min_speed, cos_limit)
            if ok:
                if state[S_SATISFIED_SINCE] != state[S_SATISFIED_SINCE]:
                    state[S_SATISFIED_SINCE] = t
                if t - state[S_SATISFIED_SINCE] >= params[P_SATISFIED_HOLD]:
                    state[S_RELEASED_AT] = released = t
            else:
                state[S_SATISFIED_SINCE] = np.nan
        if released == released:
            fade *= 1.0 - (t - released) / params[P_RELEASE_S]
        fx, fy, fz = bounded3(nx, ny, nz, params[P_FORCE_N] * fade)
        if turn:
            angle = _norm3(rx, ry, rz)
            inv, rate = max(angle, 1e-9), min(params[P_GUIDE_SPEED_ROT], 2.0 * angle)
            g = params[P_GUIDE_GAIN_ROT]
            mx, my, mz = bounded3(g * (rx / inv * rate - wx), g * (ry / inv * rate - wy), g * (rz / inv * rate - wz),
                                  params[P_MAX_TORQUE] * fade)
    magnitude = _norm3(fx, fy, fz)
    state[S_PEAK_N] = max(state[S_PEAK_N], magnitude)
    state[S_IMPULSE_NS] += magnitude * dt
    out[0], out[1], out[2], out[3], out[4], out[5] = fx, fy, fz, mx, my, mz
