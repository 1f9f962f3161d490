"""A push that only turns the hand is a correction too: the moment channel of contact, rotation as
something moved, and the belief telling tilt from untilt at the same position."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nudgebot.geometry import quat_from_axis_angle, quat_multiply
from nudgebot.scenario import scenario_from_mapping
from nudgebot.session.config import SessionConfig
from nudgebot.session.correction import CorrectionWatch, Outcome
from nudgebot.session.events import EventLog
from nudgebot.sim.build import build_session
from nudgebot.sim.co_carry_person import CoCarryPerson, CoCarryPersonConfig, toward
from nudgebot.sim.human import SimulatedHuman
from nudgebot.sim.task_person import TaskPerson
from nudgebot.task.actions import SemanticAction
from nudgebot.task.task_file import TaskStep


def tared_watch() -> CorrectionWatch:
    watch = CorrectionWatch()
    for t in np.arange(0.0, 0.31, 0.01):
        watch.between_actions(float(t), 0.01, np.zeros(6))
    return watch


unit = st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3).map(np.array).filter(lambda v: np.linalg.norm(v) > 0.1)


@settings(max_examples=40, deadline=None)
@given(axis=unit, moment_nm=st.floats(1.5, 3.0), turn_rad=st.floats(0.2, 0.6), position=unit, tilt=unit,
       tilt_rad=st.floats(0.0, 3.0))
def test_a_pure_twist_starts_an_interaction_and_turning_keeps_it_from_idling(axis, moment_nm, turn_rad, position,
                                                                            tilt, tilt_rad):
    # a random pose; the person turns it about a random axis to a random target orientation, no force at all
    watch = tared_watch()
    axis = axis / np.linalg.norm(axis)
    hand_m = 0.5 * position
    start_q = quat_from_axis_angle(tilt / np.linalg.norm(tilt), tilt_rad)
    wrench = np.concatenate([np.zeros(3), moment_nm * axis])
    assert watch.in_contact(wrench, 0.0) and watch.force_n == 0.0
    outcome, _ = watch.update(0.0, 0.01, 0.5, True, hand_m, hand_m, False, start_q, start_q)
    assert outcome is Outcome.STARTED
    steps = 300  # 3 s of turning, longer than idle_s: the hand's position never changes
    for k in range(1, steps + 1):
        q = quat_multiply(quat_from_axis_angle(axis, turn_rad * k / steps), start_q)
        assert watch.in_contact(wrench, 0.0)
        outcome, _ = watch.update(0.01 * k, 0.01, 0.5, True, hand_m, hand_m, False, q, q)
        assert outcome is Outcome.NONE
    # the same moment with nothing turning is no person steering the arm: idle after idle_s
    outcomes = [watch.update(3.0 + 0.01 * k, 0.01, 0.5, True, hand_m, hand_m, False, q, q)[0]
                for k in range(1, 260)]
    assert Outcome.IDLE in outcomes


def test_the_moment_has_its_own_tare_and_floors():
    watch = CorrectionWatch()
    rng = np.random.default_rng(1)
    for t in np.arange(0.0, 0.31, 0.001):
        watch.between_actions(float(t), 0.001, np.array([0.0, 0.0, -9.8, 0.4, -0.2, 0.0])
                             + rng.normal(0.0, 0.01, 6))
    baseline = watch.baseline
    np.testing.assert_allclose(baseline.bias_moment, [0.4, -0.2, 0.0], atol=0.01)
    assert (baseline.on_nm, baseline.off_nm) == (1.0, 0.3)  # the floors: the noise is far below them
    assert not watch.in_contact(np.array([0.0, 0.0, -9.8, 1.2, -0.2, 0.0]), 0.0)  # 0.8 N·m above the bias
    assert watch.in_contact(np.array([0.0, 0.0, -9.8, 1.6, -0.2, 0.0]), 0.0)      # 1.2 N·m
    assert watch.in_contact(np.array([0.0, 0.0, -9.8, 0.8, -0.2, 0.0]), 0.0)      # held: above the release
    assert not watch.in_contact(np.array([0.0, 0.0, -9.8, 0.6, -0.2, 0.0]), 0.0)  # 0.2 N·m: let go


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_person_who_turns_the_hand_corrects_tilt_to_untilt_and_back(seed):
    # a random reachable pose of the mug; the planner proposes one of tilt / untilt, the person wants the
    # other: same position, only the hand's orientation differs
    rng = np.random.default_rng(seed)
    position = [float(rng.uniform(0.45, 0.62)), float(rng.uniform(-0.2, 0.25)), float(rng.uniform(0.0, 0.1))]
    planned, wanted = ("Tilt", "Untilt") if rng.random() < 0.5 else ("Untilt", "Tilt")
    scenario = scenario_from_mapping({
        "objects": [{"name": "mug", "category": "A", "position": position},
                    {"name": "kettle", "category": "A", "position": [0.46, -0.4, 0.04]},
                {"name": "on the table", "category": "B", "position": [0.56, -0.3, 0.0]}],
    "robot": {"holding": "kettle"},
        "planner": {"backend": "scripted", "replies": [f"# {planned} ; mug &"]}}, name="test")
    person = TaskPerson((TaskStep(SemanticAction.parse_text(f"{wanted.lower()} 'mug'")),))
    session = build_session(scenario, EventLog(None), human=person, config=SessionConfig(belief_worker=False))
    person.attractor_of = session.attractor
    session.run(25.0, until_idle=True)
    session.close()
    events = session.events.events
    started = [e for e in events if e["type"] == "correction_started"]
    assert started and started[0]["force_n"] < session.config.correction.contact_force_n  # the moment did it
    assert [(c["from"], c["to"]) for c in session.corrections] == [
        (f"{planned.lower()} 'mug'", f"{wanted.lower()} 'mug'")]
    assert [(a["action"], a["outcome"]) for a in session.actions] == [(f"{wanted.lower()} 'mug'", "succeeded")]


POT = {"name": "cooking pot", "category": "A", "position": [0.66, 0.10, 0.0], "heavy": True, "mass_kg": 3.0}
NOBODY = {
    "free move": ({"objects": [{"name": "mug", "category": "A", "position": [0.5, 0.3, 0.1]}],
                   "planner": {"backend": "scripted", "replies": ["# Move ; mug &"]}}, 15.0),
    "holding": ({"scene": "kitchen", "robot": {"holding": "gallon of water"},
                 "planner": {"backend": "scripted", "replies": ["# Tilt ; cooking pot &", "# Untilt ; cooking pot &",
                                                                "# Place ; on the counter &"]}}, 40.0),
    "co-carry": ({"scene": "kitchen", "objects": [POT], "robot": {"holding": "cooking pot"},
                  "planner": {"backend": "scripted", "replies": ["# Co-carry ; cooking pot &", "# Place ; on the stove &"]}},
                 30.0),
}


@pytest.mark.slow
@pytest.mark.parametrize("case", sorted(NOBODY))
def test_nobody_turning_the_hand_gives_no_contact_from_the_moment(case):
    # the momentum observer with joint friction (the simulated iiwa's default estimate): free motion, a held
    # item tilted and placed, and a co-carry whose person only bears their share and leads where the plan goes
    mapping, seconds = NOBODY[case]
    scenario = scenario_from_mapping(mapping, name="test")
    human = None
    if case == "co-carry":
        human = CoCarryPerson(SimulatedHuman(scenario.pushes, scenario.hand), {"cooking pot": 3.0},
                              toward("on the stove"), CoCarryPersonConfig())
    session = build_session(scenario, EventLog(None), config=SessionConfig(belief_worker=False), human=human)
    moments = []

    def look(s):
        baseline, wrench = s.executor.watch.baseline, s.robot.external_wrench_estimate()
        if baseline.tared and wrench is not None:
            moments.append(float(np.linalg.norm(baseline.corrected_moment(wrench))) / baseline.on_nm)

    session.run(seconds, until_idle=True, progress=look, progress_every_s=0.01)
    session.close()
    assert len(moments) > 100 and max(moments) < 0.5  # measured: 0 (free, holding), 0.26 (co-carry)
    assert [e for e in session.events.events if e["type"] == "correction_started"] == []
    assert all(a["outcome"] == "succeeded" for a in session.actions) and session.actions
