import numpy as np
import pytest

from nudgebot.errors import NudgebotError
from nudgebot.scenario import load_builtin_scenario
from nudgebot.sim.push_aims import check_push_aims


def test_the_builtin_push_aims_where_the_arm_can_go():
    scenario = load_builtin_scenario("push_to_stove")
    check_push_aims(scenario.pushes, scenario.scene)  # no error


def test_a_push_toward_a_target_out_of_reach_names_the_rule():
    scenario = load_builtin_scenario("push_to_stove")
    target = scenario.pushes[0].to
    far = scenario.scene.with_position(target, np.array([5.0, 0.0, 0.5]))  # m world, far beyond the iiwa's reach
    with pytest.raises(NudgebotError, match=r"human\.push\[0\]\.to"):
        check_push_aims(scenario.pushes, far)
