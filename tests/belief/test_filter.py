import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from nudgebot.belief.filter import BeliefConfig, BeliefFilter
from nudgebot.belief.kernels import twist_log_likelihood
from nudgebot.ds import DSAction, DSActionSet, pose_distance_sq
from nudgebot.errors import NudgebotError
from nudgebot.geometry import integrate_quat, orientation_error
from nudgebot.task.actions import DOWN_QUAT as DOWN  # noqa: E402
from nudgebot.task.actions import ActionDictionary, SemanticAction, Verb
from nudgebot.task.scene import kitchen


def make_filter(particles=500, seed=0, holding="cooking pot", **config):
    dictionary = ActionDictionary(kitchen().with_holdings(robot=holding))
    belief = BeliefFilter(BeliefConfig(particles=particles, **config), np.random.default_rng(seed))
    belief.set_candidates(dictionary.arrays)
    return belief, dictionary


def test_weights_sum_to_one_and_estimate_is_finite():
    belief, dictionary = make_filter()
    belief.reset_to(dictionary.to_ds(SemanticAction(Verb.PLACE, "on the counter")))
    rng = np.random.default_rng(1)
    for _ in range(50):
        est = belief.update(rng.uniform(0.2, 0.6, 3), DOWN, rng.normal(0, 0.2, 6), float(rng.uniform()))
        assert belief.weights.sum() == pytest.approx(1.0)
        assert est.mass.sum() == pytest.approx(1.0)
        assert 1.0 <= est.ess <= belief.config.particles + 1e-9
        assert est.ess == pytest.approx(1.0 / float(np.sum(belief.weights ** 2)), rel=1e-9)
        assert np.all(np.isfinite(belief.particles))


finite_or_not = st.floats(allow_nan=True, allow_infinity=True, width=64)
huge = st.floats(allow_nan=False, allow_infinity=False)


@settings(max_examples=300, deadline=None)
@given(st.lists(huge, min_size=6, max_size=6), st.lists(huge, min_size=3, max_size=3), st.floats(0, 1))
def test_no_nan_under_adversarial_observations(twist, position, confidence):
    belief, dictionary = make_filter(particles=200)
    belief.reset_to(dictionary.ds[0])
    before = belief.particles.copy()
    if max(map(abs, position)) > 1e3 or max(map(abs, twist)) > 1e3:
        with pytest.raises(NudgebotError, match="within"):
            belief.update(np.array(position), DOWN, np.array(twist), confidence)
        np.testing.assert_array_equal(belief.particles, before)
        return
    est = belief.update(np.array(position), DOWN, np.array(twist), confidence)
    assert np.all(np.isfinite(belief.weights)) and belief.weights.sum() == pytest.approx(1.0)
    assert np.all(np.isfinite(est.mass)) and np.all(np.isfinite(est.action.position))
    assert np.all(np.isfinite(belief.particles))


@settings(max_examples=300, deadline=None)
@given(st.lists(st.floats(-1e3, 1e3), min_size=6, max_size=6), st.lists(st.floats(-1e3, 1e3), min_size=3, max_size=3))
def test_extreme_but_plausible_observations_give_finite_weights(twist, position):
    belief, dictionary = make_filter(particles=200)
    belief.reset_to(dictionary.ds[0])
    est = belief.update(np.array(position), DOWN, np.array(twist), 0.0)
    assert np.all(np.isfinite(belief.weights)) and belief.weights.sum() == pytest.approx(1.0)
    assert np.all(np.isfinite(est.action.position)) and np.all(np.isfinite(belief.particles))


@settings(max_examples=100, deadline=None)
@given(st.lists(finite_or_not, min_size=6, max_size=6))
@example([0.0, 0.0, 0.0, 0.0, 0.0, float("nan")])  # a NaN after numbers: max() of the magnitudes skips it
def test_non_finite_observation_rejected_and_state_untouched(twist):
    if np.all(np.isfinite(twist)):
        return
    belief, dictionary = make_filter(particles=100)
    belief.reset_to(dictionary.ds[0])
    before = belief.particles.copy()
    with pytest.raises(NudgebotError, match="finite"):
        belief.update(np.array([0.4, 0.0, 0.3]), DOWN, np.array(twist), 0.5)
    np.testing.assert_array_equal(belief.particles, before)


