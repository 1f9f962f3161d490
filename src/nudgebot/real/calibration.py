"""Friction calibration of a real arm: the free motion ``nudgebot calibrate`` runs, and its file.

The arm moves each joint about where it stands, ``±amplitude_rad`` on sines of different frequencies
(joint-space PD on the arm's own gravity compensation, amplitudes ramped in and out over a second), so
every joint slides both ways at a range of speeds; nobody may touch it. The momentum observer's
residual over the motion is fitted by :func:`nudgebot.robot.friction_fit.fit_friction`.

The file (TOML) is what ``--calibration FILE`` reads::

    [friction]                      # per joint 1..7
    coulomb_nm = [...]              # F_c, N·m
    viscous_nms_rad = [...]         # F_v, N·m·s/rad
    margin_nm = [...]               # ε, N·m (3 × the fit's RMS)
    spread = 0.05                   # relative uncertainty of F_c
    sticking_rad_s = 0.02           # v_s, rad/s
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Callable

import numpy as np

from nudgebot._checks import check_keys
from nudgebot.errors import NudgebotError
from nudgebot.files import load_toml_file
from nudgebot.robot.friction import JointFriction
from nudgebot.robot.friction_fit import FrictionFit, fit_friction

__all__ = ["calibrate_friction", "franka_config", "load_calibration", "write_calibration"]

_KP_NM_RAD = np.array([60.0, 60.0, 60.0, 60.0, 20.0, 20.0, 10.0])  # joint-space stiffness of the excitation
_KD_NMS_RAD = np.array([6.0, 6.0, 6.0, 6.0, 1.5, 1.5, 0.8])
_FREQUENCIES_HZ = np.array([0.31, 0.37, 0.43, 0.29, 0.53, 0.47, 0.59])  # per joint, none a multiple of another
CALIBRATION_FILE = "a calibration file (TOML: a [friction] table, as nudgebot calibrate writes)"
_KEYS = {"coulomb_nm", "viscous_nms_rad", "margin_nm", "spread", "sticking_rad_s"}


def calibrate_friction(robot, duration_s: float = 12.0, amplitude_rad: float = 0.25,
                       joint_limits: tuple | None = None,
                       progress: Callable[[float], None] | None = None) -> FrictionFit:
    """Run the free motion on ``robot`` (connected; it reports ``joint_residual`` (7,) N·m) and fit its
    joints' friction. ``joint_limits`` (lower (7,), upper (7,)) rad: every joint must stay 0.1 rad inside
    them over the motion, else a NudgebotError before anything moves. ``progress(fraction)`` is called
    twice a second."""
    if not (isinstance(duration_s, (int, float)) and 4.0 <= duration_s <= 120.0):
        raise NudgebotError(f"calibrate: expected a duration of 4–120 s, got {duration_s!r}")
    if not (isinstance(amplitude_rad, (int, float)) and 0.05 <= amplitude_rad <= 0.5):
        raise NudgebotError(f"calibrate: expected an amplitude of 0.05–0.5 rad, got {amplitude_rad!r}")
    q0 = robot.read().q.copy()  # (7,) rad
    if joint_limits is not None:
        lower, upper = (np.asarray(v) for v in joint_limits)
        out = np.flatnonzero((q0 - amplitude_rad < lower + 0.1) | (q0 + amplitude_rad > upper - 0.1))
        if out.size:
            raise NudgebotError(f"calibrate: joint(s) {(out + 1).tolist()} at {np.round(q0[out], 3).tolist()} rad are "
                                f"within {amplitude_rad + 0.1:.2f} rad of a limit; move the arm away from its "
                                f"limits first")
    dt = robot.timestep_s
    steps = int(round(duration_s / dt))
    omega = 2.0 * math.pi * _FREQUENCIES_HZ
    speeds = np.zeros((steps, 7))
    residuals = np.zeros((steps, 7))
    report_every = int(round(0.5 / dt))
    for k in range(steps):
        state = robot.read_unchecked()
        t = k * dt
        # amplitudes ramp in over the first second and out over the last: no jump in the command
        ramp = min(1.0, t, duration_s - t)
        ramp_dot = 1.0 if t < 1.0 else (-1.0 if duration_s - t < 1.0 else 0.0)
        phase = omega * t
        q_d = q0 + ramp * amplitude_rad * np.sin(phase)
        qd_d = amplitude_rad * (ramp * omega * np.cos(phase) + ramp_dot * np.sin(phase))
        robot.send_torques(_KP_NM_RAD * (q_d - state.q) + _KD_NMS_RAD * (qd_d - state.qd))
        speeds[k] = state.qd
        residuals[k] = robot.joint_residual
        if progress is not None and k % report_every == 0:
            progress(k / steps)
    settled = int(round(1.0 / dt))  # the ramp-in second: the observer starting, the joints barely sliding
    return fit_friction(speeds[settled:], residuals[settled:], source="identified by nudgebot calibrate")


def write_calibration(path: str | Path, fit: FrictionFit, what: str) -> Path:
    """Write the fit as a calibration file (module doc) that :func:`load_calibration` reads back."""
    f = fit.friction

    def row(values) -> str:
        return "[" + ", ".join(f"{v:.4f}" for v in values) + "]"

    text = (f"# nudgebot calibrate: {what}\n"
            f"# sliding samples per joint: {list(fit.samples)}; fit RMS per joint (N·m): "
            f"{[round(v, 4) for v in fit.rms_nm]}\n"
            "[friction]\n"
            f"coulomb_nm = {row(f.coulomb_nm)}\n"
            f"viscous_nms_rad = {row(f.viscous_nms_rad)}\n"
            f"margin_nm = {row(f.margin_nm)}\n"
            f"spread = {f.spread}\n"
            f"sticking_rad_s = {f.sticking_rad_s}\n")
    path = Path(path)
    try:
        path.write_text(text)
    except OSError as error:
        raise NudgebotError(f"--out {path}: cannot write: {error.strerror}") from None
    return path


def _parse(data, name: str = "calibration") -> JointFriction:
    check_keys(data, {"friction"}, "calibration file")
    table = data.get("friction")
    if not isinstance(table, dict):
        raise NudgebotError("[friction]: expected a table with " + ", ".join(sorted(_KEYS)))
    check_keys(table, _KEYS, "[friction]")
    missing = sorted(_KEYS - set(table))
    if missing:
        raise NudgebotError(f"[friction]: missing field(s) {missing}")
    values = {}
    for key in ("coulomb_nm", "viscous_nms_rad", "margin_nm"):
        row = table[key]
        if not isinstance(row, list) or len(row) != 7:
            raise NudgebotError(f"friction.{key}: expected 7 numbers (joints 1..7), got {row!r}")
        values[key] = tuple(row)
    for key in ("spread", "sticking_rad_s"):
        values[key] = table[key]
    try:
        return JointFriction(**values, source=f"calibration {name}")
    except NudgebotError as error:
        raise NudgebotError(f"[friction]: {error}") from None


def load_calibration(path: str | Path) -> JointFriction:
    """The joint friction of a calibration file; a NudgebotError naming the file and field otherwise."""
    return load_toml_file(path, _parse, CALIBRATION_FILE)


def franka_config(calibration: str | Path | None):
    """The FR3's configuration with the friction of ``calibration`` (a file), or with the prior; and the
    notice to print once connected when the arm is not calibrated (else None)."""
    from nudgebot.robot.franka.config import FrankaConfig

    if calibration is not None:
        return FrankaConfig(friction=load_calibration(calibration)), None
    return FrankaConfig(), ("no --calibration: the FR3's joint friction is a prior, so the arm compensates none of "
                            "it and may stop short of its targets (nudgebot calibrate --robot franka:HOST --out FILE)")
