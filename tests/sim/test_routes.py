"""From a reachable pose to a reachable pose in the simulated kitchen, nobody there or a push on the way:
the issue's jar behind the base and rack beside it, by a route round the base."""


from nudgebot.experiments.pairs import time_bound_s, way_length
from nudgebot.scenario import PlannerSettings, PushRule, RunSettings, Scenario
from nudgebot.session.config import SessionConfig
from nudgebot.session.events import EventLog
from nudgebot.sim.build import build_session
from nudgebot.task.actions import SemanticAction, Verb
from nudgebot.task.scene import Scene, SceneObject

JAR, RACK = SemanticAction(Verb.MOVE, "jar"), SemanticAction(Verb.MOVE, "rack")


def scene(*extra) -> Scene:
    return Scene((SceneObject("jar", "A", (-0.30, -0.35, 0.05)), SceneObject("rack", "B", (0.05, 0.55, 0.20)), *extra))


def run(scenario: Scenario, route: bool = True):
    events = EventLog(None)
    session = build_session(scenario, events, config=SessionConfig(belief_worker=False, route=route))
    on_via = []  # whether a via leg ran when each correction started
    events.listeners.append(lambda e: on_via.append(session.legs.on_via) if e["type"] == "correction_started" else None)
    session.run(scenario.run.duration_s, until_idle=True)
    session.close()
    return session, on_via


def test_the_jar_behind_the_base_then_the_rack_beside_it_both_complete_with_nobody_there():
    scenario = Scenario(scene(), PlannerSettings("scripted", (JAR.reply, RACK.reply)), (), (),
                        RunSettings(seed=0, duration_s=90), "jar-rack")
    session, _ = run(scenario)
    assert [(a["action"], a["outcome"]) for a in session.actions] == [(JAR.text, "succeeded"), (RACK.text, "succeeded")]
    rack = session.actions[1]
    way = way_length((-0.30, -0.35, 0.30), session.legs.planned[1], (0.05, 0.55, 0.45))
    assert rack["t_end"] - rack["t_start"] < time_bound_s(way)  # the pair bound (docs/design.md)
    assert len(session.legs.planned[1]) >= 1  # by a route: the straight line from the jar stalled
    assert not any(e["type"] in ("correction_started", "action_stalled") for e in session.events.events)
    assert session.trace.column("error_trans_m_s").max() <= 0.05
    assert session.trace.column("confidence").min() >= 0.9


def test_a_push_during_a_via_leg_is_corrected_to_the_pushed_to_object():
    apple = SceneObject("apple", "C", (0.45, 0.30, 0.0))
    push = PushRule(RACK, "apple", after_s=1.0)
    scenario = Scenario(scene(apple), PlannerSettings("scripted", (JAR.reply, RACK.reply)), (push,), (),
                        RunSettings(seed=0, duration_s=90), "via-push")
    session, on_via = run(scenario)
    assert on_via == [True]
    assert [(c["from"], c["to"]) for c in session.corrections] == [(RACK.text, "move 'apple'")]
    assert session.actions[-1]["action"] == "move 'apple'" and session.actions[-1]["outcome"] == "succeeded"
