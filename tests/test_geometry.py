import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from nudgebot.errors import NudgebotError
from nudgebot.geometry import (
    average_quat,
    integrate_quat,
    normalize_quat,
    orientation_error,
    orientation_error_floats,
    pose_error,
    pose_error_norms,
    quat_conjugate,
    quat_from_matrix,
    quat_multiply,
    quat_to_matrix,
    quat_to_rotvec,
    rotvec_to_quat,
)

finite = st.floats(-1.0, 1.0, allow_nan=False)
quat_strategy = st.tuples(finite, finite, finite, finite).filter(lambda v: np.linalg.norm(v) > 0.1).map(
    lambda v: np.array(v) / np.linalg.norm(v))
rotvec_strategy = st.tuples(*(st.floats(-1.8, 1.8) for _ in range(3))).map(np.array)  # norm < π


def random_quats(rng, n):
    q = rng.standard_normal((n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def test_pose_error_is_exactly_zero_at_equal_poses():
    rng = np.random.default_rng(0)
    q = random_quats(rng, 100)
    p = rng.standard_normal((100, 3))
    err = pose_error(p, q, p, q)
    assert err.shape == (100, 6)
    assert np.all(err == 0.0)
    assert np.all(pose_error(p, q, p, -q) == 0.0)


@given(quat_strategy, quat_strategy)
def test_orientation_error_zero_iff_same_rotation(q, q_star):
    err = orientation_error(q, q_star)
    same = abs(abs(np.dot(q, q_star)) - 1.0) < 1e-12
    assert np.all(np.isfinite(err))
    if same:
        assert np.linalg.norm(err) < 1e-5
    else:
        assert np.linalg.norm(err) > 0.0


@given(quat_strategy, quat_strategy)
def test_orientation_error_sign_and_hemisphere_invariant(q, q_star):
    base = orientation_error(q, q_star)
    for a, b in ((-q, q_star), (q, -q_star), (-q, -q_star)):
        np.testing.assert_allclose(orientation_error(a, b), base, atol=1e-9)
    assert np.linalg.norm(base) <= np.pi + 1e-9  # always the short way round


@given(quat_strategy, quat_strategy)
def test_the_scalar_orientation_error_matches_the_batched_one(q, q_star):
    """The 1 kHz form on floats against the array form, including exact zeros at q = ±q*."""
    np.testing.assert_allclose(orientation_error_floats(q.tolist(), q_star.tolist()), orientation_error(q, q_star),
                               rtol=1e-9, atol=1e-12)
    assert orientation_error_floats(q.tolist(), q.tolist()) == (0.0, 0.0, 0.0)
    assert orientation_error_floats(q.tolist(), (-q).tolist()) == (0.0, 0.0, 0.0)


@given(rotvec_strategy)
def test_rotvec_round_trip(rv):
    np.testing.assert_allclose(quat_to_rotvec(rotvec_to_quat(rv)), rv, atol=1e-9)


def test_small_angles_have_no_nan_and_are_accurate():
    for angle in (0.0, 1e-12, 1e-9, 1e-7, 1e-5):
        rv = np.array([angle, -angle / 2, angle / 3])
        q = rotvec_to_quat(rv)
        assert np.all(np.isfinite(q))
        np.testing.assert_allclose(quat_to_rotvec(q), rv, atol=1e-15, rtol=1e-9)


def test_orientation_error_matches_finite_differences_of_the_rotation():
    """d/dt rotvec(q(t) ⊗ q*⁻¹) at q = q* equals the world angular velocity ω."""
    rng = np.random.default_rng(1)
    for q_star in random_quats(rng, 20):
        omega = rng.standard_normal(3)
        h = 1e-6
        forward = orientation_error(integrate_quat(q_star, omega, h), q_star)
        backward = orientation_error(integrate_quat(q_star, omega, -h), q_star)
        np.testing.assert_allclose((forward - backward) / (2 * h), omega, rtol=1e-6, atol=1e-8)


def test_orientation_error_is_the_world_frame_rotation_from_target():
    rng = np.random.default_rng(2)
    q_star = random_quats(rng, 10)
    rv = rng.uniform(-1, 1, size=(10, 3))
    q = quat_multiply(rotvec_to_quat(rv), q_star)  # rotate q* by rv in the world frame
    np.testing.assert_allclose(orientation_error(q, q_star), rv, atol=1e-12)


def test_batched_matches_single():
    rng = np.random.default_rng(3)
    q, qs = random_quats(rng, 7), random_quats(rng, 7)
    p, ps = rng.standard_normal((7, 3)), rng.standard_normal((7, 3))
    batch = pose_error(p, q, ps, qs)
    for i in range(7):
        np.testing.assert_allclose(batch[i], pose_error(p[i], q[i], ps[i], qs[i]))


def test_matrix_round_trip_and_conjugate():
    rng = np.random.default_rng(4)
    for q in random_quats(rng, 50):
        q = q if q[0] >= 0 else -q
        np.testing.assert_allclose(quat_from_matrix(quat_to_matrix(q)), q, atol=1e-12)
        np.testing.assert_allclose(quat_multiply(q, quat_conjugate(q)), [1, 0, 0, 0], atol=1e-12)


def test_average_quat_is_sign_invariant_and_exact_for_identical_inputs():
    rng = np.random.default_rng(5)
    q = random_quats(rng, 1)[0]
    stack = np.array([q, -q, q, -q])
    mean = average_quat(stack, np.full(4, 0.25))
    assert abs(abs(np.dot(mean, q)) - 1.0) < 1e-12
    # two rotations about the same axis: the mean is halfway
    a, b = rotvec_to_quat(np.array([0, 0, 0.2])), rotvec_to_quat(np.array([0, 0, 0.6]))
    np.testing.assert_allclose(quat_to_rotvec(average_quat(np.array([a, -b]), np.array([0.5, 0.5]))),
                               [0, 0, 0.4], atol=1e-3)


def test_normalize_quat_normalises_small_deviation_and_rejects_bad_input():
    np.testing.assert_allclose(np.linalg.norm(normalize_quat(np.array([1.0005, 0, 0, 0]))), 1.0)
    for bad in ([0, 0, 0, 0], [2, 0, 0, 0], [np.nan, 0, 0, 1], [np.inf, 0, 0, 0], [1, 0, 0]):
        with pytest.raises(NudgebotError):
            normalize_quat(np.array(bad, dtype=float))


@settings(max_examples=200)
@given(st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=4, max_size=4))
def test_pose_error_never_nan_for_unit_inputs(values):
    q = np.array(values, dtype=float)
    # bounded before the norm is taken: squaring a component above ~1e154 overflows
    assume(np.all(np.isfinite(q)) and np.max(np.abs(q)) < 1e150 and np.linalg.norm(q) >= 1e-3)
    q = q / np.linalg.norm(q)
    assert np.all(np.isfinite(pose_error(np.zeros(3), q, np.ones(3), np.array([1.0, 0, 0, 0]))))


def test_average_quat_matches_the_eigenvector_of_the_scatter_matrix():
    rng = np.random.default_rng(6)
    for spread in (0.01, 0.1, 0.5):
        center = random_quats(rng, 1)[0]
        quats = quat_multiply(rotvec_to_quat(rng.normal(0, spread, (200, 3))), center)
        quats *= np.where(rng.random(200) < 0.5, -1.0, 1.0)[:, None]  # random signs
        weights = rng.random(200)
        weights /= weights.sum()
        reference = np.linalg.eigh((quats * weights[:, None]).T @ quats)[1][:, -1]
        assert abs(abs(np.dot(average_quat(quats, weights), reference)) - 1.0) < 1e-9


def test_pose_error_norms_are_distance_and_shortest_angle():
    half = np.sqrt(0.5)
    d, a = pose_error_norms(np.zeros(3), np.array([1.0, 0, 0, 0]), np.array([0.3, 0.4, 0.0]),
                            np.array([half, 0.0, 0.0, half]))
    assert d == pytest.approx(0.5) and a == pytest.approx(np.pi / 2)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-1, 1), min_size=14, max_size=14))
def test_pose_error_norms_match_the_batched_pose_error(values):
    p, p_star = np.array(values[0:3]), np.array(values[3:6])
    q, q_star = np.array(values[6:10]), np.array(values[10:14])
    assume(np.linalg.norm(q) > 0.1 and np.linalg.norm(q_star) > 0.1)
    q, q_star = q / np.linalg.norm(q), q_star / np.linalg.norm(q_star)
    d, a = pose_error_norms(p_star, q_star, p, q)
    error = pose_error(p, q, p_star, q_star)
    assert d == pytest.approx(np.linalg.norm(error[:3]), abs=1e-12)
    assert a == pytest.approx(np.linalg.norm(error[3:]), abs=1e-6)
