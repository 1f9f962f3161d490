"""Randomized FR3 trials: the cases as generated, and one push and one quiet case end to end on franky-sim."""

from __future__ import annotations

import contextlib
import math

import numpy as np
import pytest

from nudgebot.experiments.fr3_trials import fr3_case, run_fr3_case, summarize_fr3
from nudgebot.robot.franka.reach import why_fr3_unreachable
from nudgebot.task.actions import Verb, attractor_pose


@pytest.mark.parametrize("kind", ["push", "quiet"])
@pytest.mark.parametrize("index", range(12))
def test_every_case_is_a_reachable_spaced_layout_and_comes_from_its_id_alone(kind, index):
    case = fr3_case(kind, index, seed=3)
    assert case == fr3_case(kind, index, seed=3)
    places = case["places"]
    assert 3 <= len(places) <= 4
    assert all(math.dist(p, q) >= 0.15 for i, p in enumerate(places) for q in places[:i])
    for p in places:
        assert 0.35 <= math.hypot(p[0], p[1]) <= 0.62
        assert all(why_fr3_unreachable(attractor_pose(v, np.array(p))[0]) is None for v in (Verb.MOVE, Verb.PLACE))
    if kind == "push":
        planned = attractor_pose(Verb.PLACE, np.array(places[0]))[0]
        assert np.linalg.norm(np.array(case["aim"]) - planned) >= 0.2
        assert 8.0 <= case["force_n"] <= 20.0 and 0.5 <= case["onset_s"] <= 1.5
        assert case["target"] != "place 'place 0'"


def test_the_summary_counts_outcomes_and_latencies():
    rows = [{"case": "push-0", "outcome": "corrected", "mass_after_onset_s": 0.4, "commit_after_onset_s": 1.2},
            {"case": "push-1", "outcome": "missed", "mass_after_onset_s": None, "commit_after_onset_s": None},
            {"case": "quiet-0", "outcome": "ok"}, {"case": "quiet-1", "outcome": "disturbed"}]
    summary = summarize_fr3(rows)
    assert (summary["pushes"], summary["corrected"], summary["quiet"], summary["undisturbed"]) == (2, 1, 2, 1)
    assert summary["commit_after_onset_s"] == {"median": 1.2, "max": 1.2, "n": 1}


@pytest.mark.slow
def test_a_push_case_and_a_quiet_case_pass_on_franky_sim_with_friction(start_franka_server, fr3_calibration):
    @contextlib.contextmanager
    def server(extra):
        if extra:  # the guide's arguments: --guide-to X Y Z --force N --onset S
            aim, force, onset = [float(v) for v in extra[1:4]], float(extra[5]), float(extra[7])
            yield start_franka_server(guide_to=aim, force_n=force, onset_s=onset).host
        else:
            yield start_franka_server().host

    # the tool's verdicts, not a seeded outcome: a push is taken for a correction to another place (the rate
    # at which it is the led-to one is what tools/fr3_trials.py measures); nobody there is no interaction
    push = run_fr3_case(fr3_case("push", 1), server, fr3_calibration)
    quiet = run_fr3_case(fr3_case("quiet", 0), server, fr3_calibration)
    assert push["outcome"] in ("corrected", "wrong_target") and push["interactions"] >= 1, push
    assert push["corrections"] and push["corrections"][-1] != "place 'place 0'"
    assert push["mass_after_onset_s"] is not None or push["outcome"] == "wrong_target"
    assert quiet["outcome"] == "ok" and quiet["interactions"] == 0, quiet
