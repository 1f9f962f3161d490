"""The simulated iiwa's payload (its model of what the hand holds) and the load that hangs on its hand."""

import numpy as np
import pytest

from nudgebot.errors import NudgebotError
from nudgebot.robot.iiwa.arm import MujocoRobot


def hold_still(robot: MujocoRobot, steps: int = 1500) -> np.ndarray:
    """Hold the start position with a stiff Cartesian spring; returns how far (3,) m the hand moved."""
    start = robot.read().ee_position.copy()
    for _ in range(steps):
        state = robot.read()
        wrench = np.zeros(6)
        wrench[:3] = -200.0 * (state.ee_position - start) - 40.0 * state.ee_twist[:3]
        wrench[3:] = -5.0 * state.ee_twist[3:]
        robot.send_wrench(wrench)
        robot.step()
    return robot.read().ee_position - start


@pytest.mark.parametrize("estimate", ["observer", "exact"])
@pytest.mark.parametrize("load, payload", [(3.0, 3.0), (3.0, 0.0), (3.0, 1.8), (0.0, 0.0)])
def test_what_the_payload_does_not_carry_of_the_load_reads_as_an_external_force_down(estimate, load, payload):
    robot = MujocoRobot(force_estimate=estimate)
    robot.connect()
    robot.set_hand_load(load)
    robot.set_payload(payload)
    moved = hold_still(robot)
    force = robot.external_wrench_estimate()[:3]
    missing_n = (load - payload) * 9.81
    # the observer's estimate is what the joints' friction band cannot explain: at rest a few per cent less
    share = 0.02 if estimate == "exact" else 0.1
    assert force[2] == pytest.approx(-missing_n, abs=share * missing_n + 0.05)
    assert np.hypot(force[0], force[1]) < share * missing_n + 0.1
    if load == payload:
        assert np.linalg.norm(moved) < 1e-4       # carried exactly: the hand does not sink
    else:
        assert moved[2] < -0.01                    # the rest of the weight pulls it down


@pytest.mark.parametrize("mass", [-0.1, 14.5, float("nan"), True, "3"])
def test_a_mass_outside_the_iiwas_payload_is_refused(mass):
    robot = MujocoRobot()
    with pytest.raises(NudgebotError, match="0..14"):
        robot.set_payload(mass)
    with pytest.raises(NudgebotError, match="0..14"):
        robot.set_hand_load(mass)
