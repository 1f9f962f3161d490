"""The simulated person's pushes, driven directly: force bounds, direction, bumps, letting go."""

import numpy as np
import pytest

from nudgebot.scenario import PushRule
from nudgebot.sim.human import ZERO_WRENCH, HumanConfig, SimulatedHuman
from nudgebot.task.actions import SemanticAction, Verb

WHEN = SemanticAction(Verb.PLACE, "on the counter")
DT = 0.001
LEVEL = np.array([0.0, 1.0, 0.0, 0.0])  # (4,) wxyz, the flange pointing down


def armed(rule, aim=(0.4, 0.4, 0.2), aim_q=None):
    human = SimulatedHuman((rule,), ())
    human.arm(rule, 0.0, np.array(aim), aim_q)
    return human


def test_no_force_before_the_delay_and_a_bounded_push_toward_the_aim():
    human = armed(PushRule(WHEN, "on the stove", force_n=15.0, after_s=0.5))
    still, position = np.zeros(6), np.array([0.5, 0.0, 0.35])
    assert human.force(0.2, DT, position, LEVEL, still, np.zeros(6)) is ZERO_WRENCH
    wrenches = [human.force(0.5 + k * DT, DT, position, LEVEL, still, (0.0,) * 6) for k in range(600)]
    forces = np.array([w[:3] for w in wrenches])  # (600, 3) N world
    norms = np.linalg.norm(forces, axis=1)
    assert norms.max() <= 15.0 + 1e-9 and norms[-1] > 14.0           # ramps up to its peak, never beyond
    assert np.all(np.diff(norms[:250]) >= -1e-12)                     # ... monotonically
    aim = np.array([0.4, 0.4, 0.2]) - position
    np.testing.assert_allclose(forces[-1] / norms[-1], aim / np.linalg.norm(aim), atol=1e-9)
    assert np.all(np.array(wrenches)[:, 3:] == 0.0)                   # no turn wanted: no torque
    record = human.records[0]
    assert record.peak_force_n == norms.max() and record.t_end is None and human.pushing


def test_a_wanted_turn_adds_a_bounded_torque():
    twisted = np.array([np.cos(0.3), 0.0, np.sin(0.3), 0.0])
    human = armed(PushRule(WHEN, "on the stove", force_n=15.0, after_s=0.0), aim_q=twisted)
    position = np.array([0.5, 0.0, 0.35])
    human.force(0.0, DT, position, LEVEL, np.zeros(6), np.zeros(6))  # the push starts (zero force at first)
    wrench = human.force(0.5, DT, position, LEVEL, np.zeros(6), np.zeros(6))
    torque = np.linalg.norm(wrench[3:])
    assert 0.0 < torque <= human.config.max_torque_nm + 1e-9


def test_a_bump_keeps_its_direction_and_length():
    human = armed(PushRule(WHEN, "on the stove", force_n=10.0, after_s=0.0, duration_s=0.15))
    position = np.array([0.5, 0.0, 0.35])
    wrenches = [human.force(k * DT, DT, position + [0.0, 0.001 * k, 0.0], LEVEL, np.zeros(6), np.zeros(6))
                for k in range(300)]
    forces = np.array([w[:3] for w in wrenches])
    active = np.linalg.norm(forces, axis=1) > 0
    assert active[1:150].all() and not active[150:].any()            # 0.15 s, then nothing
    direction = forces[100] / np.linalg.norm(forces[100])
    np.testing.assert_allclose(forces[140] / np.linalg.norm(forces[140]), direction)
    record = human.records[0]
    assert record.bump and record.t_end == 0.15 and abs(record.impulse_ns - 10.0 * (0.15 - 0.05 / 2)) < 0.05


def test_a_bump_with_a_direction_pushes_along_it_not_toward_the_aim():
    human = armed(PushRule(WHEN, "on the stove", force_n=20.0, after_s=0.0, duration_s=0.1,
                           direction=(0.0, 0.0, 1.0)))
    position = np.array([0.5, 0.0, 0.35])                            # the aim (0.4, 0.4, 0.2) lies below
    forces = np.array([human.force(k * DT, DT, position, LEVEL, np.zeros(6), np.zeros(6))[:3] for k in range(150)])
    active = np.linalg.norm(forces, axis=1) > 0
    assert active[1:100].all() and not active[100:].any()
    np.testing.assert_allclose(forces[80], [0.0, 0.0, 20.0])


