"""Sweep cases come from the seed and the case's id alone, and keep to the ranges the issue sets."""

import numpy as np
import pytest

from nudgebot.errors import NudgebotError
from nudgebot.experiments.sweep.cases import case_by_id, generate_case, generate_cases, parse_case_id


def test_a_case_is_the_same_generated_alone_or_in_a_sweep_and_differs_with_the_seed():
    sweep = generate_cases(3, pushes=3, bumps=2)
    assert [c.case_id for c in sweep] == ["push-0", "push-1", "push-2", "bump-0", "bump-1"]
    assert case_by_id(3, "push-2") == sweep[2] and case_by_id(3, "bump-1") == sweep[4]
    assert generate_cases(3, pushes=3, bumps=0) == sweep[:3]          # more bumps change no push
    assert case_by_id(4, "push-2") != sweep[2]


@pytest.mark.parametrize("index", range(4))
def test_a_push_case_keeps_to_its_ranges(index):
    case = generate_case(0, "push", index)
    xy = np.array([p[:2] for _, _, p in case.objects])                 # (n, 2) m base frame
    gaps = np.linalg.norm(xy[:, None] - xy[None], axis=2) + np.eye(len(xy))
    radius = np.linalg.norm(xy, axis=1)
    assert gaps.min() >= 0.15 - 1e-3 and np.all((radius >= 0.42 - 1e-3) & (radius <= 0.74 + 1e-3))
    assert np.linalg.norm(np.subtract(case.intended_attractor, case.planned_attractor)) >= 0.20
    assert case.intended != case.planned and 8.0 <= case.force_n <= 25.0 and case.onset_s >= 0.2
    assert case.duration_s is None and case.direction is None


@pytest.mark.parametrize("index", range(4))
def test_a_bump_case_is_short_at_most_30_n_in_some_direction(index):
    case = generate_case(0, "bump", index)
    assert case.intended is None and 0.05 <= case.duration_s <= 0.25 and 0.0 < case.force_n <= 30.0
    assert abs(np.linalg.norm(case.direction) - 1.0) < 1e-3


def test_case_ids_are_checked():
    assert parse_case_id("bump-12") == ("bump", 12)
    for bad in ("push", "push-", "pull-3", "push-1a"):
        with pytest.raises(NudgebotError, match="expected an id like push-12"):
            parse_case_id(bad)
