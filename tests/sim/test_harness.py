"""The simulated world around the loop: one external-wrench source on the real simulated arm."""

import numpy as np
import pytest

from nudgebot.session.interfaces import ZERO_WRENCH
from nudgebot.sim.harness import SimHarness
from nudgebot.sim.kitchen import KitchenWorld
from nudgebot.task.scene import kitchen


@pytest.fixture(scope="module")
def world():
    return KitchenWorld(kitchen(), force_estimate="exact")


def test_nobody_there_is_no_wrench_and_the_arm_feels_none(world):
    harness = SimHarness(world.robot)
    state = world.robot.read()
    assert harness.wrench(0.0, world.robot.timestep_s, state, [0.0] * 6) is ZERO_WRENCH
    harness.step()
    np.testing.assert_allclose(world.robot.external_wrench_estimate(), 0.0, atol=1e-12)
    assert harness.pushes == () and harness.hand(0.0, 0.01, lambda name: np.zeros(3)) is None
    assert list(harness.push_events()) == []


def test_a_users_force_is_the_wrench_the_arm_gets_until_it_is_taken_away(world):
    harness = SimHarness(world.robot)
    harness.user_force = np.array([3.0, -4.0, 1.5])  # N world: the viewer's drag
    wrench = harness.wrench(0.0, world.robot.timestep_s, world.robot.read(), [0.0] * 6)
    np.testing.assert_allclose(wrench, [3.0, -4.0, 1.5, 0.0, 0.0, 0.0])
    harness.step()
    np.testing.assert_allclose(world.robot.external_wrench_estimate()[:3], [3.0, -4.0, 1.5], atol=1e-9)
    harness.user_force = None  # let go: the wrench the physics held is cleared, not left applied
    assert not harness.wrench(0.0, world.robot.timestep_s, world.robot.read(), [0.0] * 6).any()
    harness.step()
    np.testing.assert_allclose(world.robot.external_wrench_estimate(), 0.0, atol=1e-12)
