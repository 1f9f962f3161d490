"""The compiled observer, friction band and friction compensation against their numpy references."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nudgebot.errors import NudgebotError
from nudgebot.robot.contact_estimate import ContactEstimate
from nudgebot.robot.friction import FrictionBand, JointFriction, beyond_band, friction_compensation
from nudgebot.robot.friction_kernel import (
    add_friction_compensation,
    command_torques,
    external_wrench_into,
    friction_rows,
)
from nudgebot.robot.momentum_observer import MomentumObserver, MomentumObserverConfig, external_wrench

TOL = 1e-9  # sums in another order than numpy's BLAS: equal to rounding


def random_friction(rng: np.random.Generator, n: int) -> JointFriction:
    return JointFriction(tuple(rng.uniform(0, 2, n).tolist()), tuple(rng.uniform(0, 1, n).tolist()),
                         tuple(rng.uniform(0, 0.3, n).tolist()), float(rng.uniform(0, 0.5)),
                         float(rng.uniform(0.005, 0.1)))


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31), n=st.sampled_from([2, 7]), known=st.booleans(),
       speed=st.sampled_from([0.0, 0.01, 0.5, 3.0]))
def test_the_contact_estimate_steps_as_the_observer_and_the_band_do(seed, n, known, speed):
    rng = np.random.default_rng(seed)
    friction, config, dt = random_friction(rng, n), MomentumObserverConfig(gain_per_s=float(rng.uniform(5, 200))), 1e-3
    estimate = ContactEstimate(friction, config)
    observer, band = MomentumObserver(config, n), FrictionBand(friction, config.gain_per_s)
    base = rng.normal(size=(n, n))
    for step in range(30):
        a = base + 0.01 * step * rng.normal(size=(n, n))
        mass = a @ a.T + np.eye(n)
        qd = rng.normal(size=n) * speed
        if step % 7 == 3:
            qd[0] = 0.0  # the sign's edge
        coriolis, gravity, tau = rng.normal(size=n), rng.normal(size=n), rng.normal(size=n) * 5
        known_tau = rng.normal(size=n) if known else None
        estimate.update(mass, coriolis, gravity, tau, qd, dt, known_tau)
        residual = observer.update(mass, coriolis, gravity, tau, qd, dt)
        band.update(qd, dt)
        raw = residual - known_tau if known else residual
        np.testing.assert_allclose(estimate.residual, raw, rtol=TOL, atol=TOL)
        lo, hi = band.bounds
        np.testing.assert_allclose(estimate.external, beyond_band(raw, lo, hi), rtol=TOL, atol=TOL)


def test_a_reset_restarts_observer_and_band_and_a_bad_period_is_refused():
    friction = JointFriction((1.0, 0.5), (0.1, 0.1), (0.05, 0.05), 0.1, 0.02)
    estimate = ContactEstimate(friction, MomentumObserverConfig(gain_per_s=50.0))
    mass = np.eye(2)
    estimate.update(mass, np.zeros(2), np.zeros(2), np.ones(2), np.ones(2), 1e-3)
    estimate.update(mass, np.zeros(2), np.zeros(2), np.full(2, 30.0), np.ones(2), 1e-3)
    assert np.any(estimate.external != 0.0)
    estimate.reset()
    estimate.update(mass, np.zeros(2), np.zeros(2), np.full(2, 30.0), np.ones(2), 1e-3)
    np.testing.assert_array_equal(estimate.residual, np.zeros(2))  # the first sample after a reset starts it
    with pytest.raises(NudgebotError, match="K_O"):
        estimate.update(mass, np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2), 0.05)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**31), spread=st.sampled_from([0.0, 0.2, 1.0, 1.5]))
def test_the_compensation_is_the_reference(seed, spread):
    rng = np.random.default_rng(seed)
    friction = JointFriction(tuple(rng.uniform(0, 2, 7).tolist()), (0.1,) * 7, (0.0,) * 7, spread, 0.02)
    qd = rng.normal(size=7) * rng.choice([0.0, 0.01, 1.0])
    qd[rng.integers(7)] = 0.0
    qdd = rng.normal(size=7) * 0.1
    tau = rng.normal(size=7)
    want = tau + friction_compensation(qd, qdd, friction)
    add_friction_compensation(qd, qdd, friction_rows(friction), 0.05, tau)
    np.testing.assert_allclose(tau, want, rtol=TOL, atol=TOL)


def test_the_command_torques_are_the_jacobian_transpose_of_the_wrench_plus_bias_and_posture():
    rng = np.random.default_rng(2)
    for _ in range(20):
        full = rng.normal(size=(6, 9))
        jacobian = full[:, 1:8]  # a strided view, as MuJoCo's arm columns of a larger model
        wrench, bias, null = rng.normal(size=6), rng.normal(size=7), rng.normal(size=7)
        tau, command = np.empty(7), np.empty(7)
        command_torques(wrench, jacobian, bias, null, tau, command)
        np.testing.assert_allclose(tau, jacobian.T @ wrench + bias + null, rtol=TOL, atol=TOL)
        np.testing.assert_allclose(command, tau - bias, rtol=0, atol=1e-15)


@settings(max_examples=50, deadline=None)
@given(seed=st.integers(0, 2**31), damping=st.sampled_from([0.0, 1e-6, 1e-2]))
def test_the_external_wrench_is_the_damped_pseudo_inverse(seed, damping):
    rng = np.random.default_rng(seed)
    full = rng.normal(size=(6, 9))
    jacobian, tau = full[:, :7], rng.normal(size=7)
    out = np.empty(6)
    assert external_wrench_into(jacobian, tau, damping, out) == 0
    np.testing.assert_allclose(out, external_wrench(jacobian.copy(), tau, damping), rtol=1e-9, atol=1e-9)
