"""The feed-forward of the DS's acceleration: its math, and the wrench it adds to the law."""

import numpy as np
import pytest

from nudgebot.control.confidence import Confidence
from nudgebot.control.feedforward import (
    INERTIA_REGULARISATION,
    desired_acceleration,
    feedforward_wrench,
    regularised_inertia,
)
from nudgebot.control.impedance import ImpedanceConfig, impedance_wrench
from nudgebot.errors import NudgebotError


def test_desired_acceleration_is_the_time_derivative_of_the_ramped_ds_along_the_motion():
    # ẋ_d(t) = s(t) A (x(t) − x*): compare with a finite difference along a straight motion
    gains = np.array([-0.5] * 3 + [-0.75] * 3)
    x_star, x0, velocity = np.zeros(6), np.array([0.3, -0.1, 0.2, 0.1, 0.0, -0.2]), np.array([0.05, 0.1, -0.02,
                                                                                           0.1, 0.0, 0.3])
    ramp_rate = 1.0 / 0.6

    def desired(t):
        return min(1.0, 0.3 + ramp_rate * t) * gains * (x0 + velocity * t - x_star)

    h = 1e-6
    numeric = (desired(h) - desired(-h)) / (2 * h)
    analytic = desired_acceleration(velocity.tolist(), (gains * (x0 - x_star)).tolist(), gains.tolist(), 0.3,
                                    ramp_rate)
    np.testing.assert_allclose(analytic, numeric, rtol=1e-6, atol=1e-9)


def test_feedforward_is_c_times_inertia_times_acceleration_per_block():
    rng = np.random.default_rng(0)
    root = rng.normal(size=(6, 6))
    inertia = root @ root.T + np.eye(6)
    accel = rng.normal(size=6)
    wrench = np.array(feedforward_wrench(inertia, accel.tolist(), 0.5, 0.25))
    expected = inertia @ accel
    np.testing.assert_allclose(wrench[:3], 0.5 * expected[:3])
    np.testing.assert_allclose(wrench[3:], 0.25 * expected[3:])


def test_regularised_inertia_inverts_and_bounds_a_singular_direction():
    inverse = np.diag([0.2, 0.2, 0.0, 10.0, 10.0, 10.0])  # one direction of infinite mass
    inertia = regularised_inertia(inverse)
    np.testing.assert_allclose(inertia @ (inverse + INERTIA_REGULARISATION * np.eye(6)), np.eye(6), atol=1e-12)
    assert inertia[2, 2] == pytest.approx(1.0 / INERTIA_REGULARISATION)
    with pytest.raises(NudgebotError):
        regularised_inertia(np.full((6, 6), np.nan))


def test_the_law_adds_the_feedforward_before_saturation():
    config = ImpedanceConfig()
    twist, desired = np.array([0.1, 0.0, 0.0, 0.0, 0.1, 0.0]), np.array([0.15, 0.02, 0.0, 0.0, 0.0, 0.1])
    ff = np.array([3.0, -1.0, 2.0, 0.1, 0.2, -0.3])
    base = impedance_wrench(twist, desired, Confidence(0.8, 0.8, 0.9), config)
    fed = impedance_wrench(twist, desired, Confidence(0.8, 0.8, 0.9), config, feedforward=ff)
    np.testing.assert_allclose(fed.wrench, base.wrench + ff)
    huge = impedance_wrench(twist, desired, Confidence(1.0, 1.0, 1.0), config, feedforward=np.array([500.0, 0, 0,
                                                                                                   0, 0, 0]))
    assert huge.saturated and np.linalg.norm(huge.wrench[:3]) == pytest.approx(config.max_force_n)
