"""The session's per-period law: the start ramp, the confidence it is followed with, the wrench."""

import numpy as np
import pytest

from nudgebot.control.confidence import Confidence, ConfidenceConfig
from nudgebot.control.impedance import ImpedanceConfig, impedance_wrench
from nudgebot.ds import DSAction
from nudgebot.session.controller import CompliantController
from nudgebot.task.actions import DOWN_QUAT


def make() -> CompliantController:
    return CompliantController(ConfidenceConfig(), ImpedanceConfig(), start_ramp_s=0.6, dt_s=0.001)


def test_the_start_ramp_rises_from_zero_to_one_over_its_length():
    controller = make()
    controller.start(2.0)
    ramps = [controller.ramp(t) for t in np.linspace(2.0, 2.7, 71)]
    assert ramps[0] == 0.0 and ramps[-1] == 1.0
    assert all(b >= a for a, b in zip(ramps, ramps[1:]))
    assert controller.ramp(2.3) == pytest.approx(0.5)


def test_a_ramp_from_a_share_rises_from_it_to_one_over_the_same_length():
    """A route's next leg starts from the speed the hand already has (nudgebot.task.route)."""
    controller = make()
    controller.start(1.0, 0.4)
    ramps = [controller.ramp(t) for t in np.linspace(1.0, 1.7, 71)]
    assert ramps[0] == pytest.approx(0.4) and ramps[-1] == 1.0
    assert all(b >= a for a, b in zip(ramps, ramps[1:]))
    assert controller.ramp(1.3) == pytest.approx(0.7)
    controller.start(2.0)
    assert controller.ramp(2.0) == 0.0  # the next start from rest ramps from zero again


def test_at_ramp_zero_nothing_is_asked_and_an_arm_at_rest_gets_no_wrench():
    controller = make()
    goal = DSAction(np.array([0.5, 0.1, 0.3]), DOWN_QUAT)
    here = np.array([0.4, 0.0, 0.3])
    wrench, desired, confidence, g_trans, _ = controller.command(goal, here, DOWN_QUAT, np.zeros(6), 0.0, False, 1.0)
    np.testing.assert_array_equal(desired, np.zeros(6))
    np.testing.assert_array_equal(wrench, np.zeros(6))
    assert confidence.value == 1.0 and g_trans == pytest.approx(85.0)


def test_the_wrench_is_the_impedance_law_on_the_ramped_velocity():
    controller = make()
    goal = DSAction(np.array([0.5, 0.1, 0.3]), DOWN_QUAT)
    here, twist = np.array([0.4, 0.0, 0.3]), np.array([0.01, 0.0, 0.0, 0.0, 0.0, 0.0])
    wrench, desired, confidence, _, _ = controller.command(goal, here, DOWN_QUAT, twist, 0.5, False, 1.0)
    full = goal.velocity(here, DOWN_QUAT)
    np.testing.assert_allclose(desired, full * 0.5)
    want = impedance_wrench(twist, desired, Confidence(*confidence), ImpedanceConfig())
    np.testing.assert_allclose(wrench, want.wrench)
