"""What the scene loader accepts, the arm can act on: every action each object's category allows."""

import pytest

from nudgebot.errors import NudgebotError
from nudgebot.robot.reach import reachable
from nudgebot.task.actions import ActionDictionary, Verb, valid_actions
from nudgebot.task.reach_check import category_verbs, check_scene_reach, loading_arm, loading_for, lost_actions
from nudgebot.task.scene import Scene, SceneObject, kitchen, scene_from_mapping
from nudgebot.task.state import scene_after


def test_the_kitchen_allows_every_action_its_categories_allow_on_the_simulated_iiwa():
    assert lost_actions(kitchen(), "iiwa") == {}


def test_scenes_load_checked_for_the_arm_they_are_loaded_for():
    """An FR3 scene (objects 0.35 m from the base, inside the iiwa's fold) loads for the FR3 only."""
    data = {"objects": [{"name": "pot", "category": "A", "position": [0.35, 0.0, 0.15]},
                        {"name": "counter", "category": "B", "position": [0.5, -0.2, 0.15]}]}
    with pytest.raises(NudgebotError, match="outside the iiwa's reach"):
        scene_from_mapping(data)
    with loading_for("fr3"):
        assert loading_arm() == "fr3" and scene_from_mapping(data).names == ("pot", "counter")
    assert loading_arm() == "iiwa"


def test_in_every_state_of_the_cooking_task_the_kitchen_offers_every_valid_action():
    from nudgebot.task.task_file import resolve_task

    task = resolve_task("cooking_beans")
    for scene in task.states:
        dictionary = ActionDictionary(scene, reachable=reachable)
        assert dictionary.unreachable == (), [a.text for a in dictionary.unreachable]
        assert len(dictionary) + len(dictionary.aliases) == len(valid_actions(scene))


def test_every_object_of_the_kitchen_can_be_picked_placed_or_moved_over_from_rest():
    scene = kitchen()
    for obj in scene.objects:
        assert category_verbs(obj, scene) == {"A": (Verb.PICK, Verb.MOVE, Verb.TILT, Verb.UNTILT),
                                             "B": (Verb.PLACE, Verb.MOVE, Verb.TILT, Verb.UNTILT),
                                             "C": (Verb.MOVE,)}[obj.category]
    board = next(a for a in valid_actions(scene) if a.text == "pick 'cutting board'")
    assert board in ActionDictionary(scene, reachable=reachable)
    assert scene_after(scene, board).robot_holding == "cutting board"


def test_tilt_is_asked_only_where_there_is_a_second_container():
    lone = Scene((SceneObject("mug", "A", (0.55, 0.1, 0.0)), SceneObject("table", "B", (0.55, -0.2, 0.0))))
    assert [category_verbs(o, lone) for o in lone.objects] == [(Verb.PICK, Verb.MOVE), (Verb.PLACE, Verb.MOVE)]


def test_an_object_too_close_to_the_base_is_refused_in_one_line_naming_its_field_the_actions_and_why():
    data = {"scene": "kitchen", "objects": [{"name": "bowl", "category": "A", "position": [0.3, 0.05, 0.0]}]}
    with pytest.raises(NudgebotError) as error:
        scene_from_mapping(data, where="scenario")
    message = str(error.value)
    assert message.startswith("scenario: objects[0].position: 'bowl' at [0.3, 0.05, 0.0] is outside "
                              "the iiwa's reach for pick, move, tilt, untilt (pick puts the hand at [0.3, 0.05, 0.12], too close")
    assert "0.464 m" in message and "\n" not in message and "np." not in message


def test_a_built_in_object_moved_out_of_reach_is_named_as_the_scene_s():
    moved = kitchen().with_position("beans", (0.2, 0.2, 0.0))
    with pytest.raises(NudgebotError, match=r"^task: position: 'beans' at \[0.2, 0.2, 0.0\] is outside the iiwa's reach for move"):
        check_scene_reach(moved, where="task")


def test_the_fr3_is_checked_with_its_own_reach():
    """0.36 m from the base: inside the iiwa's fold, not the FR3's; the FR3 keeps its earlier envelope
    (0.66 m shoulder to wrist), so far objects are out of its reach."""
    close = Scene((SceneObject("tea", "C", (0.3, 0.2, 0.05)), SceneObject("spot", "B", (0.55, 0.2, 0.0))))
    assert list(lost_actions(close, "iiwa")) == ["tea"] and lost_actions(close, "fr3") == {}
    with pytest.raises(NudgebotError, match="outside the FR3's reach"):
        check_scene_reach(Scene((SceneObject("far", "C", (0.95, 0.0, 0.0)),)), "fr3")
