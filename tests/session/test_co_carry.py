"""The co-carry mode's bookkeeping: the handover of the weight, a lead told from a correction, letting go."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from nudgebot.errors import NudgebotError
from nudgebot.session.co_carry import GRAVITY_M_S2, CoCarry, CoCarryConfig, lead_agrees

COS_35 = math.cos(math.radians(35.0))


def test_the_payload_goes_from_the_whole_item_to_the_robots_share_over_the_handover():
    carry = CoCarry(CoCarryConfig(robot_share=0.6, handover_s=0.5))
    carry.enter("cooking pot", 3.0, t=2.0)
    assert carry.payload_kg(2.0) == pytest.approx(3.0)
    assert carry.payload_kg(2.25) == pytest.approx(3.0 * (1 - 0.5 * 0.4))
    assert carry.payload_kg(2.5) == pytest.approx(1.8)
    assert carry.payload_kg(10.0) == pytest.approx(1.8)
    assert carry.person_share_n() == pytest.approx(1.2 * GRAVITY_M_S2)
    assert carry.end() == "cooking pot" and not carry.active


@given(st.floats(0.0, 0.99), st.floats(0.1, 14.0), st.floats(0.0, 5.0))
def test_the_payload_stays_between_the_robots_share_and_the_whole_item(share, mass, dt):
    carry = CoCarry(CoCarryConfig(robot_share=share))
    carry.enter("pot", mass, 0.0)
    assert share * mass - 1e-9 <= carry.payload_kg(dt) <= mass + 1e-9


def test_a_lead_along_the_way_to_the_attractor_agrees_and_one_elsewhere_does_not():
    to_stove = np.array([-0.14, 0.32, -0.10])
    to_board = np.array([-0.14, -0.18, 0.0])
    assert lead_agrees(8.0 * to_stove / np.linalg.norm(to_stove), to_stove, COS_35)
    assert not lead_agrees(8.0 * to_stove / np.linalg.norm(to_stove), to_board, COS_35)
    assert not lead_agrees(np.zeros(3), to_board, COS_35)      # no force: no lead
    assert not lead_agrees(np.array([5.0, 0, 0]), np.zeros(3), COS_35)  # nothing left to go


@given(st.floats(-math.pi, math.pi), st.floats(0.5, 30.0))
def test_a_lead_agrees_exactly_within_the_angle(angle, size):
    way = np.array([0.3, 0.0, 0.0])
    force = size * np.array([math.cos(angle), math.sin(angle), 0.0])
    inside = abs(angle) < math.radians(35.0) - 1e-6
    outside = abs(angle) > math.radians(35.0) + 1e-6
    if inside or outside:
        assert lead_agrees(force, way, COS_35) is inside


def test_letting_go_is_the_persons_share_pulling_down_for_a_while_after_the_handover():
    carry = CoCarry(CoCarryConfig(robot_share=0.6, handover_s=0.5, let_go_s=0.05))
    carry.enter("pot", 3.0, t=0.0)
    down = np.array([0.0, 0.0, -carry.person_share_n()])
    assert not carry.let_go(0.2, down)                     # during the handover: the person takes hold
    assert not carry.let_go(1.00, down)
    assert not carry.let_go(1.04, down)
    assert carry.let_go(1.05, down)
    carry.enter("pot", 3.0, t=0.0)
    assert not carry.let_go(1.0, np.array([0.0, 0.0, -3.0]))    # a small push down is a lead
    assert not carry.let_go(2.0, np.array([12.0, 0.0, -8.0]))   # mostly sideways: a lead
    assert not carry.let_go(3.0, np.array([12.0, 0.0, -8.0]))


@pytest.mark.parametrize("field, value", [("robot_share", 1.0), ("robot_share", -0.1), ("gain_scale", 0.0),
                                          ("let_go_share", 1.5), ("lead_angle_deg", 95.0), ("handover_s", 0.0),
                                          ("robot_share", True)])
def test_a_bad_config_names_its_field(field, value):
    with pytest.raises(NudgebotError, match=field):
        CoCarryConfig(**{field: value})


def test_a_lead_is_reported_once_per_action_and_its_fading_remainder_stays_a_lead():
    carry = CoCarry()
    carry.enter("pot", 3.0, 0.0)
    hand, stove = np.zeros(3), np.array([0.0, 0.3, 0.0])
    assert carry.lead(np.array([0.0, 5.0, 0.0]), hand, stove, 2.0) == (True, True)
    assert carry.lead(np.array([0.0, 6.0, 0.0]), hand, stove, 2.0) == (True, False)
    assert carry.lead(np.array([1.0, -0.5, 0.0]), hand, stove, 2.0) == (True, False)   # fading, any way
    assert carry.lead(np.array([5.0, 0.0, 0.0]), hand, stove, 2.0) == (False, False)   # a push elsewhere
    assert carry.lead(np.array([1.0, -0.5, 0.0]), hand, stove, 2.0) == (False, False)
    carry.action_started()
    assert carry.lead(np.array([0.0, 5.0, 0.0]), hand, stove, 2.0) == (True, True)