def test_the_person_lets_go_once_the_robot_heads_there_by_itself():
    human = armed(PushRule(WHEN, "on the stove", force_n=15.0, after_s=0.0))
    position, aim = np.array([0.5, 0.0, 0.35]), np.array([0.4, 0.4, 0.2])
    # the robot moves toward the aim at the speed the person wants: barely any force needed
    direction = (aim - position) / np.linalg.norm(aim - position)
    speed = min(human.config.guide_speed_m_s, human.config.approach_rate_per_s * np.linalg.norm(aim - position))
    twist = np.concatenate((direction * speed, np.zeros(3)))
    t = 0.0
    while human.records == [] or human.records[0].t_end is None:
        human.force(t, DT, position, LEVEL, twist, twist)
        t += DT
        assert t < 2.0, "the person never let go"
    # held for satisfied_hold_s, then faded out over release_s
    assert human.records[0].t_end >= human.config.satisfied_hold_s + human.config.release_s - 2 * DT
    assert human.force(t, DT, position, LEVEL, twist, twist) is ZERO_WRENCH and not human.pushing


def _let_go(human, position, aim):
    """Drive the person with a robot heading to the aim until they let go; the time after."""
    direction = (aim - position) / np.linalg.norm(aim - position)
    speed = min(human.config.guide_speed_m_s, human.config.approach_rate_per_s * np.linalg.norm(aim - position))
    twist = np.concatenate((direction * speed, np.zeros(3)))
    t = 0.0
    while human.records == [] or human.records[0].t_end is None:
        human.force(t, DT, position, LEVEL, twist, twist)
        t += DT
    return t


@pytest.mark.parametrize("repushes", [0, 1])
def test_a_person_who_let_go_pushes_again_if_the_robot_then_heads_elsewhere_as_often_as_configured(repushes):
    rule = PushRule(WHEN, "on the stove", force_n=15.0, after_s=0.0)
    human = SimulatedHuman((rule,), (), HumanConfig(repushes=repushes))
    position, aim = np.array([0.5, 0.0, 0.35]), np.array([0.4, 0.4, 0.2])
    human.arm(rule, 0.0, aim, None)
    t = _let_go(human, position, aim)
    away = np.array([0.1, -0.1, 0.0, 0.0, 0.0, 0.0])                   # heading off, away from the aim
    forces = []
    for k in range(800):
        forces.append(np.linalg.norm(human.force(t + k * DT, DT, position, LEVEL, np.zeros(6), away)[:3]))
    forces = np.array(forces)
    assert len(human.records) == 1 + repushes
    if repushes:
        start = human.records[1].t_start - t                           # after repush_after_s of heading away
        assert abs(start - human.config.repush_after_s) <= 2 * DT and forces[-1] > 10.0
    else:
        assert not forces.any()


def test_each_push_again_is_firmer_up_to_the_rules_bound():
    # the robot stands still far from the aim while a push is on (the same shortfall each time, so the force
    # measures the person's firmness), heads to the aim until they let go, then away again
    rule = PushRule(WHEN, "on the stove", force_n=40.0, after_s=0.0)
    human = SimulatedHuman((rule,), (), HumanConfig(repushes=3, repush_firmer=1.5))
    position, aim = np.array([0.5, 0.0, 0.35]), np.array([0.4, 0.4, 0.2])
    direction = (aim - position) / np.linalg.norm(aim - position)
    speed = min(human.config.guide_speed_m_s, human.config.approach_rate_per_s * np.linalg.norm(aim - position))
    toward = np.concatenate((direction * speed, np.zeros(3)))  # m/s: the speed the person guides at
    away = -toward
    human.arm(rule, 0.0, aim, None)
    steady, t = [], 0.0
    for _ in range(4):
        count = len(human.records)
        while len(human.records) == count:  # heading away until the person pushes (again)
            human.force(t, DT, position, LEVEL, toward, away)
            t += DT
        start = t
        while t - start < 0.3:  # past the ramp, the robot still: the force the shortfall asks for
            force = human.force(t, DT, position, LEVEL, np.zeros(6), away)
            t += DT
        steady.append(float(np.linalg.norm(force[:3])))
        while human.records[-1].t_end is None:  # the robot heads to the aim: they let go
            human.force(t, DT, position, LEVEL, toward, toward)
            t += DT
    assert len(human.records) == 4
    gain = human.config.guide_gain_n_s_m * speed  # N, the first push's
    expected = [min(40.0, gain * 1.5 ** k) for k in range(4)]
    np.testing.assert_allclose(steady, expected, rtol=1e-6)


def test_no_push_again_once_the_action_is_over():
    rule = PushRule(WHEN, "on the stove", force_n=15.0, after_s=0.0)
    human = SimulatedHuman((rule,), (), HumanConfig(repushes=2))
    position, aim = np.array([0.5, 0.0, 0.35]), np.array([0.4, 0.4, 0.2])
    human.arm(rule, 0.0, aim, None)
    t = _let_go(human, position, aim)
    human.on_action_completed(WHEN, t)
    away = np.array([0.1, -0.1, 0.0, 0.0, 0.0, 0.0])
    assert all(human.force(t + k * DT, DT, position, LEVEL, np.zeros(6), away) is ZERO_WRENCH for k in range(800))
    assert len(human.records) == 1


