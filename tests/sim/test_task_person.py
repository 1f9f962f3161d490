"""The task person on the hardest step of the cooking task: 'stay here, level' while the robot leaves."""

from dataclasses import replace

import pytest

from nudgebot.planner.backends.scripted import ScriptedBackend
from nudgebot.session.events import EventLog
from nudgebot.session.session import SessionConfig
from nudgebot.sim.build import build_session
from nudgebot.sim.task_person import TaskPerson, TaskStep, cooking_scenario
from nudgebot.task.actions import SemanticAction, Verb

TILT = SemanticAction(Verb.TILT, "cooking pot")
UNTILT = SemanticAction(Verb.UNTILT, "cooking pot")


@pytest.mark.slow
def test_a_person_holding_the_arm_in_place_corrects_a_move_away_to_untilt():
    # after pouring, the planner sends the gallon to the counter; the person wants it kept over the
    # pot, level: the correction is a hold (the arm is already there), not a long push
    scenario = cooking_scenario(duration_s=20.0)
    scenario = replace(scenario, scene=scenario.scene.with_holdings(robot="gallon of water"))
    person = TaskPerson((TaskStep(TILT, None, "pour"), TaskStep(UNTILT, None, "stop pouring")))
    session = build_session(scenario, EventLog(None), config=SessionConfig(), seed=0, human=person,
                            backend=ScriptedBackend(["# Tilt ; cooking pot &", "# Move ; on the counter &"],
                                                    repeat_last=True))
    person.attractor_of = session.attractor
    while session.time_s < 20.0 and not person.done:
        session.run(0.5)
    session.close()
    assert person.done, session.corrections
    assert [(c["from"], c["to"]) for c in session.corrections] == [("move 'on the counter'", "untilt 'cooking pot'")]
    correction = session.corrections[0]
    assert correction["t_detected"] - correction["t_push_start"] < 3.0