def test_bad_pose_rejected_and_state_untouched():
    belief, dictionary = make_filter(particles=100)
    belief.reset_to(dictionary.ds[0])
    before = belief.particles.copy()
    for position, quat in (([np.nan, 0, 0], DOWN), ([0.4, 0, np.nan], DOWN), ([0.4, 0, 0.3], [0, 3.0, 0, 0]),
                           ([0.4, 0, 0.3], [0, 0, 0, 0])):
        with pytest.raises(NudgebotError):
            belief.update(np.array(position), np.array(quat), np.zeros(6), 0.5)
    with pytest.raises(NudgebotError, match="confidence"):
        belief.update(np.array([0.4, 0, 0.3]), DOWN, np.zeros(6), 1.5)
    np.testing.assert_array_equal(belief.particles, before)


def simulate_toward(belief, target: DSAction, start, steps=150, confidence=0.3, dt=0.01):
    """Feed the filter the twists the target DS generates along its own trajectory."""
    p, q = np.array(start, dtype=float), DOWN.copy()
    est = None
    for _ in range(steps):
        twist = target.velocity(p, q)
        est = belief.update(p, q, twist, confidence)
        p = p + dt * twist[:3]
        q = integrate_quat(q, twist[3:], dt)
    return est


def test_converges_to_the_attractor_that_generated_the_observations():
    belief, dictionary = make_filter(particles=1000)
    planned = SemanticAction(Verb.PLACE, "on the counter")
    intended = SemanticAction(Verb.PLACE, "on the stove")
    belief.reset_to(dictionary.to_ds(planned))
    est = simulate_toward(belief, dictionary.to_ds(intended), start=[0.55, -0.1, 0.25])
    mass = dictionary.mass_per_object(est.mass)
    assert max(mass, key=mass.get) == "on the stove"
    assert mass["on the stove"] > 0.5
    assert dictionary.correction_target(est.action.position, est.action.orientation, planned) == intended
    assert np.linalg.norm(est.action.position - dictionary.to_ds(intended).position) < 0.05