def test_push_events_tell_each_start_and_end_once():
    human = armed(PushRule(WHEN, "on the stove", force_n=10.0, after_s=0.0, duration_s=0.05))
    seen = []
    for k in range(100):
        human.force(k * DT, DT, np.array([0.5, 0.0, 0.35]), LEVEL, np.zeros(6), np.zeros(6))
        seen += human.push_events()
    assert [name for name, _, _ in seen] == ["push_started", "push_ended"]
    (_, t_start, started), (_, t_end, ended) = seen
    assert started == {"to": "on the stove", "during": WHEN.text, "bump": True}
    assert abs(t_end - t_start - 0.05) <= 2 * DT and abs(ended["peak_force_n"] - 10.0) < 1e-6
    assert ended["impulse_ns"] > 0 and human.push_events() == []



def test_near_the_target_the_person_holds_on_while_the_robot_is_bound_for_an_attractor_a_few_cm_off():
    # the demo's case: over the pot, the robot bound for place 'on the stove' 5 cm below the untilt the
    # person wants; its motion there is slow (0.025 m/s), and a direction alone cannot tell the two apart
    from nudgebot.session.correction import CorrectionConfig

    rule = PushRule(WHEN, "cooking pot", force_n=15.0, after_s=0.0)
    aim, wrong = np.array([0.36, 0.42, 0.20]), np.array([0.36, 0.42, 0.15])
    human = armed(rule, aim=aim)
    position = aim + [0.0, 0.0, -0.005]
    heading = np.concatenate((0.5 * (wrong - position), np.zeros(3)))   # a DS of rate 0.5/s bound for `wrong`
    forces = [np.linalg.norm(human.force(k * DT, DT, position, LEVEL, heading, tuple(heading))[:3])
              for k in range(2000)]
    assert human.records[0].t_end is None and human.pushing            # 2 s on, still holding
    assert min(forces[300:]) > CorrectionConfig().contact_force_n      # a force the arm feels as contact
    # the robot's own motion now ends at the aim: the person lets go
    heading = np.concatenate((0.5 * (aim - position), np.zeros(3)))
    t = 2.0
    while human.records[0].t_end is None:
        human.force(t, DT, position, LEVEL, heading, tuple(heading))
        t += DT
        assert t < 3.0, "the person never let go of a robot bound for their aim"


def test_a_robot_near_the_aim_but_bound_for_another_point_is_pushed_again():
    rule = PushRule(WHEN, "on the stove", force_n=15.0, after_s=0.0)
    human = SimulatedHuman((rule,), (), HumanConfig(repushes=1))
    position, aim = np.array([0.5, 0.0, 0.35]), np.array([0.4, 0.4, 0.2])
    human.arm(rule, 0.0, aim, None)
    t = _let_go(human, position, aim)
    near = aim + [0.0, 0.0, 0.01]
    bound_elsewhere = (0.0, 0.0, 0.5 * (0.25 - near[2]), 0.0, 0.0, 0.0)  # to a point 5 cm above the aim
    for k in range(600):
        human.force(t + k * DT, DT, near, LEVEL, np.zeros(6), bound_elsewhere)
    assert len(human.records) == 2


def test_the_guiding_gain_rises_near_the_target_and_a_dss_end_is_read_from_its_motion():
    from nudgebot.sim.human import destination_miss_m, guide_gain

    assert guide_gain(0.2, 120.0, 500.0, 0.05) == 120.0 and guide_gain(0.05, 120.0, 500.0, 0.05) == 120.0
    assert guide_gain(0.0, 120.0, 500.0, 0.05) == 500.0 and guide_gain(0.025, 120.0, 500.0, 0.05) == 310.0
    to_target = (0.0, 0.0, 0.03)                                           # the target 3 cm above
    assert destination_miss_m((0.0, 0.0, 0.015), to_target, 0.5) == pytest.approx(0.0)
    assert destination_miss_m((0.0, 0.0, -0.01), to_target, 0.5) == pytest.approx(0.05)
    assert destination_miss_m((0.0, 0.0, 0.0), to_target, 0.5) == pytest.approx(0.03)  # staying put


@pytest.mark.parametrize("fields, message", [({"agree_m": 0.05}, "agree_m"),
                                             ({"hold_gain_n_s_m": 50.0}, "hold_gain_n_s_m"),
                                             ({"approach_rate_per_s": 0.0}, "approach_rate_per_s")])
def test_human_config_names_what_it_expected(fields, message):
    from nudgebot.errors import NudgebotError

    with pytest.raises(NudgebotError, match=message):
        HumanConfig(**fields)
