"""Co-carry end to end in the simulated kitchen: the pot carried together, a lead in agreement, a lead
elsewhere, the person letting go; and what the person feels carrying it."""

import numpy as np
import pytest

from nudgebot.planner.prompts import user_prompt
from nudgebot.scenario import scenario_from_mapping
from nudgebot.session.co_carry import CoCarryConfig
from nudgebot.session.config import SessionConfig
from nudgebot.session.events import EventLog
from nudgebot.sim.build import build_session
from nudgebot.sim.co_carry_person import CoCarryPerson, CoCarryPersonConfig, toward
from nudgebot.sim.human import SimulatedHuman
from nudgebot.task.state import PlannerState

POT = {"name": "cooking pot", "category": "A", "position": [0.66, 0.10, 0.0], "heavy": True, "mass_kg": 3.0}
IN_LOOP = SessionConfig(belief_worker=False)


def carry(replies, pushes=(), goal=None, person=CoCarryPersonConfig(), config=IN_LOOP, seconds=30.0,
          force_estimate="observer", until_idle=True):
    scenario = scenario_from_mapping({"scene": "kitchen", "objects": [POT], "robot": {"holding": "cooking pot"},
                                      "planner": {"backend": "scripted", "replies": list(replies)},
                                      "human": {"push": list(pushes)}}, name="co-carry")
    human = CoCarryPerson(SimulatedHuman(scenario.pushes, scenario.hand), {"cooking pot": 3.0}, goal, person)
    session = build_session(scenario, EventLog(None), config=config, human=human, force_estimate=force_estimate)
    session.run(seconds, until_idle=until_idle)
    return session, human


def of_type(session, kind):
    return [e for e in session.events.events if e["type"] == kind]


def test_the_sim_hangs_a_held_items_weight_on_the_hand_and_the_payload_carries_it():
    session, _ = carry(["# Co-carry ; cooking pot &"], seconds=0.5)
    robot = session.robot
    assert robot.hand_load_kg == pytest.approx(3.0) and robot.payload_kg == pytest.approx(3.0)


@pytest.mark.slow
def test_a_lead_toward_where_the_plan_goes_is_no_correction():
    session, human = carry(["# Co-carry ; cooking pot &", "# Place ; on the stove &"], goal=toward("on the stove"))
    assert [e["item"] for e in of_type(session, "co_carry_started")] == ["cooking pot"]
    leads = of_type(session, "co_carry_lead")
    assert leads and leads[0]["action"] == "place 'on the stove'" and leads[0]["agrees"] is True
    assert session.corrections == [] and of_type(session, "correction_started") == []
    assert [(a["action"], a["outcome"]) for a in session.actions] == [
        ("co-carry 'cooking pot'", "succeeded"), ("place 'on the stove'", "succeeded")]
    assert [e["reason"] for e in of_type(session, "co_carry_ended")] == ["placed"]
    assert (session.world.robot_holding, session.world.human_holding) == (None, None)
    assert human.effort()["carried_s"] > 1.0


@pytest.mark.slow
def test_a_lead_elsewhere_is_a_correction_fed_back_to_the_planner():
    session, _ = carry(["# Co-carry ; cooking pot &", "# Move ; cutting board &", "# Place ; on the stove &"],
                       pushes=[{"when": "move 'cutting board'", "to": "on the stove", "force_n": 15.0, "after_s": 0.5}])
    assert [(c["from"], c["to"]) for c in session.corrections] == [("move 'cutting board'", "move 'on the stove'")]
    assert of_type(session, "co_carry_lead") == []
    prompts = [m["content"] for m in session.planner.messages if m["role"] == "user"]
    told = [p for p in prompts if "corrected the robot's action by pushing it to: 'on the stove'" in p]
    assert told and "carrying 'cooking pot' together (co-carry mode)" in told[0]
    assert session.actions[-1]["action"] == "place 'on the stove'" and session.actions[-1]["outcome"] == "succeeded"


@pytest.mark.slow
def test_letting_go_mid_carry_leaves_the_robot_holding_the_pot_compliant_and_it_says_so():
    session, human = carry(["# Co-carry ; cooking pot &", "# Move ; cutting board &"],
                           person=CoCarryPersonConfig(let_go_after_s=1.5), seconds=16.0, until_idle=False)
    ended = of_type(session, "co_carry_ended")
    assert len(ended) == 1 and "let go" in ended[0]["reason"] and ended[0]["robot_holding"] == "cooking pot"
    failed = of_type(session, "action_failed")
    assert failed and failed[-1]["action"] == "move 'cutting board'" and failed[-1]["reason"] == "the person let go"
    assert (session.world.robot_holding, session.world.human_holding) == ("cooking pot", None)
    assert human.holding is None
    assert session.robot.payload_kg == pytest.approx(3.0)          # the robot bears all of it now
    z = session.trace.column("ee_z")                                # the hand's height, m
    t_end = ended[0]["t"]
    times = session.trace.column("t")
    after = z[times >= t_end]
    assert after.min() > z[times <= t_end][-1] - 0.03                # the pot does not drop
    assert np.ptp(after[-50:]) < 0.005                               # and is held still
    assert of_type(session, "planner_query")[-1]["t"] >= t_end      # the planner is asked again
    told = user_prompt(PlannerState.from_scene(session.world.scene))
    assert "The robot is holding 'cooking pot'. The human is holding 'Nothing'." in told and "together (co-carry mode)" not in told


@pytest.mark.slow
def test_the_person_lifts_the_share_the_robot_leaves_them():
    shares = {}
    for share in (0.0, 0.6):
        session, human = carry(["# Co-carry ; cooking pot &", "# Place ; on the stove &"], goal=toward("on the stove"),
                               config=SessionConfig(belief_worker=False, co_carry=CoCarryConfig(robot_share=share)))
        shares[share] = human.effort()
    weight = 3.0 * 9.81
    assert shares[0.0]["mean_lift_n"] == pytest.approx(weight, rel=0.1)
    assert shares[0.6]["mean_lift_n"] == pytest.approx(0.4 * weight, rel=0.15)