def test_replenishment_fraction_equals_one_minus_confidence():
    belief, dictionary = make_filter(particles=1000)
    for c in (0.0, 0.1, 0.25, 0.5, 0.9, 1.0):
        belief.reset_to(dictionary.ds[0])
        est = belief.update(np.array([0.5, 0, 0.3]), DOWN, np.zeros(6), c)
        assert est.replenished == round((1 - c) * 1000)
        assert est.resample_rate == pytest.approx(1 - c)
    # at c = 0 every particle is fresh, spread evenly over the candidates: ⌊N/K⌋ or ⌈N/K⌉ each
    candidates = belief.candidate_columns  # (10, K) as set_candidates stored them
    k = candidates.shape[1]
    belief.reset_to(dictionary.ds[0])
    belief.update(np.array([0.5, 0, 0.3]), DOWN, np.zeros(6), 0.0)
    match = np.all(belief.state.T[:, None, :] == candidates.T[None, :, :], axis=2)  # (N, K)
    assert np.all(match.sum(axis=1) >= 1)  # every particle is a candidate
    per_candidate = match[:, np.unique(candidates, axis=1, return_index=True)[1]].sum(axis=0)
    assert per_candidate.sum() == 1000
    assert set(per_candidate.tolist()) <= {1000 // k, -(-1000 // k)}


def test_all_particles_far_from_observation_recovers_through_replenishment():
    belief, dictionary = make_filter(particles=500)
    far = DSAction.from_scalar_gains([5.0, 5.0, 5.0], DOWN)  # nowhere near any candidate
    belief.reset_to(far)
    intended = dictionary.to_ds(SemanticAction(Verb.PLACE, "on the stove"))
    est = simulate_toward(belief, intended, start=[0.55, -0.1, 0.25], steps=100, confidence=0.2)
    assert np.all(np.isfinite(belief.particles))
    assert dictionary.mass_per_object(est.mass)["on the stove"] > 0.5


def test_reset_to_replaces_every_particle():
    belief, dictionary = make_filter(particles=300)
    belief.update(np.array([0.5, 0, 0.3]), DOWN, np.ones(6), 0.0)
    action = dictionary.ds[3]
    belief.reset_to(action)
    np.testing.assert_array_equal(belief.position, np.tile(action.position, (300, 1)))
    np.testing.assert_array_equal(belief.orientation, np.tile(action.orientation, (300, 1)))
    assert belief.effective_sample_size() == pytest.approx(300)


def test_full_confidence_keeps_the_planned_action():
    belief, dictionary = make_filter(particles=500)
    planned = dictionary.to_ds(SemanticAction(Verb.PLACE, "on the counter"))
    belief.reset_to(planned)
    est = simulate_toward(belief, planned, start=[0.5, 0.1, 0.3], steps=100, confidence=1.0)
    assert est.replenished == 0
    assert np.linalg.norm(est.action.position - planned.position) < 0.02
    assert dictionary.mass_per_object(est.mass)["on the counter"] > 0.95


def test_hand_intent_filter_with_position_only_observations():
    scene = kitchen()
    names = [o.name for o in scene.objects]
    targets = np.array([o.position for o in scene.objects])
    candidates = DSActionSet(targets, np.tile([1.0, 0, 0, 0], (len(names), 1)), np.full(len(names), -0.5),
                             np.full(len(names), -0.75))
    belief = BeliefFilter(BeliefConfig(particles=500, observe_rotation=False), np.random.default_rng(3))
    belief.set_candidates(candidates)
    hand = np.array([0.0, 0.3, 0.3])
    beans = targets[names.index("beans")]
    for _ in range(60):
        velocity = 0.8 * (beans - hand)  # a hand reaching for the beans, not a DS of the filter's gains
        est = belief.update(hand, None, velocity, 0.7)
        hand = hand + 0.01 * velocity
    assert names[int(np.argmax(est.mass))] == "beans"
    assert est.mass[names.index("beans")] > 0.5


def test_requires_candidates_and_an_explicit_generator():
    belief = BeliefFilter(BeliefConfig(particles=10), np.random.default_rng(0))
    with pytest.raises(NudgebotError, match="set_candidates"):
        belief.update(np.zeros(3), DOWN, np.zeros(6), 1.0)
    with pytest.raises(NudgebotError, match="Generator"):
        BeliefFilter(BeliefConfig(), np.random.RandomState(0))
    with pytest.raises(NudgebotError, match="particles"):
        BeliefConfig(particles=1)


def test_same_seed_same_result():
    results = []
    for _ in range(2):
        belief, dictionary = make_filter(particles=200, seed=7)
        belief.reset_to(dictionary.ds[0])
        results.append(simulate_toward(belief, dictionary.ds[2], start=[0.5, 0, 0.3], steps=20).action.position)
    np.testing.assert_array_equal(results[0], results[1])


@pytest.mark.parametrize("confidence", [0.0, 0.5, 1.0])
def test_process_noise_has_the_configured_mean_and_spread(confidence):
    """One predict step: per-row increments have mean 0 and std low + (1 − c)(high − low)."""
    belief, dictionary = make_filter(particles=20_000, seed=11)
    cfg = belief.config
    middle = DSAction.from_scalar_gains([0.5, 0.0, 0.3], DOWN, np.mean(cfg.a_pos_range), np.mean(cfg.a_rot_range))
    belief.reset_to(middle)  # gains mid-range: the clip never bites
    before = belief.particles.copy()
    belief.predict(confidence)
    after = belief.particles
    n = cfg.particles

    def expected(pair):
        return pair[0] + (1.0 - confidence) * (pair[1] - pair[0])

    for rows, pair in (((0, 1, 2), cfg.noise_goal_pos_m), ((7,), cfg.noise_a_pos), ((8,), cfg.noise_a_rot)):
        step = after[:, rows] - before[:, rows]
        sigma = expected(pair)
        assert np.all(np.abs(step.mean(axis=0)) < 5 * sigma / np.sqrt(n))
        np.testing.assert_allclose(step.std(axis=0), sigma, rtol=5 * np.sqrt(0.5 / n))
    # the orientation moves by a rotation δθ ~ N(0, σ² I₃) (to first order), and stays unit
    np.testing.assert_allclose(np.linalg.norm(after[:, 3:7], axis=1), 1.0, atol=1e-12)
    rotvec = orientation_error(after[:, 3:7], before[:, 3:7])  # (N, 3)
    sigma = expected(cfg.noise_goal_rot_rad)
    assert np.all(np.abs(rotvec.mean(axis=0)) < 5 * sigma / np.sqrt(n))
    np.testing.assert_allclose(rotvec.std(axis=0), sigma, rtol=5 * np.sqrt(0.5 / n) + 1e-3)


def test_position_only_process_noise_leaves_orientation_and_rotation_gain_alone():
    cfg = BeliefConfig(particles=20_000, observe_rotation=False)
    belief = BeliefFilter(cfg, np.random.default_rng(12))
    belief.reset_to(DSAction.from_scalar_gains([0.1, 0.2, 0.3], DOWN, np.mean(cfg.a_pos_range), np.mean(cfg.a_rot_range)))
    before = belief.particles.copy()
    belief.predict(0.0)
    after = belief.particles
    np.testing.assert_array_equal(after[:, 3:7], before[:, 3:7])
    np.testing.assert_array_equal(after[:, 8], before[:, 8])
    step = after[:, :3] - before[:, :3]
    np.testing.assert_allclose(step.std(axis=0), belief.config.noise_goal_pos_m[1], rtol=0.03)
    np.testing.assert_allclose((after[:, 7] - before[:, 7]).std(), belief.config.noise_a_pos[1], rtol=0.03)


def test_resampling_counts_follow_the_weights_and_replenishment_fills_round_rate_n():
    """Systematic resampling of N − m: each particle is copied floor or ceil of (N − m)·wᵢ times."""
    belief, dictionary = make_filter(particles=1000, seed=13)
    rng = np.random.default_rng(14)
    n = belief.config.particles
    for rate in (0.0, 0.3):
        belief.state[:] = belief.state[:, :1]
        belief.state[0] = np.arange(n)  # tag each particle by its x
        weights = rng.random(n) ** 4
        weights /= weights.sum()
        replaced = belief.resample(weights, rate)
        assert replaced == round(rate * n)
        tags = belief.state[0]
        fresh = ~np.isin(tags, np.arange(n))
        assert fresh.sum() == replaced
        counts = np.bincount(tags[~fresh].astype(int), minlength=n)
        # every ancestor keeps ⌊(N − m) wᵢ⌋ or ⌈(N − m) wᵢ⌉ copies
        assert counts.sum() == n - replaced
        assert np.all(np.abs(counts - (n - replaced) * weights) < 1.0 + 1e-9)


def test_weights_when_every_particle_is_far_are_the_normalised_likelihood():
    """exp(log w) underflows for every particle: the weights come from the shifted log-likelihood."""
    belief, dictionary = make_filter(particles=200)
    belief.reset_to(DSAction.from_scalar_gains([5.0, 5.0, 5.0], DOWN))
    position, twist = np.array([0.5, 0.0, 0.3]), np.array([0.5, -0.5, 0.2, 0.0, 0.0, 0.0])
    est = belief.update(position, DOWN, twist, 1.0)
    weighed, weights = est.weighed_state, belief.weights  # the particles as weighed (after the prediction)
    log_w = twist_log_likelihood(weighed, position, DOWN, twist, 1.0, belief.config.sigma_trans_m_s,
                                 belief.config.sigma_rot_rad_s)
    assert log_w.max() < -1000.0  # exp() of every one is 0
    want = np.exp(log_w - log_w.max())
    # the filter's compiled pass computes ‖v − vᵢ‖² directly, the reference in closed form: at |log w| ~ 1e4
    # the two agree to ~1e-12 absolute, so the weights to ~1e-11 relative
    np.testing.assert_allclose(weights, want / want.sum(), rtol=1e-9)
    assert weights.sum() == pytest.approx(1.0) and np.all(np.isfinite(est.action.position))


def test_resampling_keeps_n_minus_m_when_rounding_lifts_a_cumulative_weight_above_one():
    """Cᵢ > 1 before the last particle (rounding, with a tiny offset u) would give a negative count:
    the guarded path clamps and still keeps exactly N − m survivors, none from after the overshoot."""
    belief, dictionary = make_filter(particles=100, seed=15)
    n = belief.config.particles
    belief.state[0] = np.arange(n)  # tag each particle by its x
    weights = np.zeros(n)
    weights[:2] = 0.75  # C₁ = 1.5: far past any rounding, so the guard runs whatever u is drawn
    replaced = belief.resample(weights, 0.2)
    tags = belief.state[0, :n - replaced]
    assert belief.state.shape == (10, n) and replaced == round(0.2 * n)
    assert set(np.unique(tags)) <= {0.0, 1.0}


def test_an_estimates_mass_is_binned_on_its_own_updates_candidates():
    """The mass is made when first read; new candidates set before that do not change its bins."""
    early, dictionary = make_filter(particles=300, seed=16)
    late, _ = make_filter(particles=300, seed=16)
    observation = (np.array([0.5, 0.0, 0.3]), DOWN, np.array([0.05, 0.0, 0.0, 0.0, 0.0, 0.0]), 0.5)
    for belief in (early, late):
        belief.reset_to(dictionary.ds[0])
    read_at_once = early.update(*observation).mass
    read_later = late.update(*observation)
    arrays = dictionary.arrays
    late.set_candidates(DSActionSet(arrays.position[:2], arrays.orientation[:2], arrays.a_pos[:2], arrays.a_rot[:2]))
    assert len(read_at_once) == len(dictionary.ds) > 2
    np.testing.assert_array_equal(read_later.mass, read_at_once)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), observe_rotation=st.booleans(), c=st.floats(0.0, 1.0))
