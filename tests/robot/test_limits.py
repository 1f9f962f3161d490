"""Joint-limit margins: which joints are near a limit, and the spring that pushes them back."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from nudgebot.robot.limits import joints_outside, soft_limit_torque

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
