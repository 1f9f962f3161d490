import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from nudgebot.control.confidence import (
    Confidence,
    ConfidenceConfig,
    ConfidenceMonitor,
    confidence_target,
    rate_limited,
    segment_error,
)
from nudgebot.control.impedance import (
    ImpedanceConfig,
    damping_gains,
    impedance_wrench,
    wrench_to_joint_torques,
)
from nudgebot.errors import NudgebotError

DT = 0.001
FULL = Confidence(1.0, 1.0, 1.0)


def test_zero_wrench_at_zero_tracking_error():
    twist = np.array([0.1, -0.2, 0.05, 0.3, 0.0, -0.1])
    cmd = impedance_wrench(twist, twist, FULL, ImpedanceConfig())
    np.testing.assert_array_equal(cmd.wrench, np.zeros(6))
    assert not cmd.saturated


def test_wrench_opposes_tracking_error_with_high_gains_at_full_confidence():
    cmd = impedance_wrench(np.array([0.1, 0, 0, 0, 0, 0.2]), np.zeros(6), FULL, ImpedanceConfig())
    np.testing.assert_allclose(cmd.wrench, [-8.5, 0, 0, 0, 0, -2.6])
    np.testing.assert_allclose(cmd.gains, [85, 85, 85, 13, 13, 13])


def test_zero_confidence_means_compliant_with_only_the_rest_viscosity():
    config = ImpedanceConfig()
    twist = np.array([0.2, 0, 0, 0, 0.5, 0])
    cmd = impedance_wrench(twist, -twist, Confidence(0.0, 0.0, 0.0), config)
    # nothing pulls toward ẋ_d; a faint viscosity resists motion itself
    np.testing.assert_allclose(cmd.wrench, [-0.2 * config.rest_damping_trans, 0, 0, 0, -0.5 * config.rest_damping_rot, 0])
    still = impedance_wrench(np.zeros(6), np.ones(6), Confidence(0.0, 0.0, 0.0), config)
    np.testing.assert_array_equal(still.wrench, np.zeros(6))


@given(st.lists(st.floats(-100, 100), min_size=6, max_size=6), st.floats(0, 1), st.floats(0, 1))
def test_saturation_respected(error, c_trans, c_rot):
    config = ImpedanceConfig(max_force_n=20.0, max_torque_nm=3.0)
    cmd = impedance_wrench(np.array(error), np.zeros(6), Confidence(min(c_trans, c_rot), c_trans, c_rot), config)
    assert np.linalg.norm(cmd.wrench[:3]) <= 20.0 + 1e-9
    assert np.linalg.norm(cmd.wrench[3:]) <= 3.0 + 1e-9
    raw = -cmd.gains * np.array(error) - np.repeat([(1 - c_trans) * config.rest_damping_trans,
                                                     (1 - c_rot) * config.rest_damping_rot], 3) * np.array(error)
    if np.linalg.norm(raw[:3]) > 20.0 + 1e-9 or np.linalg.norm(raw[3:]) > 3.0 + 1e-9:
        assert cmd.saturated
    # saturation scales, it never turns the wrench
    for block in (slice(0, 3), slice(3, 6)):
        if np.linalg.norm(raw[block]) > 0:
            assert np.dot(raw[block], cmd.wrench[block]) >= 0


def test_gains_monotone_in_confidence():
    config = ImpedanceConfig()
    cs = np.linspace(0, 1, 21)
    d = np.array([damping_gains(c, c, config) for c in cs])
    effective = np.array([impedance_wrench(-np.ones(6), np.zeros(6), Confidence(c, c, c), config).gains for c in cs])
    assert np.all(np.diff(d, axis=0) > 0)
    assert np.all(np.diff(effective, axis=0) > 0)
    np.testing.assert_allclose(d[0], [1, 1, 1, 1, 1, 1])
    np.testing.assert_allclose(d[-1], [85, 85, 85, 13, 13, 13])


def test_jacobian_transpose_mapping():
    rng = np.random.default_rng(0)
    jac = rng.standard_normal((6, 7))
    wrench = rng.standard_normal(6)
    tau = wrench_to_joint_torques(jac, wrench)
    # virtual work: τ·q̇ = wrench·(J q̇) for any q̇
    qd = rng.standard_normal(7)
    assert np.dot(tau, qd) == pytest.approx(np.dot(wrench, jac @ qd))


