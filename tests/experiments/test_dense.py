"""Generated dense kitchens (issue 21), a few seeds; tools/dense_sweep.py runs many for the figures."""

import numpy as np
import pytest

from nudgebot.experiments.dense import DenseLayoutConfig, dense_scene, no_person_trial, push_pair, push_trial
from nudgebot.robot.reach import reachable
from nudgebot.task.actions import ActionDictionary, Verb


@pytest.mark.parametrize("seed", range(6))
def test_generated_layouts_are_dense_clusters_of_20_to_40_objects(seed):
    config = DenseLayoutConfig()
    scene = dense_scene(np.random.default_rng(seed), config)
    xy = np.array([o.position[:2] for o in scene.objects])  # (n, 2) m
    gaps = np.linalg.norm(xy[:, None] - xy[None], axis=2) + np.eye(len(xy)) * 10.0
    assert 20 <= len(xy) <= 40
    assert gaps.min() >= config.min_gap_m - 1e-3                  # 9 cm apart at least
    assert np.all(gaps.min(axis=1) <= config.max_gap_m + 1e-3)    # each within 12 cm of another
    assert {o.category for o in scene.objects} == {"A", "B", "C"}


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1])
def test_with_nobody_there_every_action_completes_without_an_interaction(seed):
    result = no_person_trial(seed)
    assert result.planned >= 3
    assert result.completed == result.planned, result
    assert result.corrections == () and result.interactions == 0 and result.stalls == 0


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_push_toward_a_neighbour_10_to_15_cm_away_is_corrected_to_it_and_the_corrected_action_completes(seed):
    result = push_trial(seed)
    assert result is not None
    assert [to for _, to in result.corrections] == [f"move '{result.pushed_to}'"], result
    assert result.corrected_completed and result.completed == 1


def test_the_pushed_to_neighbour_is_10_to_15_cm_from_the_planned_attractor_and_both_are_offered():
    scene = dense_scene(np.random.default_rng(0))
    planned, target = push_pair(scene, np.random.default_rng(1))
    dictionary = ActionDictionary(scene, reachable=reachable)
    moves = {a.item: ds.position for a, ds in zip(dictionary.semantic, dictionary.ds) if a.verb is Verb.MOVE}
    assert 0.10 <= np.linalg.norm(moves[planned] - moves[target]) <= 0.15
