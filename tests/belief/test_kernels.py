import numpy as np
import pytest

from nudgebot.belief.kernels import NOISE_BANK_MIN_DRAWS, noise_bank, noise_window, twist_log_likelihood
from nudgebot.errors import NudgebotError
from nudgebot.geometry import pose_error, quat_multiply, rotvec_to_quat


def random_quats(rng, n):
    q = rng.standard_normal((n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def random_state(rng, n, spread_rad):
    """(10, N) particles: positions around the origin, orientations within spread of a random centre."""
    center = random_quats(rng, 1)[0]
    quats = quat_multiply(rotvec_to_quat(rng.normal(0, spread_rad, (n, 3))), center)
    quats *= np.where(rng.random(n) < 0.5, -1.0, 1.0)[:, None]  # either sign of the same rotation
    state = np.ones((10, n))  # the last row stays 1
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


def test_noise_bank_is_standard_normal_and_read_only():
    bank = noise_bank(np.random.default_rng(4), 1000)
    assert bank.shape == (NOISE_BANK_MIN_DRAWS,) and bank.dtype == np.float64
    assert noise_bank(np.random.default_rng(4), 10**5).shape == (8 * 10**5,)  # at least 8 windows
    se = 1.0 / np.sqrt(bank.size)
    assert abs(bank.mean()) < 5 * se
    assert abs(bank.var() - 1.0) < 5 * np.sqrt(2.0) * se
    assert abs(np.mean(bank**4) - 3.0) < 5 * np.sqrt(96.0) * se  # Gaussian kurtosis
    assert abs(np.mean(np.abs(bank) < 1.0) - 0.6827) < 0.005
    assert abs(np.corrcoef(bank[:-1], bank[1:])[0, 1]) < 5 * se
    with pytest.raises(ValueError):
        bank[0] = 0.0


def test_noise_windows_of_successive_updates_are_uncorrelated_normals():
    rng = np.random.default_rng(5)
    size = 9 * 1000
    bank = noise_bank(rng, size)
    assert np.shares_memory(noise_window(bank, 0.5, size), bank)  # reading, not copying, is the point
    windows = np.array([noise_window(bank, rng.random(), size) for _ in range(400)])  # (T, size)
    # the same slot (a particle's row) across successive updates: independent draws
    same_slot = [np.corrcoef(windows[:-1, j], windows[1:, j])[0, 1] for j in range(0, size, 450)]
    assert np.max(np.abs(same_slot)) < 5 / np.sqrt(len(windows))
    # a slot's walk over the updates has the variance of a Gaussian walk
    walk_var = windows.sum(axis=0).var() / len(windows)
    assert walk_var == pytest.approx(1.0, rel=0.05)


def test_noise_window_bounds_and_reproducibility():
    bank = noise_bank(np.random.default_rng(6), 10)
    first = noise_window(bank, 0.0, 10)
    last = noise_window(bank, np.nextafter(1.0, 0.0), 10)
    np.testing.assert_array_equal(first, bank[:10])
    np.testing.assert_array_equal(last, bank[-10:])
    np.testing.assert_array_equal(bank, noise_bank(np.random.default_rng(6), 10))
    for fraction, size in ((1.0, 10), (-0.1, 10), (0.5, 0), (0.5, bank.size + 1)):
        with pytest.raises(NudgebotError, match="noise_window: expected"):
            noise_window(bank, fraction, size)
    with pytest.raises(NudgebotError, match="noise_bank: expected"):
        noise_bank(np.random.default_rng(6), 0)
