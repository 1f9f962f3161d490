"""The friction band, its lag, the compensation and the fit (nudgebot.robot.friction, friction_fit)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nudgebot.errors import NudgebotError
from nudgebot.robot.friction import (
    FrictionBand,
    JointFriction,
    beyond_band,
    friction_band,
    friction_compensation,
)
from nudgebot.robot.friction_fit import fit_friction

FRICTION = JointFriction(coulomb_nm=(1.1, 0.8, 0.3), viscous_nms_rad=(0.2, 0.1, 0.05), margin_nm=(0.05,) * 3,
                         spread=0.2, sticking_rad_s=0.02)
speeds = st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3).map(np.array)


def true_friction(qd: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """A sliding joint's friction torque on the links, (n,) N·m, with F_c and F_v scaled per joint."""
    return -np.sign(qd) * scale * (np.array(FRICTION.coulomb_nm) + np.array(FRICTION.viscous_nms_rad) * np.abs(qd))


@given(speeds, st.lists(st.floats(0.8, 1.2), min_size=3, max_size=3).map(np.array))
def test_the_band_holds_every_sliding_friction_within_the_spread(qd, scale):
    lo, hi = friction_band(qd, FRICTION)
    tau = true_friction(qd, scale)
    sliding = np.abs(qd) > 0.0
    assert np.all(lo[sliding] <= tau[sliding] + 1e-12) and np.all(tau[sliding] <= hi[sliding] + 1e-12)


def test_at_rest_the_band_is_the_static_friction_both_ways():
    lo, hi = friction_band(np.zeros(3), FRICTION)
    expected = 1.2 * np.array(FRICTION.coulomb_nm) + 0.05
    np.testing.assert_allclose(hi, expected)
    np.testing.assert_allclose(lo, -expected)


@given(st.lists(st.floats(-5.0, 5.0), min_size=3, max_size=3).map(np.array))
def test_beyond_the_band_is_zero_inside_and_the_distance_outside(r):
    lo, hi = np.array([-1.0, -0.5, 0.0]), np.array([1.0, 0.5, 0.2])
    out = beyond_band(r, lo, hi)
    inside = (r >= lo) & (r <= hi)
    assert np.all(out[inside] == 0.0)
    np.testing.assert_allclose(np.abs(out[~inside]), np.minimum(np.abs(r - lo), np.abs(r - hi))[~inside])
    assert np.all(np.sign(out[~inside]) == np.sign(r[~inside] - lo[~inside]))


@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(-1.5, 1.5), min_size=40, max_size=40), st.floats(0.85, 1.15))
def test_a_lagged_friction_torque_stays_inside_the_lagged_band(speed_steps, scale):
    """The residual follows friction through the observer's lag; so does the band, and it keeps it."""
    gain, dt = 50.0, 1e-3
    band = FrictionBand(FRICTION, gain)
    residual = np.zeros(3)
    for value in speed_steps:
        qd = np.array([value, -value, 0.5 * value])
        for _ in range(25):  # hold each speed 25 ms
            band.update(qd, dt)
            residual += gain * dt * (true_friction(qd, np.full(3, scale)) - residual)
            assert np.all(band.external(residual) == 0.0)


def test_a_push_beyond_friction_shows_less_at_most_the_band():
    band = FrictionBand(FRICTION, 50.0)
    for _ in range(200):
        band.update(np.zeros(3), 1e-3)
    push = np.array([3.0, -2.0, 0.1])  # N·m at the joints
    out = band.external(push)
    lo, hi = band.bounds
    np.testing.assert_allclose(out, [3.0 - hi[0], -2.0 - lo[1], 0.0])


@given(speeds, st.lists(st.floats(-5.0, 5.0), min_size=3, max_size=3).map(np.array))
def test_compensation_never_exceeds_the_least_friction_and_follows_the_motion(qd, tau):
    comp = friction_compensation(qd, tau, FRICTION)
    least = (1.0 - FRICTION.spread) * np.array(FRICTION.coulomb_nm)  # the Coulomb part only: viscous stays
    assert np.all(np.abs(comp) <= least + 1e-12)
    fast = np.abs(qd) > 0.2  # tanh(10) ≈ 1: sliding
    assert np.all(np.sign(comp[fast]) == np.sign(qd[fast]))


def test_compensation_of_a_still_joint_points_where_the_controller_pushes_and_vanishes_with_it():
    still = np.zeros(3)
    comp = friction_compensation(still, np.array([1.0, -1.0, 0.0]), FRICTION)  # q̈ the command would give
    assert comp[0] > 0.0 and comp[1] < 0.0 and comp[2] == 0.0
    assert np.all(friction_compensation(still, np.zeros(3), FRICTION) == 0.0)


def test_a_prior_of_spread_one_compensates_nothing():
    prior = JointFriction((1.0,) * 3, (0.1,) * 3, (0.1,) * 3, spread=1.0)
    assert np.all(friction_compensation(np.array([0.5, -0.5, 0.0]), np.ones(3), prior) == 0.0)


@pytest.mark.parametrize("kwargs", [dict(coulomb_nm=(1.0, -0.1)), dict(viscous_nms_rad=(0.1,)),
                                    dict(margin_nm=(float("nan"), 0.1)), dict(spread=-0.1),
                                    dict(sticking_rad_s=0.0)])
def test_a_bad_friction_model_is_refused_by_name(kwargs):
    fields = dict(coulomb_nm=(1.0, 1.0), viscous_nms_rad=(0.1, 0.1), margin_nm=(0.1, 0.1)) | kwargs
    with pytest.raises(NudgebotError, match="JointFriction"):
        JointFriction(**fields)


def test_the_fit_recovers_coulomb_and_viscous_friction_from_a_noisy_free_motion():
    rng = np.random.default_rng(4)
    t = np.arange(0.0, 10.0, 1e-3)
    qd = np.stack([0.8 * np.sin(2 * np.pi * f * t) for f in (0.3, 0.4, 0.5)], axis=1)  # (k, 3) rad/s
    fc, fv = np.array([1.1, 0.7, 0.25]), np.array([0.2, 0.3, 0.05])
    residual = -fc * np.tanh(qd / 0.02) - fv * qd + 0.03 + rng.normal(0.0, 0.05, qd.shape)
    fit = fit_friction(qd, residual)
    np.testing.assert_allclose(fit.friction.coulomb_nm, fc, atol=0.02)
    np.testing.assert_allclose(fit.friction.viscous_nms_rad, fv, atol=0.02)
    np.testing.assert_allclose(fit.friction.margin_nm, 0.15, atol=0.02)  # 3 × the noise
    assert 0.05 <= fit.friction.spread < 0.2


def test_the_fit_needs_sliding_samples_of_every_joint():
    qd = np.zeros((1000, 2))
    qd[:, 0] = 0.5
    with pytest.raises(NudgebotError, match="joint 2 slid"):
        fit_friction(qd, np.zeros((1000, 2)))
    with pytest.raises(NudgebotError, match="one shape"):
        fit_friction(np.zeros((10, 2)), np.zeros((10, 3)))
