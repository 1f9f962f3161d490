"""The compiled quiet periods against the Python tick they replace: the same state after the same periods."""

import numpy as np
import pytest

from nudgebot.scenario import load_builtin_scenario
from nudgebot.session.config import SessionConfig
from nudgebot.session.events import EventLog
from nudgebot.sim.build import build_session


def build(name, compiled):
    session = build_session(load_builtin_scenario(name), EventLog(None), config=SessionConfig(belief_worker=False),
                            seed=3, repeat_last=True)
    session.compiled_periods = compiled
    return session


def snapshot(session):
    robot, state = session.robot, session.robot.read()
    return {"q": state.q, "qd": state.qd, "ee": state.ee_position, "ctrl": robot.data.ctrl.copy(),
            "estimate": robot.external_wrench_estimate(), "confidence": session.monitor.confidence.value,
            "pushes": [(p.t_start, p.t_end, p.peak_force_n, p.impulse_ns) for p in session.pushes]}


def assert_same(a, b, tol):
    for key in ("q", "qd", "ee", "ctrl", "estimate"):
        np.testing.assert_allclose(a[key], b[key], rtol=tol, atol=tol, err_msg=key)
    assert a["confidence"] == pytest.approx(b["confidence"], abs=tol)
    assert len(a["pushes"]) == len(b["pushes"])
    for pa, pb in zip(a["pushes"], b["pushes"]):
        assert pa[0] == pb[0] and (pa[1] is None) == (pb[1] is None)
        np.testing.assert_allclose([pa[2], pa[3]], [pb[2], pb[3]], rtol=tol, atol=tol)


@pytest.mark.parametrize("seconds", [0.7, 1.3])  # before the push, during it
def test_the_next_periods_compiled_end_where_the_python_ticks_end(seconds):
    """From one state, K periods (up to the next belief period) compiled and through the Python tick."""
    compiled, reference = build("push_to_stove", False), build("push_to_stove", False)
    for session in (compiled, reference):
        session.run(seconds + 0.001)  # one period past a belief period: the next 9 are quiet
    assert_same(snapshot(compiled), snapshot(reference), 0.0)
    compiled.compiled_periods = True
    compiled.run(0.009)
    reference.run(0.009)
    assert compiled.time_s == reference.time_s
    assert_same(snapshot(compiled), snapshot(reference), 1e-9)
    for session in (compiled, reference):
        session.close()


@pytest.mark.slow
def test_a_push_run_compiled_keeps_the_python_runs_path():
    """Two seconds from the start (the push begins, guides the arm, and lets go) both ways."""
    compiled, reference = build("push_to_stove", True), build("push_to_stove", False)
    compiled.run(2.5)
    reference.run(2.5)
    assert_same(snapshot(compiled), snapshot(reference), 1e-6)
    assert [e["type"] for e in compiled.events.events] == [e["type"] for e in reference.events.events]
    for session in (compiled, reference):
        session.close()
