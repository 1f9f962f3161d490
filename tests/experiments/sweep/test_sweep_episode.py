"""Sweep episodes that failed in the first 500-push, 200-bump sweep (seed 0; docs/sweep.md), run again."""

from dataclasses import replace

from nudgebot.experiments.sweep.cases import CaseConfig, case_by_id
from nudgebot.experiments.sweep.episode import run_case


def test_after_a_bump_that_is_dismissed_the_planned_move_completes():
    # 10.8 N for 0.21 s, mostly down: c fell to 0 and stayed low, the arm sank and the move stalled
    row = run_case(case_by_id(0, "bump-130"))
    assert row["outcome"] == "ok" and row["corrections"] == [], row
    assert row["actions"] == [["move 'box 0'", "succeeded"]] and row["final_error_m"] <= 0.05


def test_a_person_who_let_go_too_early_pushes_again_and_gets_the_intended_action():
    # the person let go before the estimate reached their target: pushing once, the arm went to the
    # action nearest to where the estimate stood (push-168 of seed 0 since the scene loader checks every
    # action: the layouts and routes changed; it was push-195)
    once = run_case(case_by_id(0, "push-168", CaseConfig(repushes=0)))
    assert once["outcome"] == "wrong_target" and once["pushes"] == 1
    again = run_case(case_by_id(0, "push-168"))
    assert again["outcome"] == "corrected" and again["pushes"] >= 2, again
    assert again["corrections"][-1][1] == case_by_id(0, "push-168").intended
    assert again["commit_latency_s"] > 0 and again["final_error_m"] <= 0.05


def test_the_row_names_its_case_and_measures_the_push():
    case = case_by_id(0, "push-1")
    row = run_case(case)
    assert row["case"] == "push-1" and row["layout"]["intended"] == case.intended
    assert row["peak_force_n"] <= case.force_n + 1e-6 and row["impulse_ns"] > 0
    assert 0.0 <= row["angle_deg"] <= 180.0 and abs(sum(v * v for v in row["direction"]) - 1.0) < 1e-3
    rerun = run_case(replace(case))                                   # the same case again: the same row
    assert {k: v for k, v in rerun.items() if k != "episode_wall_s"} == {
        k: v for k, v in row.items() if k != "episode_wall_s"}
