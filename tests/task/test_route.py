"""An action's legs: via DSs, then its own; a via is taken when the hand is near it, the handover
keeping the desired velocity's size and turning it by at most HANDOVER_M_S."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from nudgebot.ds import DSAction
from nudgebot.robot.chain import IIWA14
from nudgebot.robot.route import route_planner
from nudgebot.task.actions import DOWN_QUAT
from nudgebot.task.route import HANDOVER_M_S, PASS_M, Legs


def straight_vias(points):
    return lambda q, p, o: (np.array(points).reshape(-1, 3), np.repeat(DOWN_QUAT[None], len(points), axis=0))


def test_without_a_planner_the_action_goes_straight_as_in_the_paper():
    target = DSAction(np.array([0.5, 0.2, 0.3]), DOWN_QUAT)
    legs = Legs()
    assert legs.start(lambda: 1 / 0, target) is target and not legs.on_via  # the joints not even read
    assert legs.passed(target.position, DOWN_QUAT) is None


def test_legs_run_through_the_vias_in_order_then_the_target():
    target = DSAction(np.array([0.0, 0.6, 0.3]), DOWN_QUAT)
    legs = Legs(straight_vias([[0.6, 0.0, 0.35], [0.45, 0.45, 0.35]]))
    first = legs.start(lambda: IIWA14.home, target)
    assert np.allclose(first.position, [0.6, 0.0, 0.35]) and legs.on_via and [len(v) for v in legs.planned] == [2]
    assert legs.passed(np.array([0.3, 0.0, 0.35]), DOWN_QUAT) is None  # far from the via
    second, share = legs.passed(np.array([0.6, 0.0, 0.35]) + [0.0, 0.0, 0.01], DOWN_QUAT)
    assert np.allclose(second.position, [0.45, 0.45, 0.35]) and 0.0 <= share <= 1.0
    last, _ = legs.passed(np.array([0.45, 0.45, 0.35]), DOWN_QUAT)
    assert last is target and not legs.on_via and legs.tracked is target


@settings(max_examples=80, deadline=None)
@given(st.floats(0.0, 0.15), st.floats(-np.pi, np.pi), st.floats(0.1, 0.6))
def test_a_handover_jumps_the_desired_velocity_by_little(d, bearing, leg_m):
    """Where the next leg is taken its ramped-in velocity differs from the current leg's by at most
    HANDOVER_M_S, or, within the inner pass radius, by no more than the current speed there."""
    via = np.array([0.6, 0.0, 0.35])
    target = DSAction(via + leg_m * np.array([np.cos(bearing), np.sin(bearing), 0.0]), DOWN_QUAT)
    legs = Legs(straight_vias([via]))
    current = legs.start(lambda: IIWA14.home, target)
    hand = via - d * np.array([1.0, 0.0, 0.0])  # coming in along +x
    taken = legs.passed(hand, DOWN_QUAT)
    now_v = current.velocity(hand, DOWN_QUAT)[:3]
    if taken is None:
        assert d > PASS_M[0]
        return
    nxt, share = taken
    jump = np.linalg.norm(now_v - share * nxt.velocity(hand, DOWN_QUAT)[:3])
    assert d <= PASS_M[1] and 0.0 <= share <= 1.0
    assert jump <= (HANDOVER_M_S if d > PASS_M[0] else np.linalg.norm(now_v)) + 1e-9
    if abs(bearing) < 0.1 and d > 0.02:
        assert share > 0  # straight on: the next leg starts at speed


def test_the_iiwa_s_planner_sends_the_hand_round_the_base_from_behind_it_to_beside_it():
    plan = route_planner("iiwa")
    vias, turns = plan(IIWA14.home, np.array([0.6, 0.1, 0.3]), DOWN_QUAT)
    assert len(vias) == 0  # straight where the line is followed
    from nudgebot.robot.route import route_from

    at_jar = route_from(IIWA14, IIWA14.home, np.array([-0.30, -0.35, 0.30]), DOWN_QUAT).walk.q[0]
    vias, turns = plan(at_jar, np.array([0.05, 0.55, 0.45]), DOWN_QUAT)
    assert len(vias) >= 1 and turns.shape == (len(vias), 4)
    legs = np.diff(np.vstack(([[-0.30, -0.35, 0.30]], vias, [[0.05, 0.55, 0.45]])), axis=0)
    assert np.linalg.norm(legs, axis=1).max() <= 0.5 + 1e-9  # no leg longer than MAX_LEG_M
