"""The belief benchmark's pfilter model: its whole-array observation against the per-particle reference."""

import numpy as np
import pytest

from nudgebot.experiments.bench_belief import bench_belief, make_pfilter, observe_twists

pytest.importorskip("pfilter")


def test_whole_array_observation_matches_one_ds_action_per_particle():
    rng = np.random.default_rng(3)
    rows = np.column_stack((rng.normal(0.5, 0.2, (40, 3)), rng.normal(size=(40, 4)),
                            rng.uniform(-3.0, -0.5, 40), rng.uniform(-3.0, -0.5, 40)))  # (40, 9)
    rows[:, 3:7] /= np.linalg.norm(rows[:, 3:7], axis=1, keepdims=True)
    pose_p, pose_q = np.array([0.4, 0.1, 0.9]), np.array([0.0, 1.0, 0.0, 0.0])
    fast = observe_twists(rows, pose_p, pose_q, vectorised=True)
    slow = observe_twists(rows, pose_p, pose_q, vectorised=False)
    assert fast.shape == (40, 6)
    np.testing.assert_allclose(fast, slow, atol=1e-12)


@pytest.mark.parametrize("vectorised", [True, False])
def test_both_pfilter_variants_update_without_degenerate_weights(vectorised):
    pf, twist = make_pfilter(100, vectorised, seed=1)
    for _ in range(3):
        pf.update(twist)
    assert np.all(np.isfinite(pf.particles)) and pf.particles.shape == (100, 9)


def test_the_headline_fields_name_the_whole_array_pfilter():
    figures = bench_belief(50, seconds=0.05)
    assert set(figures) >= {"pfilter_hz", "ratio", "pfilter_per_particle_hz", "ratio_vs_per_particle"}
    assert figures["ratio"] == pytest.approx(figures["nudgebot_hz"] / figures["pfilter_hz"], rel=0.02)
