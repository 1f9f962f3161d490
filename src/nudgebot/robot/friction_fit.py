"""Identifying joint friction from a free motion: the fit behind ``nudgebot calibrate``.

With nobody touching the arm, a momentum observer's residual ``r`` (7,) N·m is what the model leaves
out — above all friction, ``τ_f = −F_c tanh(q̇ / v_s) − F_v q̇``. Per joint, the samples where it slides
(``|q̇| ≥ min_speed``) are fitted by least squares::

    r ≈ −F_c tanh(q̇ / v_s) − F_v q̇ + b

(``b``: what stays constant, e.g. a gravity-model error, fitted so it does not bias ``F_c``), with
``F_c, F_v ≥ 0`` (a negative fit is clipped and refitted without that term). The margin is three times
the RMS of what the fit leaves, the spread the fit's relative uncertainty of ``F_c`` (three standard
errors), at least ``min_spread``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from nudgebot.errors import NudgebotError
from nudgebot.robot.friction import JointFriction

__all__ = ["FrictionFit", "fit_friction"]


class FrictionFit(NamedTuple):
    friction: JointFriction
    samples: tuple[int, ...]  # per joint, the sliding samples fitted
    rms_nm: tuple[float, ...]  # per joint, RMS of what the fit leaves, N·m


def _fit_joint(qd: np.ndarray, r: np.ndarray, sticking: float) -> tuple[float, float, float, float]:
    """(F_c, F_v, rms, standard error of F_c) for one joint's sliding samples."""
    columns = [-np.tanh(qd / sticking), -qd, np.ones_like(qd)]
    keep = [0, 1, 2]
    for _ in range(2):
        design = np.stack([columns[k] for k in keep], axis=1)
        coef, *_ = np.linalg.lstsq(design, r, rcond=None)
        negative = [k for k, c in zip(keep, coef) if k < 2 and c < 0.0]
        if not negative:
            break
        keep = [k for k in keep if k not in negative]
    values = dict(zip(keep, coef))
    left = r - design @ coef
    rms = float(np.sqrt(np.mean(left ** 2)))
    dof = max(1, len(r) - len(keep))
    sigma2 = float(left @ left) / dof
    se_fc = 0.0
    if 0 in keep:
        cov = sigma2 * np.linalg.pinv(design.T @ design)
        se_fc = float(np.sqrt(max(cov[keep.index(0), keep.index(0)], 0.0)))
    return max(values.get(0, 0.0), 0.0), max(values.get(1, 0.0), 0.0), rms, se_fc


def fit_friction(qd: np.ndarray, residual: np.ndarray, sticking_rad_s: float = 0.02, min_speed_rad_s: float = 0.05,
                 min_samples: int = 200, min_spread: float = 0.05, source: str = "identified") -> FrictionFit:
    """The friction model of joint speeds ``qd`` (k, n) rad/s and observer residuals ``residual`` (k, n)
    N·m of a free motion (module doc); a NudgebotError if a joint slid in fewer than ``min_samples``."""
    qd, residual = np.asarray(qd, dtype=float), np.asarray(residual, dtype=float)
    if qd.ndim != 2 or qd.shape != residual.shape:
        raise NudgebotError(f"fit_friction: expected joint speeds and residuals of one shape (k, n), got "
                            f"{qd.shape} and {residual.shape}")
    if not (np.all(np.isfinite(qd)) and np.all(np.isfinite(residual))):
        raise NudgebotError("fit_friction: expected finite joint speeds and residuals")
    coulomb, viscous, margin, rms_all, counts, spread = [], [], [], [], [], min_spread
    for j in range(qd.shape[1]):
        sliding = np.abs(qd[:, j]) >= min_speed_rad_s
        n = int(sliding.sum())
        if n < min_samples:
            raise NudgebotError(f"fit_friction: joint {j + 1} slid (|q̇| ≥ {min_speed_rad_s} rad/s) in {n} samples; "
                                f"expected at least {min_samples}: a longer or larger motion")
        fc, fv, rms, se_fc = _fit_joint(qd[sliding, j], residual[sliding, j], sticking_rad_s)
        coulomb.append(round(float(fc), 4))
        viscous.append(round(float(fv), 4))
        margin.append(round(3.0 * rms, 4))
        rms_all.append(rms)
        counts.append(n)
        if fc > 0.0:
            spread = max(spread, 3.0 * se_fc / fc)
    friction = JointFriction(tuple(coulomb), tuple(viscous), tuple(margin), round(min(spread, 1.0), 4),
                             sticking_rad_s, source)
    return FrictionFit(friction, tuple(counts), tuple(rms_all))
