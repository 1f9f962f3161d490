"""The planner's state now and after a running action: holdings, moved objects, useful actions."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nudgebot.errors import NudgebotError
from nudgebot.task.actions import ActionDictionary, SemanticAction, Verb
from nudgebot.task.scene import kitchen
from nudgebot.task.state import (
    PlannerState,
    at_attractor,
    at_attractor_one,
    expected_state,
    placements_of,
    scene_after,
    useful_actions,
)

PLACE_STOVE = SemanticAction(Verb.PLACE, "on the stove")
PICK_POT = SemanticAction(Verb.PICK, "cooking pot")


def test_scene_after_a_pick_holds_the_item_and_after_a_place_it_stands_there():
    empty = kitchen()
    picked = scene_after(empty, PICK_POT)
    assert picked.robot_holding == "cooking pot"
    assert picked["cooking pot"].position == empty["cooking pot"].position  # moves with the hand later
    placed = scene_after(picked, PLACE_STOVE)
    assert placed.robot_holding is None
    assert placed["cooking pot"].position == empty["on the stove"].position
    moved = scene_after(picked, SemanticAction(Verb.MOVE, "beans"))
    assert moved.robot_holding == "cooking pot" and moved["cooking pot"].position == empty["cooking pot"].position


def test_useful_actions_leave_out_the_one_the_arm_already_holds():
    dictionary = ActionDictionary(kitchen().with_holdings(robot="cooking pot"))
    there = dictionary.to_ds(PLACE_STOVE)
    kept = useful_actions(dictionary, there.position, there.orientation, 0.02, 0.06)
    assert set(kept) == set(dictionary.semantic) - {PLACE_STOVE}
    # 5 cm away the arm holds no attractor: every action is useful
    assert useful_actions(dictionary, there.position + [0.05, 0.0, 0.0], there.orientation, 0.02, 0.06) \
        == tuple(dictionary.semantic)
    arrays = dictionary.arrays
    done = at_attractor(arrays.position, arrays.orientation, there.position, there.orientation, 0.02, 0.06)
    assert done.shape == (len(dictionary.semantic),) and done.dtype == bool and done.sum() >= 1


def test_expected_state_after_placing_the_pot_on_the_stove():
    scene = kitchen().with_holdings(robot="cooking pot")
    attractor = ActionDictionary(scene).to_ds(PLACE_STOVE)
    state = expected_state(scene, PLACE_STOVE, False, attractor, "beans", 0.02, 0.06)
    assert (state.robot_holding, state.robot_approaching, state.human_approaching) == (None, "on the stove", "beans")
    assert (state.last_action, state.last_outcome, state.correction, state.executed) == \
        (PLACE_STOVE, "succeeded", None, None)
    assert PICK_POT in state.valid_actions  # empty-handed again; the pot now stands on the stove
    corrected = expected_state(scene, PLACE_STOVE, True, attractor, None, 0.02, 0.06)
    assert corrected.correction == PLACE_STOVE and corrected.executed == PLACE_STOVE


@settings(max_examples=300, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(0.0, 0.2), st.floats(0.0, 1.0))
def test_the_scalar_attractor_check_agrees_with_the_batched_one(seed, position_m, angle_rad):
    rng = np.random.default_rng(seed)
    position, ee_position = rng.normal(0, 0.1, 3), rng.normal(0, 0.1, 3)
    orientation = rng.normal(size=4)
    orientation /= np.linalg.norm(orientation)
    # near the attractor's orientation, either hemisphere, often within the tolerance
    ee_quat = orientation * rng.choice([-1.0, 1.0]) + rng.normal(0, 0.2, 4)
    ee_quat /= np.linalg.norm(ee_quat)
    want = bool(at_attractor(position, orientation, ee_position, ee_quat, position_m, angle_rad))
    assert at_attractor_one(position, orientation, ee_position, ee_quat, position_m, angle_rad) is want
    assert at_attractor_one(position, orientation, position, orientation, 1e-9, 1e-6)  # there (acos: ~1e-8 rad)


def test_placements_say_where_each_container_nobody_holds_stands():

    scene = kitchen()
    assert placements_of(scene) == (("cooking pot", None), ("cutting board", None), ("gallon of water", None))
    held = scene_after(scene, SemanticAction.parse_text("pick 'cooking pot'"))
    assert [name for name, _ in placements_of(held)] == ["cutting board", "gallon of water"]
    placed = scene_after(held, SemanticAction.parse_text("place 'on the stove'"))
    assert dict(placements_of(placed))["cooking pot"] == "on the stove"
    state = PlannerState.from_scene(placed)
    assert state.placements == placements_of(placed)
    assert PlannerState.from_dict(state.to_dict()) == state
    assert PlannerState.from_dict({k: v for k, v in state.to_dict().items() if k != "placements"}).placements == ()
    with pytest.raises(NudgebotError, match="placements"):
        PlannerState(placements=(("pot", "stove"), ("pot", None)))
    with pytest.raises(NudgebotError, match="placements"):
        PlannerState(placements=(("pot",),))
