import numpy as np
import pytest

from nudgebot.belief_math import NORMAL_LEVELS, discrete_normal, normal_quantile_table, twist_log_likelihood
from nudgebot.geometry import pose_error, quat_multiply, rotvec_to_quat


def random_quats(rng, n):
    q = rng.standard_normal((n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def random_state(rng, n, spread_rad):
    """(9, N) particles: positions around the origin, orientations within spread of a random centre."""
    center = random_quats(rng, 1)[0]
    quats = quat_multiply(rotvec_to_quat(rng.normal(0, spread_rad, (n, 3))), center)
    quats *= np.where(rng.random(n) < 0.5, -1.0, 1.0)[:, None]  # either sign of the same rotation
    state = np.empty((9, n))
    state[:3] = rng.normal(0, 0.3, (3, n))
    state[3:7] = quats.T
    state[7] = rng.uniform(-5, -0.1, n)
    state[8] = rng.uniform(-5, -0.1, n)
    return state, center


def reference_log_likelihood(state, position, orientation, twist, scale, sigma_v, sigma_w):
    """Straightforward: each particle's predicted twist from the pose error, then the Gaussian."""
    error = pose_error(position, orientation, state[:3].T, state[3:7].T)  # (N, 6)
    v = scale * state[7][:, None] * error[:, :3]
    log_w = -np.sum((twist[:3] - v) ** 2, axis=1) / sigma_v**2
    if twist.shape == (6,):
        w = scale * state[8][:, None] * error[:, 3:]
        log_w -= np.sum((twist[3:] - w) ** 2, axis=1) / sigma_w**2
    return log_w


@pytest.mark.parametrize("spread", [1e-9, 1e-4, 0.05, 0.5, 2.0])
@pytest.mark.parametrize("scale", [0.0, 0.3, 1.0])
def test_closed_form_likelihood_matches_the_reference(spread, scale):
    rng = np.random.default_rng(int(spread * 1e9) % 1000 + int(10 * scale))
    for _ in range(5):
        state, center = random_state(rng, 300, spread)
        position = rng.normal(0, 0.3, 3)
        orientation = quat_multiply(rotvec_to_quat(rng.normal(0, spread, 3)), center)
        twist = rng.normal(0, 0.3, 6)
        got = twist_log_likelihood(state, position, orientation, twist, scale, 0.05, 0.15)
        want = reference_log_likelihood(state, position, orientation, twist, scale, 0.05, 0.15)
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)


def test_closed_form_likelihood_at_the_attractor_orientation_and_its_antipode():
    rng = np.random.default_rng(1)
    state, center = random_state(rng, 50, 0.0)
    state[3:7] = center[:, None] * np.where(np.arange(50) % 2, 1.0, -1.0)  # q* = ±q exactly
    position, twist = rng.normal(0, 0.3, 3), rng.normal(0, 0.3, 6)
    got = twist_log_likelihood(state, position, center, twist, 1.0, 0.05, 0.15)
    assert np.all(np.isfinite(got))
    # zero predicted rotation: the rotation term is the observed one alone
    translation = twist_log_likelihood(state, position, None, twist[:3], 1.0, 0.05, 0.15)
    np.testing.assert_allclose(got, translation - twist[3:] @ twist[3:] / 0.15**2, rtol=1e-12)


def test_position_only_likelihood_matches_the_reference():
    rng = np.random.default_rng(2)
    state, center = random_state(rng, 200, 0.3)
    position, velocity = rng.normal(0, 0.3, 3), rng.normal(0, 0.3, 3)
    got = twist_log_likelihood(state, position, None, velocity, 0.7, 0.05, 0.15)
    want = reference_log_likelihood(state, position, center, velocity, 0.7, 0.05, 0.15)
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)


def test_closed_form_likelihood_is_finite_at_extreme_observations():
    rng = np.random.default_rng(3)
    state, center = random_state(rng, 100, 0.5)
    got = twist_log_likelihood(state, np.full(3, 1e3), center, np.full(6, -1e3), 1.0, 0.05, 0.15)
    want = reference_log_likelihood(state, np.full(3, 1e3), center, np.full(6, -1e3), 1.0, 0.05, 0.15)
    assert np.all(np.isfinite(got))
    np.testing.assert_allclose(got, want, rtol=1e-9)


def test_normal_table_is_a_symmetric_unit_variance_quantile_grid():
    table = normal_quantile_table()
    assert table.shape == (NORMAL_LEVELS,)
    assert np.all(np.diff(table) > 0)
    np.testing.assert_array_equal(table, -table[::-1])
    assert np.mean(table) == 0.0
    assert np.mean(table**2) == pytest.approx(1.0, abs=1e-12)
    assert 4.2 < table[-1] < 4.4  # tails truncated at ≈ 4.3σ


def test_discrete_normal_moments_within_sampling_tolerance():
    rng = np.random.default_rng(4)
    n = 400_000
    draws = discrete_normal(rng, n)
    assert draws.shape == (n,) and draws.dtype == np.float64
    se = 1.0 / np.sqrt(n)
    assert abs(draws.mean()) < 5 * se
    assert abs(draws.var() - 1.0) < 5 * np.sqrt(2.0) * se
    assert abs(np.mean(draws**4) - 3.0) < 5 * np.sqrt(96.0) * se  # Gaussian kurtosis
    assert abs(np.mean(np.abs(draws) < 1.0) - 0.6827) < 0.005
    # consecutive draws are uncorrelated (the four indices of one raw word, too)
    assert abs(np.corrcoef(draws[:-1], draws[1:])[0, 1]) < 5 * se


def test_discrete_normal_is_reproducible_and_any_size():
    for size in (1, 2, 3, 5, 9 * 7):
        a = discrete_normal(np.random.default_rng(5), size)
        b = discrete_normal(np.random.default_rng(5), size)
        assert a.shape == (size,)
        np.testing.assert_array_equal(a, b)
