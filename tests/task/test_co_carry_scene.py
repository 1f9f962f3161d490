"""Co-carry in the scene, the valid actions, the predicted state and the world's bookkeeping."""

import numpy as np
import pytest

from nudgebot.errors import NudgebotError
from nudgebot.task.actions import SemanticAction, Verb, valid_actions
from nudgebot.task.scene import Scene, SceneObject, kitchen
from nudgebot.task.state import scene_after
from nudgebot.task.world import ObjectWorld


def heavy_kitchen(**holdings) -> Scene:
    objects = tuple(SceneObject(o.name, o.category, o.position, heavy=True, mass_kg=3.0) if o.name == "cooking pot"
                    else o for o in kitchen().objects)
    return Scene(objects).with_holdings(**holdings)


def test_both_holding_a_heavy_item_is_co_carry_and_a_light_one_is_refused():
    scene = heavy_kitchen(robot="cooking pot", human="cooking pot")
    assert scene.co_carried == "cooking pot"
    assert heavy_kitchen(robot="cooking pot").co_carried is None
    with pytest.raises(NudgebotError, match="only a heavy item"):
        kitchen().with_holdings(robot="gallon of water", human="gallon of water")


def test_in_co_carry_only_place_and_move_are_offered():
    before = valid_actions(heavy_kitchen(robot="cooking pot"))
    assert SemanticAction(Verb.CO_CARRY, "cooking pot") in before
    during = valid_actions(heavy_kitchen(robot="cooking pot", human="cooking pot"))
    assert {a.verb for a in during} == {Verb.PLACE, Verb.MOVE}
    assert SemanticAction(Verb.MOVE, "cutting board") in during
    assert SemanticAction(Verb.PLACE, "on the stove") in during


def test_co_carry_makes_the_person_hold_the_item_and_placing_it_ends_the_mode():
    scene = heavy_kitchen(robot="cooking pot")
    carried = scene_after(scene, SemanticAction(Verb.CO_CARRY, "cooking pot"))
    assert (carried.robot_holding, carried.human_holding) == ("cooking pot", "cooking pot")
    moved = scene_after(carried, SemanticAction(Verb.MOVE, "cutting board"))
    assert moved.co_carried == "cooking pot"
    placed = scene_after(carried, SemanticAction(Verb.PLACE, "on the stove"))
    assert (placed.robot_holding, placed.human_holding) == (None, None)
    assert placed["cooking pot"].position == scene["on the stove"].position


def test_the_world_enters_co_carry_and_ends_it_on_a_place_or_when_the_person_lets_go():
    world = ObjectWorld(heavy_kitchen(robot="cooking pot"))
    hand = np.array([0.6, 0.1, 0.3])
    assert world.apply_effect(SemanticAction(Verb.CO_CARRY, "cooking pot"), hand) == "co-carry"
    assert world.scene.co_carried == "cooking pot"
    assert world.let_go() == "cooking pot"
    assert (world.robot_holding, world.human_holding) == ("cooking pot", None)
    assert world.let_go() is None                       # nothing carried together any more
    world.apply_effect(SemanticAction(Verb.CO_CARRY, "cooking pot"), hand)
    assert world.apply_effect(SemanticAction(Verb.PLACE, "on the stove"), hand) == "released"
    assert (world.robot_holding, world.human_holding) == (None, None)
    with pytest.raises(NudgebotError, match="co-carry"):
        world.apply_effect(SemanticAction(Verb.CO_CARRY, "cooking pot"), hand)