def test_mass_sums_the_weights_of_the_particles_nearest_each_candidate(seed, observe_rotation, c):
    """The mass read-out against the plain argmin of pose_distance_sq over particles × candidates."""
    belief, dictionary = make_filter(particles=150, seed=seed % 1000, observe_rotation=observe_rotation)
    rng = np.random.default_rng(seed)
    belief.reset_to(dictionary.ds[int(rng.integers(len(dictionary.ds)))])
    position = rng.uniform(0.2, 0.6, 3)
    twist = rng.normal(0.0, 0.2, 6 if observe_rotation else 3)
    est = belief.update(position, DOWN if observe_rotation else None, twist, c)
    weighed, weights = est.weighed_state, belief.weights
    cand = belief.candidates
    weight = belief.config.rotation_weight_m_per_rad if observe_rotation else 0.0
    distance = pose_distance_sq(weighed[0:3].T[:, None], weighed[3:7].T[:, None], cand.position[None],
                                cand.orientation[None], weight)  # (N, K)
    want = np.bincount(distance.argmin(axis=1), weights=weights, minlength=len(cand.position))
    np.testing.assert_allclose(est.mass, want, rtol=1e-12, atol=1e-15)
    assert est.mass.sum() == pytest.approx(1.0)


@pytest.mark.parametrize("observe_rotation", [False, True])
def test_weights_too_small_to_square_still_give_a_finite_ess(observe_rotation):
    """The best weight near e^-400 ≈ 2e-174: the total is a normal float but every w̃ᵢ² underflows to 0,
    so the ESS total² / Σ w̃ᵢ² needs the log-space normalisation too."""
    belief, dictionary = make_filter(particles=200, seed=3, observe_rotation=observe_rotation)
    belief.reset_to(dictionary.ds[0])
    position = np.array([0.5, 0.0, 0.3])
    orientation = DOWN if observe_rotation else None
    direction = np.array([1.0, 0.0, 0.0, 0.0, 0.0, 0.0][:6 if observe_rotation else 3])

    def best_log_w(speed):
        return twist_log_likelihood(belief.state, position, orientation, speed * direction, 1.0,
                                    belief.config.sigma_trans_m_s, belief.config.sigma_rot_rad_s).max()

    low, high = 0.0, 100.0  # m/s: bisect the speed at which the best particle's log w is -400
    for _ in range(60):
        low, high = ((low + high) / 2, high) if best_log_w((low + high) / 2) > -400.0 else (low, (low + high) / 2)
    assert -410.0 < best_log_w(low) < -390.0
    est = belief.update(position, orientation, low * direction, 1.0)
    weights = belief.weights  # (N,) the normalised weights of this weighing
    assert np.all(np.isfinite(weights)) and np.all(weights >= 0.0)
    assert belief.weights.sum() == pytest.approx(1.0) and np.all(np.isfinite(est.mass))
    # the ESS the weights imply, from the normalised weights (whose squares do not underflow)
    assert est.ess == pytest.approx(1.0 / float(np.sum(weights ** 2)), rel=1e-9)
    assert 1.0 <= est.ess <= 200.0