def test_confidence_drops_under_sustained_error():
    config = ConfidenceConfig()
    monitor = ConfidenceMonitor(config, DT)
    sideways = np.array([0, 2 * config.error_ref_trans_m_s, 0, 0, 0, 0])
    desired = np.array([0.1, 0, 0, 0, 0, 0])
    history = [monitor.update(sideways, desired).value for _ in range(int(config.window_s / DT))]
    assert history[0] > 0.9  # the window starts empty: one sample does not drop c at once
    assert history[-1] == 0.0
    assert all(b <= a for a, b in zip(history, history[1:]))  # monotone fall


def test_confidence_recovers_no_faster_than_the_ascent_rate():
    config = ConfidenceConfig()
    monitor = ConfidenceMonitor(config, DT)
    for _ in range(1000):
        monitor.update(np.array([1.0, 0, 0, 1.0, 0, 0]), np.zeros(6))
    assert monitor.confidence.value == 0.0
    trans, rot = [], []
    for _ in range(3000):
        c = monitor.update(np.zeros(6), np.zeros(6))
        trans.append(c.trans)
        rot.append(c.rot)
    assert np.max(np.diff(trans)) <= config.ascent_rate_trans_per_s * DT + 1e-12
    assert np.max(np.diff(rot)) <= config.ascent_rate_rot_per_s * DT + 1e-12
    # one second after the window clears, c_p has risen by at most 0.41
    one_s = int(1.0 / DT) + int(config.window_s / DT)
    assert trans[one_s] <= config.ascent_rate_trans_per_s * (one_s + 1) * DT + 1e-9
    assert trans[-1] == pytest.approx(1.0)  # it does recover
    assert min(trans[-1], rot[-1]) == monitor.confidence.value


@pytest.mark.parametrize("how", ["tracks again", "touched", "never settles"])
def test_a_settling_reset_keeps_c_at_1_until_the_arm_tracks_again_or_someone_touches_it(how):
    config = ConfidenceConfig(settle_max_s=1.0)
    monitor = ConfidenceMonitor(config, DT)
    monitor.reset(1.0, settle=True)
    sideways, desired = np.array([0, 0.3, 0, 0, 0, 0]), np.array([0.1, 0, 0, 0, 0, 0])  # far off, after a bump
    assert all(monitor.update(sideways, desired).value == 1.0 for _ in range(500))       # held at 1
    if how == "tracks again":
        assert monitor.update(desired, desired).value == 1.0          # within tolerance: settled, window empty
    elif how == "touched":
        monitor.update(sideways, desired, held=True)                  # a person: scored from here on
    else:
        for _ in range(int(config.settle_max_s / DT) - 500):
            monitor.update(sideways, desired)
    history = [monitor.update(sideways, desired).value for _ in range(int(config.window_s / DT))]
    assert history[0] > 0.9 and history[-1] == 0.0                    # from now on the error counts


def test_without_settling_the_same_error_takes_c_to_0():
    monitor = ConfidenceMonitor(ConfidenceConfig(), DT)
    monitor.reset(1.0)
    sideways, desired = np.array([0, 0.3, 0, 0, 0, 0]), np.array([0.1, 0, 0, 0, 0, 0])
    assert [monitor.update(sideways, desired).value for _ in range(500)][-1] == 0.0


def test_rotation_error_lowers_only_rotational_confidence():
    monitor = ConfidenceMonitor(ConfidenceConfig(), DT)
    for _ in range(500):
        c = monitor.update(np.array([0, 0, 0, 5.0, 0, 0]), np.zeros(6))
    assert c.trans == 1.0 and c.rot == 0.0 and c.value == 0.0


@pytest.mark.parametrize("velocity, error", [
    ([0.0, 0, 0], 0.0),        # still, while asked to move: lagging, not corrected
    ([0.05, 0, 0], 0.0),       # slower than asked, same way
    ([0.1, 0, 0], 0.0),        # exactly as asked
    ([0.3, 0, 0], 0.2),        # faster than asked
    ([-0.1, 0, 0], 0.1),       # backwards
    ([0.05, 0.2, 0], 0.2),     # sideways
])
def test_tracking_error_is_the_distance_to_the_segment_from_rest_to_desired(velocity, error):
    assert segment_error(np.array(velocity), np.array([0.1, 0, 0])) == pytest.approx(error)


