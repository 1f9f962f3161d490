"""Sweeps on a small local Ray instance (two CPUs, shut down after), and serially: the same cases give
the same rows either way; a case that crashes is an error row, not the end of the sweep; Ctrl-C keeps
what finished."""

import json
import os
import sys

import pytest

from nudgebot.experiments.sweep.engine import EngineConfig, run_cases
from nudgebot.experiments.sweep.run import run_sweep

ray = pytest.importorskip("ray")
ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the fake episodes below, for Ray's workers

CASES = ["push-0", "push-1", "bump-0"]
TIMING = {"episode_wall_s", "case_wall_s"}  # the only fields allowed to differ between runs


def _without_timing(rows):
    return {r["case"]: {k: v for k, v in r.items() if k not in TIMING} for r in rows}


@pytest.fixture(scope="module")
def ray_sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("ray")
    summary, rows = run_sweep(0, CASES, out, EngineConfig(workers=2))
    return out, summary, rows


@pytest.mark.slow
def test_a_small_sweep_on_local_ray_names_each_case_and_counts_its_outcomes(ray_sweep):
    out, summary, rows = ray_sweep
    assert not ray.is_initialized()                                  # the instance it started is shut down
    written = [json.loads(line) for line in (out / "results.jsonl").read_text().splitlines()]
    assert sorted(r["case"] for r in written) == sorted(CASES) and written == rows
    assert all(r["outcome"] != "error" for r in rows), rows
    assert json.loads((out / "summary.json").read_text()) == summary
    assert summary["engine"] == "ray" and summary["workers"] == 2 and summary["cases_done"] == 3
    assert summary["pushes"] == 2 and summary["bumps"] == 1
    assert summary["corrected"] + summary["wrong_target"] + summary["missed"] + summary["incomplete"] == 2
    push = next(r for r in rows if r["case"] == "push-0")
    assert push["layout"]["intended"] and push["peak_force_n"] > 0 and push["final_error_m"] >= 0


@pytest.mark.slow
def test_the_same_cases_run_serially_give_the_same_rows(ray_sweep, tmp_path):
    _, _, ray_rows = ray_sweep
    summary, rows = run_sweep(0, CASES, tmp_path, EngineConfig(serial=True))
    assert summary["engine"] == "serial"
    assert _without_timing(rows) == _without_timing(ray_rows)


def fake_episode(seed, case):
    """A case row without a simulation; push-1 kills its worker process, push-2 raises."""
    if case == "push-1":
        os._exit(3)
    if case == "push-2":
        raise RuntimeError("the simulator diverged")
    return {"case": case, "kind": case.split("-")[0], "outcome": "ok" if case.startswith("bump") else "corrected",
            "case_wall_s": 0.0}


@pytest.mark.slow
def test_a_crashing_worker_and_a_raising_case_are_error_rows_and_the_sweep_goes_on(tmp_path):
    cases = ["push-0", "push-1", "push-2", "push-3", "bump-0"]
    summary, rows = run_sweep(0, cases, tmp_path, EngineConfig(workers=2), episode=fake_episode)
    by_case = {r["case"]: r for r in rows}
    assert sorted(by_case) == sorted(cases)
    assert by_case["push-1"]["outcome"] == "error" and by_case["push-1"]["error"]
    assert by_case["push-2"]["outcome"] == "error"
    assert "RuntimeError: the simulator diverged" in by_case["push-2"]["error"]
    assert by_case["push-3"]["outcome"] == "corrected" and by_case["bump-0"]["outcome"] == "ok"
    assert summary["errors"] == 2 and summary["corrected"] == 2 and summary["cases_done"] == 5
    assert "\n" not in by_case["push-1"]["error"] + by_case["push-2"]["error"]


def test_a_raising_case_is_an_error_row_serially_too(tmp_path):
    rows = []
    run_cases(0, ["push-2", "push-3"], rows.append, EngineConfig(serial=True), episode=fake_episode)
    assert [r["outcome"] for r in rows] == ["error", "corrected"]


def interrupted_episode(seed, case):
    if case == "push-2":
        raise KeyboardInterrupt
    return fake_episode(seed, case)


def test_ctrl_c_keeps_the_finished_cases_and_summarizes_them(tmp_path):
    summary, rows = run_sweep(0, ["push-0", "push-3", "push-2", "bump-0"], tmp_path, EngineConfig(serial=True),
                              episode=interrupted_episode)
    assert summary["interrupted"] and summary["cases_done"] == 2 and summary["cases_total"] == 4
    assert [json.loads(line)["case"] for line in (tmp_path / "results.jsonl").read_text().splitlines()] == [
        "push-0", "push-3"]
    assert json.loads((tmp_path / "summary.json").read_text())["cases_done"] == 2
