"""The compiled belief passes against the numpy references: BeliefFilter.predict, twist_log_likelihood, the
weighted moments, BeliefFilter.resample."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from nudgebot.belief import compiled
from nudgebot.belief.filter import BeliefConfig, BeliefFilter
from nudgebot.belief.kernels import A_O, A_P, QUAT, noise_window, twist_log_likelihood
from nudgebot.ds import DSAction, DSActionSet
from nudgebot.geometry import POWER_SQUARINGS, principal_quat


def make(seed: int, n: int, rotation: bool) -> BeliefFilter:
    rng = np.random.default_rng(seed)
    belief = BeliefFilter(BeliefConfig(particles=n, observe_rotation=rotation), np.random.default_rng(seed))
    k = 5
    quats = rng.normal(size=(k, 4))
    quats /= np.linalg.norm(quats, axis=1, keepdims=True)
    belief.set_candidates(DSActionSet(rng.uniform(-1, 1, (k, 3)), quats, rng.uniform(-0.6, -0.4, k),
                                      rng.uniform(-0.9, -0.6, k)))
    belief.reset_to(DSAction(rng.uniform(-1, 1, 3), quats[0]))
    belief.state[:A_O + 1] += rng.normal(0, 0.3, (A_O + 1, n))  # a spread cloud, gains out of bounds too
    belief.state[QUAT] /= np.linalg.norm(belief.state[QUAT], axis=0)
    return belief


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31), n=st.sampled_from([2, 37, 500]), rotation=st.booleans(),
       c=st.sampled_from([0.0, 0.4, 1.0]), scale=st.sampled_from([0.0, 0.3, 1.0]))
def test_predict_and_weigh_is_the_reference(seed, n, rotation, c, scale):
    rng = np.random.default_rng(seed + 1)
    reference = make(seed, n, rotation)
    state = reference.state.copy()
    position = rng.uniform(-1, 1, 3)
    quat = rng.normal(size=4)
    quat /= np.linalg.norm(quat)
    twist = rng.normal(0, 0.2, 6 if rotation else 3)
    reference.rng = np.random.default_rng([seed, 1])
    draw = np.random.default_rng([seed, 1]).random()  # the draw predict makes for its window
    reference.predict(c)
    rows = np.diag(reference._noise_low + (1.0 - c) * reference._noise_span).copy()
    window = noise_window(reference._noise_bank, draw, rows.size * n)
    log_w, raw, sums, scatter = np.empty(n), np.empty(n), np.empty(10), np.empty((4, 4))
    gain_low = np.array([reference.config.a_pos_range[0], reference.config.a_rot_range[0]])
    gain_high = np.array([reference.config.a_pos_range[1], reference.config.a_rot_range[1]])
    compiled.predict_weigh(state, window, rows, gain_low, gain_high, rotation, position,
                           quat if rotation else position, twist, scale, 0.05, 0.15, log_w, raw, sums, scatter)
    np.testing.assert_allclose(state, reference.state, rtol=0, atol=1e-12)
    want = twist_log_likelihood(reference.state, position, quat if rotation else None, twist, scale, 0.05, 0.15)
    np.testing.assert_allclose(log_w, want, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(raw, np.exp(log_w), rtol=1e-15, atol=0)
    np.testing.assert_allclose(sums, state @ raw, rtol=1e-12, atol=1e-300)
    if rotation:
        quats = state[QUAT]
        np.testing.assert_allclose(scatter, (quats * raw) @ quats.T, rtol=1e-12, atol=1e-300)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31), n=st.sampled_from([2, 10, 301]), rate=st.sampled_from([0.0, 0.25, 1.0]),
       total=st.sampled_from([1.0, 3e-50]))
def test_resampling_is_the_reference(seed, n, rate, total):
    rng = np.random.default_rng(seed)
    belief = make(seed, n, True)
    belief.state[0] = np.arange(n)  # tags
    weights = rng.random(n) ** 4
    weights *= total / weights.sum()
    before = belief.state.copy()
    belief.rng = np.random.default_rng([seed, 2])
    count = belief.resample(weights, rate, total)
    u_pointers, u_start = np.random.default_rng([seed, 2]).random(2).tolist()
    out = np.empty_like(before)
    compiled.resample_into(before, weights, total, n - count, u_pointers, belief._candidate_cycle,
                           int(u_start * belief.candidate_columns.shape[1]), out)
    np.testing.assert_array_equal(out, belief.state)


def test_an_update_gives_the_estimate_of_its_own_weights():
    belief = make(3, 400, True)
    rng = np.random.default_rng(4)
    quat = belief.state[QUAT, 0].copy()
    est = belief.update(belief.state[:3, 0] + 0.05, quat, rng.normal(0, 0.05, 6), 0.7)
    weighed, weights = est.weighed_state, belief.weights
    np.testing.assert_allclose(est.action.position, weighed[:3] @ weights, atol=1e-12)
    np.testing.assert_allclose(est.action.a_pos, weighed[A_P] @ weights, atol=1e-12)
    assert est.replenished == round(0.3 * 400)
    assert np.all(np.abs(np.linalg.norm(belief.state[QUAT], axis=0) - 1.0) < 1e-12)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31), spread=st.sampled_from([0.01, 0.3, 1.0]))
def test_the_mean_action_is_the_weighted_mean_with_the_principal_quaternion(seed, spread):
    rng = np.random.default_rng(seed)
    centre = rng.normal(size=4)
    centre /= np.linalg.norm(centre)
    quats = centre + rng.normal(0, spread, (50, 4))
    quats /= np.linalg.norm(quats, axis=1, keepdims=True)
    weights = rng.random(50) * 1e-3
    state = np.vstack((rng.normal(size=(3, 50)), quats.T, rng.uniform(-0.6, -0.4, 50), rng.uniform(-0.9, -0.6, 50),
                       np.ones(50)))
    sums, scatter, out = state @ weights, (quats.T * weights) @ quats, np.empty(13)
    compiled.mean_action_into(sums, scatter, centre, True, POWER_SQUARINGS, -0.75, out)
    total = weights.sum()
    np.testing.assert_allclose(out[:3], state[:3] @ weights / total, atol=1e-12)
    np.testing.assert_allclose(out[3:7], principal_quat(scatter / total, centre), atol=1e-12)
    np.testing.assert_allclose(out[7:], [state[A_P] @ weights / total] * 3 + [state[A_O] @ weights / total] * 3,
                               atol=1e-12)
    compiled.mean_action_into(sums, scatter, centre, False, POWER_SQUARINGS, -0.75, out)
    np.testing.assert_array_equal(out[3:7], centre)
    np.testing.assert_array_equal(out[10:], [-0.75] * 3)
