"""The compiled 1 kHz kernel against the numpy references: DSAction.velocity, ConfidenceMonitor.update,
desired_acceleration / feedforward_wrench and impedance_wrench."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nudgebot.control import kernel
from nudgebot.control.confidence import Confidence, ConfidenceConfig, ConfidenceMonitor
from nudgebot.control.feedforward import (
    INERTIA_REGULARISATION,
    desired_acceleration,
    feedforward_wrench,
    regularised_inertia,
)
from nudgebot.control.impedance import ImpedanceConfig, impedance_wrench
from nudgebot.ds import DSAction

DT = 0.001
TOL = 1e-9  # the kernel sums in another order than numpy's BLAS: equal to rounding


def reference_step(monitor, ds, position, quat, twist, ramp, rate, held, gain_scale, inertia, config):
    """One period from the numpy functions: what the kernel must give."""
    unramped = ds.velocity(position, quat)
    desired = unramped * ramp if ramp < 1.0 else unramped
    confidence = monitor.update(twist, desired, held=held)
    feedforward = None
    if inertia is not None:
        accel = desired_acceleration(twist.tolist(), unramped.tolist(), ds.gains.tolist(), ramp,
                                     rate if ramp < 1.0 else 0.0)
        feedforward = feedforward_wrench(inertia, accel, gain_scale * confidence.trans, gain_scale * confidence.rot)
    command = impedance_wrench(twist, desired, confidence, config, gain_scale, feedforward)
    return command, desired, confidence


def unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


finite = st.floats(-1.0, 1.0, allow_nan=False)
quats = st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4).filter(lambda q: np.linalg.norm(q) > 0.1).map(unit)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**31), attractor=quats, start=quats, scale=st.sampled_from([0.002, 0.05, 0.5, 5.0]),
       ramp=st.sampled_from([0.0, 0.3, 1.0]), held=st.booleans(), gain_scale=st.sampled_from([1.0, 0.15]),
       feedforward=st.booleans(), settle=st.booleans())
def test_the_kernel_is_the_numpy_law_over_a_run(seed, attractor, start, scale, ramp, held, gain_scale, feedforward,
                                                settle):
    rng = np.random.default_rng(seed)
    config, cfg = ImpedanceConfig(), ConfidenceConfig(window_s=0.02)
    reference, compiled = ConfidenceMonitor(cfg, DT), ConfidenceMonitor(cfg, DT)
    reference.reset(1.0, settle=settle)
    compiled.reset(1.0, settle=settle)
    ds = DSAction(rng.uniform(-1, 1, 3), attractor, -rng.uniform(0.1, 2.0, 6))
    a = rng.normal(size=(6, 6))
    inertia = regularised_inertia(a @ a.T + 0.1 * np.eye(6)) if feedforward else None
    out = np.zeros(kernel.OUT_SIZE)
    impedance = kernel.impedance_params(config)
    quat = start
    for _ in range(40):  # past the window: the ring buffer wraps
        position = rng.uniform(-1, 1, 3)
        quat = unit(quat + rng.normal(0, 0.05, 4))
        twist = rng.normal(size=6) * scale
        want, desired, confidence = reference_step(reference, ds, position, quat, twist, ramp, 0.7, held,
                                                   gain_scale, inertia, config)
        status = kernel.control_step(position, quat, twist, ds.packed, ramp, 0.7, held, gain_scale,
                                     np.zeros((6, 6)) if inertia is None else inertia, inertia is not None,
                                     impedance, compiled.limits, compiled.state, compiled.errors, out)
        assert status == kernel.OK
        np.testing.assert_allclose(out[kernel.OUT_DESIRED:kernel.OUT_DESIRED + 6], desired, rtol=0, atol=TOL)
        np.testing.assert_allclose(out[kernel.OUT_C:kernel.OUT_C + 3], confidence, rtol=0, atol=TOL)
        np.testing.assert_allclose(out[:6], want.wrench, rtol=TOL, atol=TOL)
        np.testing.assert_allclose(out[[kernel.OUT_G_TRANS, kernel.OUT_G_ROT]], want.gains[[0, 3]], rtol=0, atol=TOL)
        np.testing.assert_allclose(compiled.state, reference.state, rtol=0, atol=TOL)
        np.testing.assert_allclose(compiled.mean_error, reference.mean_error, rtol=0, atol=TOL)


def test_the_velocity_is_zero_at_the_attractor_either_sign_of_the_quaternion():
    ds = DSAction(np.array([0.4, 0.1, 0.3]), unit([0.2, 0.9, 0.1, 0.3]))
    monitor, out = ConfidenceMonitor(ConfidenceConfig(), DT), np.zeros(kernel.OUT_SIZE)
    for quat in (ds.orientation, -ds.orientation):
        kernel.control_step(ds.position.copy(), quat.copy(), np.zeros(6), ds.packed, 1.0, 0.0, False, 1.0,
                            np.zeros((6, 6)), False, kernel.impedance_params(ImpedanceConfig()), monitor.limits,
                            monitor.state, monitor.errors, out)
        np.testing.assert_array_equal(out[kernel.OUT_DESIRED:kernel.OUT_DESIRED + 6], np.zeros(6))
        np.testing.assert_array_equal(out[:6], np.zeros(6))


def test_a_non_finite_twist_is_reported_and_leaves_the_monitor_alone():
    ds = DSAction(np.array([0.4, 0.1, 0.3]), np.array([1.0, 0.0, 0.0, 0.0]))
    monitor, out = ConfidenceMonitor(ConfidenceConfig(), DT), np.zeros(kernel.OUT_SIZE)
    before = monitor.state.copy()
    status = kernel.control_step(np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]), np.array([np.nan] + [0.0] * 5),
                                 ds.packed, 1.0, 0.0, False, 1.0, np.zeros((6, 6)), False,
                                 kernel.impedance_params(ImpedanceConfig()), monitor.limits, monitor.state,
                                 monitor.errors, out)
    assert status == kernel.NOT_FINITE
    np.testing.assert_array_equal(monitor.state, before)


def test_saturation_scales_the_force_to_its_limit():
    config = ImpedanceConfig()
    ds = DSAction(np.array([1.0, 0.0, 0.0]), np.array([1.0, 0.0, 0.0, 0.0]), -np.ones(6))  # asks 1 m/s: 85 N
    monitor, out = ConfidenceMonitor(ConfidenceConfig(), DT), np.zeros(kernel.OUT_SIZE)
    kernel.control_step(np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(6), ds.packed, 1.0, 0.0, False, 1.0,
                        np.zeros((6, 6)), False, kernel.impedance_params(config), monitor.limits, monitor.state,
                        monitor.errors, out)
    assert out[kernel.OUT_C] == 1.0 and np.linalg.norm(out[:3]) == pytest.approx(config.max_force_n)
    want = impedance_wrench(np.zeros(6), out[6:12], Confidence(*out[12:15]), config)
    np.testing.assert_allclose(out[:6], want.wrench, atol=1e-12)


@settings(max_examples=50, deadline=None)
@given(seed=st.integers(0, 2**31), n=st.sampled_from([7, 9]), singular=st.booleans())
def test_the_task_inertia_is_the_regularised_inverse(seed, n, singular):
    rng = np.random.default_rng(seed)
    jacobian = rng.normal(size=(6, n))
    if singular:
        jacobian[2] = jacobian[1]  # a direction of infinite mass: the regularisation bounds it
    a = rng.normal(size=(n, n))
    mass = a @ a.T + 0.5 * np.eye(n)
    minv_jt = np.linalg.solve(mass, jacobian.T).T  # rows (M⁻¹ Jᵀ)ᵀ, as mj_solveM gives them
    out = np.empty((6, 6))
    assert kernel.task_inertia_into(jacobian, minv_jt, INERTIA_REGULARISATION, out) == kernel.OK
    want = regularised_inertia(jacobian @ minv_jt.T)
    np.testing.assert_allclose(out, want, rtol=1e-9, atol=1e-9 * np.abs(want).max())
    np.testing.assert_array_equal(out, out.T)


def test_a_non_finite_inertia_is_reported():
    jacobian = np.full((6, 7), np.nan)
    assert kernel.task_inertia_into(jacobian, jacobian, INERTIA_REGULARISATION, np.empty((6, 6))) == kernel.NOT_FINITE
