"""Sweep episodes that failed in the first 500-push, 200-bump sweep (seed 0; docs/sweep.md), run again,
and what every row's outcome must agree with."""

from dataclasses import replace
from functools import cache

import pytest

from nudgebot.experiments.sweep.cases import CaseConfig, case_by_id
from nudgebot.experiments.sweep.episode import FINAL_ERROR_M, run_case

# (case id, repushes or None for the default): bump-130 and push-195 failed once; push-1 is the first push
RUNS = [("bump-130", None), ("push-195", 0), ("push-195", None), ("push-1", None)]


@cache
def row_of(case_text: str, repushes: int | None) -> tuple:
    case = case_by_id(0, case_text) if repushes is None else case_by_id(0, case_text, CaseConfig(repushes=repushes))
    return case, run_case(case)


def test_after_a_bump_that_is_dismissed_the_planned_move_completes():
    # 10.8 N for 0.21 s, mostly down: c fell to 0 and stayed low, the arm sank and the move stalled
    _, row = row_of("bump-130", None)
    assert row["outcome"] == "ok" and row["corrections"] == [], row
    assert row["actions"] == [["move 'box 0'", "succeeded"]] and row["final_error_m"] <= 0.05


@pytest.mark.parametrize(("case_text", "repushes"), RUNS, ids=[f"{c}-{r}" for c, r in RUNS])
def test_the_outcome_agrees_with_the_rows_own_fields(case_text, repushes):
    """The outcome as the row's corrections, actions and final error imply it (episode.py's rules),
    whichever outcome the case had: no pinned result."""
    case, row = row_of(case_text, repushes)
    outcome, corrections, actions = row["outcome"], row["corrections"], row["actions"]
    last_to = corrections[-1][1] if corrections else None
    assert row["pushes"] <= 1 + case.repushes                    # a person pushes again at most repushes times
    assert (row["peak_force_n"] is None) == (row["pushes"] == 0)
    if case.kind == "bump":
        assert outcome in {"ok", "false_correction", "incomplete"}
        assert (outcome == "false_correction") == bool(corrections)
        if outcome == "ok":
            assert [case.planned, "succeeded"] in actions and row["final_error_m"] <= FINAL_ERROR_M
        return
    assert outcome in {"corrected", "wrong_target", "missed", "incomplete"}
    assert (outcome == "missed") == (not corrections)
    assert (outcome == "wrong_target") == (bool(corrections) and last_to != case.intended)
    if outcome == "corrected":
        assert [case.intended, "succeeded"] in actions and row["final_error_m"] <= FINAL_ERROR_M
    # after a push, a commit latency exists exactly when some correction went to the intended action
    if row["pushes"]:
        assert (row["commit_latency_s"] is not None) == any(to == case.intended for _, to in corrections)
    if row["commit_latency_s"] is not None:
        assert row["commit_latency_s"] >= 0.0


def test_a_person_who_let_go_too_early_pushes_again_and_gets_the_intended_action():
    # pushed against the motion, let go once the arm headed their way; a person who may push again
    # does so until the arm goes where they want
    again_case, again = row_of("push-195", None)
    assert again["outcome"] == "corrected", again
    assert again["corrections"][-1][1] == again_case.intended
    assert again["commit_latency_s"] > 0 and again["final_error_m"] <= 0.05


def test_the_row_names_its_case_and_measures_the_push():
    case, row = row_of("push-1", None)
    assert row["case"] == "push-1" and row["layout"]["intended"] == case.intended
    assert row["peak_force_n"] <= case.force_n + 1e-6 and row["impulse_ns"] > 0
    assert 0.0 <= row["angle_deg"] <= 180.0 and abs(sum(v * v for v in row["direction"]) - 1.0) < 1e-3
    rerun = run_case(replace(case))                                   # the same case again: the same row
    assert {k: v for k, v in rerun.items() if k != "episode_wall_s"} == {
        k: v for k, v in row.items() if k != "episode_wall_s"}
