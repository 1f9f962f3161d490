"""Joint-limit margins: which joints are near a limit, the spring that pushes them back, and the
resistance η9 to a command that drives them further in."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nudgebot.errors import NudgebotError
from nudgebot.robot.limits import (
    JOINT_LIMIT_RESISTANCE,
    add_resistance,
    check_limit_resistance,
    joints_outside,
    resistance_torque,
    soft_limit_torque,
)

LOW, HIGH = [-1.0] * 7, [1.0] * 7
STIFFNESS = [float(k) for k in range(10, 80, 10)]  # N·m/rad, one per joint


@settings(max_examples=60, deadline=None)
@given(q=st.lists(st.floats(-2.0, 2.0), min_size=7, max_size=7))
def test_the_spring_acts_only_outside_the_soft_range_and_points_back_into_it(q):
    joints = joints_outside(q, LOW, HIGH)
    assert joints == [j for j, value in enumerate(q) if not -1.0 < value < 1.0]
    tau = soft_limit_torque(np.array(q), joints, LOW, HIGH, STIFFNESS, out=np.full(7, np.nan))
    for j, value in enumerate(q):
        if value < -1.0:
            assert tau[j] == (-1.0 - value) * STIFFNESS[j] and tau[j] > 0
        elif value > 1.0:
            assert tau[j] == (1.0 - value) * STIFFNESS[j] and tau[j] < 0
        else:
            assert tau[j] == 0.0


def test_joints_not_listed_get_no_torque_even_outside_the_range():
    """The caller lists the joints checked at the last limit check; the others stay zero."""
    q = np.array([1.5, -1.5, 0.0, 0.0, 0.0, 0.0, 0.0])
    tau = soft_limit_torque(q, [1], LOW, HIGH, STIFFNESS, out=np.zeros(7))
    assert tau[0] == 0.0 and tau[1] == 0.5 * STIFFNESS[1]


# -- the resistance η9 (docs/design.md "Joint-limit resistance (η9)") ---------------------------------------

LOW_SOFT, HIGH_SOFT, MARGIN = -1.0, 1.0, 0.2  # rad: the hard limits at ±1.2
torques = st.floats(-100.0, 100.0)
angles = st.floats(-1.5, 1.5)
keeps = st.floats(0.0, 1.0)


def resisted(torque, q, keep):
    return torque + resistance_torque(torque, q, LOW_SOFT, HIGH_SOFT, MARGIN, keep)


@settings(max_examples=200, deadline=None)
@given(torque=torques, q=st.floats(LOW_SOFT, HIGH_SOFT), keep=keeps)
def test_no_resistance_away_from_the_margins(torque, q, keep):
    assert resistance_torque(torque, q, LOW_SOFT, HIGH_SOFT, MARGIN, keep) == 0.0


@settings(max_examples=200, deadline=None)
@given(torque=torques, q=angles, keep=keeps)
def test_the_resistance_never_drives_a_joint_toward_its_limit(torque, q, keep):
    """It only takes away from a command into the nearer limit: the command keeps its sign and shrinks,
    and the resistance itself points out of the limit; a command out of the limit is left alone."""
    extra = resistance_torque(torque, q, LOW_SOFT, HIGH_SOFT, MARGIN, keep)
    after = torque + extra
    assert abs(after) <= abs(torque) and after * torque >= 0.0
    if q > HIGH_SOFT:
        assert extra <= 0.0
    elif q < LOW_SOFT:
        assert extra >= 0.0
    if (q > HIGH_SOFT and torque <= 0.0) or (q < LOW_SOFT and torque >= 0.0):
        assert extra == 0.0


@settings(max_examples=200, deadline=None)
@given(torque=torques, depth=st.floats(0.0, 1e-3), keep=keeps)
def test_the_resistance_is_continuous_at_the_margins_edge(torque, depth, keep):
    """depth rad into a margin: the command loses at most depth / margin of itself (zero at the edge)."""
    for q, sign in ((HIGH_SOFT + depth, 1.0), (LOW_SOFT - depth, -1.0)):
        loss = abs(resistance_torque(sign * abs(torque), q, LOW_SOFT, HIGH_SOFT, MARGIN, keep))
        assert loss <= abs(torque) * depth / MARGIN + 1e-12


@settings(max_examples=200, deadline=None)
@given(torque=st.floats(0.0, 100.0), depth=st.floats(0.0, 0.5), keep=keeps)
def test_the_kept_fraction_falls_linearly_from_one_at_the_edge_to_eta9_at_the_limit(torque, depth, keep):
    expected = 1.0 - (1.0 - keep) * min(depth / MARGIN, 1.0)
    assert resisted(torque, HIGH_SOFT + depth, keep) == pytest.approx(expected * torque, abs=1e-9)
    assert resisted(-torque, LOW_SOFT - depth, keep) == pytest.approx(-expected * torque, abs=1e-9)


@settings(max_examples=100, deadline=None)
@given(torque=torques, q=angles)
def test_eta9_one_is_no_resistance(torque, q):
    assert resistance_torque(torque, q, LOW_SOFT, HIGH_SOFT, MARGIN, 1.0) == 0.0


@settings(max_examples=200, deadline=None)
@given(fraction=st.floats(-1.0, 1.0), beyond=st.floats(0.0, 0.1))
def test_at_the_limit_no_command_within_the_torque_limit_outpushes_the_spring(fraction, beyond):
    """The spring of the robots (half the torque limit over the margin) against any command up to the
    torque limit: at the hard limit and beyond, the sum points out of it with η9 = 0.1; without the
    resistance (η9 = 1) a command above half the limit would win."""
    torque_max = 40.0  # N·m
    stiffness = [0.5 * torque_max / MARGIN]
    for q in (HIGH_SOFT + MARGIN + beyond, LOW_SOFT - MARGIN - beyond):
        spring = soft_limit_torque(np.array([q]), [0], [LOW_SOFT], [HIGH_SOFT], stiffness, out=np.zeros(1))[0]
        total = resisted(fraction * torque_max, q, JOINT_LIMIT_RESISTANCE) + spring
        assert total * q < 0.0  # toward the middle of the range
    edge = HIGH_SOFT + MARGIN
    assert resisted(0.9 * torque_max, edge, 1.0) + stiffness[0] * (HIGH_SOFT - edge) > 0.0  # η9 = 1: it would win


def test_add_resistance_acts_on_the_listed_joints_only():
    command = np.array([10.0, 10.0, -10.0])
    q = np.array([1.1, 1.1, -1.3])  # rad: joint 0 halfway into the upper margin, joint 2 past the lower limit
    out = add_resistance(command, q, [0, 2], [LOW_SOFT] * 3, [HIGH_SOFT] * 3, MARGIN, 0.1, np.ones(3))
    np.testing.assert_allclose(out, [1.0 - 0.45 * 10.0, 1.0, 1.0 + 0.9 * 10.0])


@pytest.mark.parametrize("bad", [-0.1, 1.5, float("nan"), "0.1", True, None])
def test_a_bad_eta9_is_refused_naming_the_field(bad):
    with pytest.raises(NudgebotError, match=r"Owner\.limit_resistance: expected a number in \[0, 1\]"):
        check_limit_resistance("Owner", bad)
