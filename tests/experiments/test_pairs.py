"""Random pairs of reachable targets, nobody there: every transition completes in a time bounded by the
length of its way, without a stall or a self-started interaction, the hand on its DS (docs/design.md
"From any reachable pose to any reachable pose"; tools/pair_sweep.py runs 200)."""

import numpy as np
import pytest

from nudgebot.experiments.pairs import PairSampling, run_chain, sample_targets, time_bound_s, way_length, where
from nudgebot.robot.reach import why_unreachable
from nudgebot.session.correction import CorrectionConfig
from nudgebot.task.actions import DOWN_QUAT


def check(transitions) -> None:
    threshold = CorrectionConfig().high
    for t in transitions:
        assert t.outcome == "succeeded" and not t.stalled and t.interactions == 0, t
        assert t.duration_s <= time_bound_s(t.way_m), t
        assert t.peak_error_m_s <= 0.05 and t.min_confidence >= threshold, t


def test_sampled_targets_are_reachable_apart_and_all_round_the_base():
    targets = sample_targets(np.random.default_rng(3), 40)
    assert all(why_unreachable(t, DOWN_QUAT) is None for t in targets)
    assert np.linalg.norm(np.diff(targets, axis=0), axis=1).min() >= PairSampling().min_step_m
    kinds = {where(t).split()[0] for t in targets} | {where(t).split()[1] for t in targets}
    assert kinds == {"behind", "beside", "front", "high", "low"}


def test_the_way_is_the_straight_line_without_vias_and_longer_with_them():
    assert way_length((0, 0, 0), np.zeros((0, 3)), (0.3, 0.4, 0.0)) == pytest.approx(0.5)
    assert way_length((0, 0, 0), np.array([[0.3, 0.0, 0.0]]), (0.3, 0.4, 0.0)) == pytest.approx(0.7)


@pytest.mark.slow  # a minute of closed loop: CI runs it with everything else
def test_twenty_random_pairs_complete_on_their_ds_with_nobody_there():
    transitions = run_chain(sample_targets(np.random.default_rng(0), 20), seed=0)
    assert len(transitions) == 20
    check(transitions)
    assert any(t.vias for t in transitions)  # some by a route round the base


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_sixty_more_random_pairs_complete_on_their_ds_with_nobody_there(seed):
    transitions = run_chain(sample_targets(np.random.default_rng(seed), 20), seed=seed)
    assert len(transitions) == 20
    check(transitions)
