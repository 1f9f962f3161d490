"""The belief benchmark's pfilter model: its whole-array observation against the per-particle reference."""

import math

import numpy as np
import pytest

from nudgebot.bench.belief import bench_belief, make_pfilter, observe_twists
from nudgebot.errors import NudgebotError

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
    assert figures["particles"] == 50
    rates = ("nudgebot_hz", "pfilter_hz", "pfilter_per_particle_hz")
    for key in rates + ("ratio", "ratio_vs_per_particle"):
        assert math.isfinite(figures[key]) and figures[key] > 0, key
    ours = figures["nudgebot_hz"]
    # each ratio is of the unrounded rates, rounded: within its rounding plus the rates' (0.05, 0.005 Hz)
    for ratio, theirs, ratio_rounding, rate_rounding in ((figures["ratio"], figures["pfilter_hz"], 0.005, 0.05),
                                                          (figures["ratio_vs_per_particle"],
                                                           figures["pfilter_per_particle_hz"], 0.05, 0.005)):
        slack = ratio_rounding + 1.01 * (ours / theirs) * (0.05 / ours + rate_rounding / theirs)
        assert abs(ratio - ours / theirs) <= slack
    assert "whole-array" in figures["pfilter_callbacks"] and "replenishment" in figures["model"]


def test_bad_particle_counts_are_refused():
    with pytest.raises(NudgebotError, match="--particles expected >= 2"):
        bench_belief(1, seconds=0.01)