def test_a_robot_left_still_after_a_push_regains_confidence():
    monitor = ConfidenceMonitor(ConfidenceConfig(), DT)
    for _ in range(500):
        monitor.update(np.array([0, 0.5, 0, 0, 0, 0]), np.array([0.2, 0, 0, 0, 0, 0]))
    assert monitor.confidence.value == 0.0
    for _ in range(3000):  # standing still while the DS asks for 0.2 m/s
        c = monitor.update(np.zeros(6), np.array([0.2, 0, 0, 0, 0, 0]))
    assert c.value > 0.9


def test_a_robot_held_still_by_someone_loses_confidence():
    monitor = ConfidenceMonitor(ConfidenceConfig(), DT)
    for _ in range(500):  # in contact, at rest, while the DS asks for 0.2 m/s: held back
        c = monitor.update(np.zeros(6), np.array([0.2, 0, 0, 0, 0, 0]), held=True)
    assert c.value == 0.0 and monitor.last_error[0] == pytest.approx(0.2)
    for _ in range(3000):  # let go: at rest is no longer disagreement
        c = monitor.update(np.zeros(6), np.array([0.2, 0, 0, 0, 0, 0]), held=False)
    assert c.value > 0.9


def test_config_validation():
    with pytest.raises(NudgebotError, match="window_s"):
        ConfidenceConfig(window_s=0)
    with pytest.raises(NudgebotError, match="low <= high"):
        ImpedanceConfig(damping_trans_low=100.0)
    with pytest.raises(NudgebotError):
        ConfidenceMonitor(ConfidenceConfig(), DT).update(np.array([np.nan, 0, 0, 0, 0, 0]), np.zeros(6))


def random_twists(rng, scale):
    """Pairs of (6,) twists [m/s, rad/s]: ordinary tracking, pushes and saturating errors."""
    return rng.normal(size=6) * scale, rng.normal(size=6) * scale


@pytest.mark.parametrize("held", [False, True])
def test_monitor_matches_a_reference_built_from_the_pure_functions(held):
    # the monitor's reference step against segment_error / confidence_target / rate_limited over an explicit
    # window (the compiled kernel is checked against the monitor in test_kernel.py)
    rng = np.random.default_rng(4)
    cfg = ConfidenceConfig()
    monitor = ConfidenceMonitor(cfg, DT)
    size = int(round(cfg.window_s / DT))
    window, c_trans, c_rot, seen = [], 1.0, 1.0, set()
    for scale in np.repeat([0.005, 0.05, 0.3, 0.01, 0.002], 300):  # c falls and recovers
        twist, desired = random_twists(rng, scale)
        if held:
            errors = (np.linalg.norm(twist[:3] - desired[:3]), np.linalg.norm(twist[3:] - desired[3:]))
        else:
            errors = (segment_error(twist[:3], desired[:3]), segment_error(twist[3:], desired[3:]))
        window = (window + [errors])[-size:]
        mean_t, mean_r = np.sum(window, axis=0) / size
        c_trans = rate_limited(c_trans, confidence_target(mean_t, cfg.error_ref_trans_m_s, cfg.tolerance_trans_m_s),
                               cfg.ascent_rate_trans_per_s, DT)
        c_rot = rate_limited(c_rot, confidence_target(mean_r, cfg.error_ref_rot_rad_s, cfg.tolerance_rot_rad_s),
                             cfg.ascent_rate_rot_per_s, DT)
        got = monitor.update(twist, desired, held=held)
        np.testing.assert_allclose(got, (min(c_trans, c_rot), c_trans, c_rot), rtol=0, atol=1e-12)
        np.testing.assert_allclose(monitor.last_error, errors, rtol=0, atol=1e-15)
        seen.add((round(c_trans, 1), round(c_rot, 1)))
    assert len(seen) > 10  # the confidence moved
    with pytest.raises(NudgebotError):
        monitor.update(np.array([np.nan] + [0.0] * 5), np.zeros(6))
