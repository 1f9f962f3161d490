"""A sweep's figures and report from its rows (made up here: no simulation)."""

from nudgebot.experiments.sweep.aggregate import percentiles, summarize_rows
from nudgebot.experiments.sweep.engine import EngineInfo
from nudgebot.experiments.sweep.report import write_report


def _row(case, outcome, force=10.0, angle=30.0, mass=0.2, commit=1.5, wall=2.0):
    kind = case.split("-")[0]
    return {"case": case, "kind": kind, "outcome": outcome, "force_n": force, "angle_deg": angle,
            "mass_latency_s": mass, "commit_latency_s": commit, "case_wall_s": wall, "final_error_m": 0.02,
            "corrections": [], "actions": [],
            "layout": {"planned": "move 'box 0'", "planned_attractor": [0.5, 0.1, 0.3],
                       "intended": "move 'spot 1'" if kind == "push" else None,
                       "intended_attractor": [0.5, -0.2, 0.3] if kind == "push" else None}}


ROWS = [_row("push-0", "corrected", 9.0, 20.0, 0.1, 1.0), _row("push-1", "corrected", 24.0, 100.0, 0.3, 2.0),
        _row("push-2", "wrong_target"), _row("push-3", "missed"), _row("bump-0", "ok"),
        _row("bump-1", "false_correction"),
        {"case": "push-4", "kind": "push", "outcome": "error", "error": "RuntimeError: boom", "case_wall_s": 0.5}]


def test_the_summary_counts_outcomes_and_takes_latencies_of_corrected_pushes_only():
    summary = summarize_rows(ROWS, total=9, info=EngineInfo("ray", 2, startup_s=1.0), wall_time_s=6.0)
    assert (summary["pushes"], summary["corrected"], summary["wrong_target"], summary["missed"]) == (5, 2, 1, 1)
    assert summary["success_rate"] == 0.4 and summary["errors"] == 1
    assert summary["bumps"] == 2 and summary["false_corrections"] == 1
    assert summary["commit_latency_s"]["p50"] == 1.5 and summary["commit_latency_s"]["max"] == 2.0
    assert summary["failing"] == ["bump-1", "push-2", "push-3", "push-4"]
    assert summary["cases_done"] == 7 and summary["cases_total"] == 9
    # 2 workers × 5 s after startup, less 12.5 s of cases, over 7 cases
    assert summary["overhead_per_case_s"] == round((2 * 5.0 - 12.5) / 7, 3)


def test_percentiles_of_nothing_are_none():
    assert percentiles([]) == {"p50": None, "p90": None, "p95": None, "p99": None, "max": None}


def test_the_report_has_its_figures_and_names_the_failing_cases(tmp_path):
    summary = summarize_rows(ROWS, total=7, info=EngineInfo("serial", 1), wall_time_s=5.0)
    text = write_report(summary, ROWS, tmp_path).read_text()
    for name in ("force.png", "angle.png", "latency.png", "failures.png"):
        assert (tmp_path / name).stat().st_size > 1000 and f"({name})" in text
    failing = text.split("## Failing cases", 1)[1]
    assert all(f"| {case} |" in failing for case in ("push-2", "push-3", "push-4", "bump-1"))
    assert "| push-0 |" not in failing and "RuntimeError: boom" in failing