@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(-2.0, 2.0), min_size=12, max_size=12), st.lists(st.floats(-2.0, 2.0), min_size=12, max_size=12),
       st.booleans(), st.integers(0, 2**32 - 1))
def test_moving_the_candidates_equals_setting_them_at_the_new_positions(before, after, rotation, seed):
    k = 4
    quats = np.tile([0.0, 1.0, 0.0, 0.0], (k, 1))
    a_pos, a_rot = np.linspace(-0.3, -2.0, k), np.linspace(-0.4, -1.5, k)
    config = BeliefConfig(particles=64, observe_rotation=rotation)
    moved, fresh = (BeliefFilter(config, np.random.default_rng(seed)) for _ in range(2))
    moved.set_candidates(DSActionSet(np.reshape(before, (k, 3)), quats, a_pos, a_rot))
    moved.move_candidates(np.reshape(after, (k, 3)))
    fresh.set_candidates(DSActionSet(np.reshape(after, (k, 3)), quats, a_pos, a_rot))
    for got, want in zip(moved.candidates, fresh.candidates):
        assert np.array_equal(got, want)
    for belief in (moved, fresh):
        belief.reset_to(DSAction([0.1, 0.2, 0.3], [0.0, 1.0, 0.0, 0.0]))
    observation = ([0.1, 0.2, 0.3], [0.0, 1.0, 0.0, 0.0] if rotation else None, [0.05, -0.02, 0.01] + [0.0] * 3 * rotation)
    for _ in range(3):
        a, b = moved.update(*observation, 0.3), fresh.update(*observation, 0.3)
        assert np.array_equal(a.mass, b.mass) and np.array_equal(a.action.position, b.action.position)


def test_moving_the_candidates_needs_finite_positions_of_the_candidates_set():
    belief = BeliefFilter(BeliefConfig(particles=16), np.random.default_rng(0))
    with pytest.raises(NudgebotError):
        belief.move_candidates(np.zeros((2, 3)))  # none set yet
    belief.set_candidates(DSActionSet(np.zeros((2, 3)), np.tile([1.0, 0.0, 0.0, 0.0], (2, 1)), [-0.5] * 2, [-0.5] * 2))
    for bad in (np.zeros((3, 3)), np.array([[0.0, 0.0, np.nan], [0.0, 0.0, 0.0]])):
        with pytest.raises(NudgebotError):
            belief.move_candidates(bad)
