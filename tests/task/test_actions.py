import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nudgebot.errors import NudgebotError
from nudgebot.geometry import average_quat, quat_angle
from nudgebot.task.actions import (
    DOWN_QUAT,
    ActionDictionary,
    ActionGeometry,
    SemanticAction,
    Verb,
    attractor_for,
    holding_after,
    pose_distance_sq,
    valid_actions,
)
from nudgebot.task.scene import Scene, SceneObject, kitchen


def paper_example_scene() -> Scene:
    """Appendix B, interaction 3: the objects the paper's action list implies; robot holds the pot."""
    return Scene((
        SceneObject("gallon of water", "A", (0.42, -0.38, 0.0)),
        SceneObject("cooking pot", "A", (0.62, 0.02, 0.0)),
        SceneObject("on the stove", "B", (0.36, 0.42, 0.0)),
        SceneObject("on the counter", "B", (0.66, -0.26, 0.0)),
    ), robot_holding="cooking pot")


def test_paper_example_state_yields_the_papers_kinds_of_actions():
    texts = [a.text for a in valid_actions(paper_example_scene())]
    # the paper lists: place stove/counter, tilt, untilt, (circular), move ... — nudgebot has no 'circular'
    assert {a.split(" ")[0] for a in texts} == {"place", "tilt", "untilt", "move"}
    assert texts[:2] == ["place 'on the stove'", "place 'on the counter'"]
    assert "tilt 'gallon of water'" in texts and "untilt 'gallon of water'" in texts
    assert "move 'on the stove'" in texts and "move 'gallon of water'" in texts
    assert not any(a.startswith("pick") for a in texts)


def test_empty_handed_robot_can_pick_category_a_not_held_by_the_human():
    scene = kitchen().with_holdings(human="cutting board")
    verbs = {a.verb for a in valid_actions(scene)}
    assert verbs == {Verb.PICK, Verb.MOVE}
    picks = {a.item for a in valid_actions(scene) if a.verb is Verb.PICK}
    assert picks == {"gallon of water", "cooking pot"}
    moves = {a.item for a in valid_actions(scene) if a.verb is Verb.MOVE}
    assert moves == set(scene.names)  # move: over any item


def test_co_carry_only_for_a_heavy_held_item():
    scene = Scene((SceneObject("pot of stock", "A", (0.5, 0.1, 0.0), heavy=True),
                   SceneObject("on the stove", "B", (0.4, 0.4, 0.0))), robot_holding="pot of stock")
    assert SemanticAction(Verb.CO_CARRY, "pot of stock") in valid_actions(scene)
    assert not any(a.verb is Verb.CO_CARRY for a in valid_actions(kitchen().with_holdings(robot="cooking pot")))


def test_rendering_as_the_paper_writes_it():
    action = SemanticAction(Verb.PLACE, "on the stove")
    assert action.text == "place 'on the stove'"
    assert action.reply == "# Place ; on the stove &"
    assert SemanticAction(Verb.CO_CARRY, "pot").reply == "# Co-carry ; pot &"
    assert SemanticAction.parse_text("place 'on the stove'") == action
    assert Verb.parse("CO_CARRY") is Verb.CO_CARRY
    with pytest.raises(NudgebotError, match="expected one of"):
        Verb.parse("juggle")


@pytest.mark.parametrize("holding", [None, "cooking pot", "gallon of water"])
def test_dictionary_round_trip_is_the_identity(holding):
    dictionary = ActionDictionary(kitchen().with_holdings(robot=holding))
    for action in dictionary.semantic:
        ds = dictionary.to_ds(action)
        assert dictionary.to_semantic(ds) == action
        assert dictionary.semantic[dictionary.nearest(ds.position, ds.orientation)] == action
    assert len(set(dictionary.ds)) == len(dictionary)  # every attractor distinct


def test_nearest_attractor_of_a_perturbed_estimate():
    dictionary = ActionDictionary(kitchen().with_holdings(robot="cooking pot"))
    stove = dictionary.to_ds(SemanticAction(Verb.PLACE, "on the stove"))
    estimate = stove.position + np.array([0.03, -0.02, 0.01])
    assert dictionary.semantic[dictionary.nearest(estimate, stove.orientation)] == SemanticAction(Verb.PLACE, "on the stove")
    # the verb of the planner's action is kept on the object the person pushed to ...
    planned = SemanticAction(Verb.PLACE, "on the counter")
    near_place = stove.position + np.array([0.0, 0.0, 0.04])
    assert dictionary.correction_target(near_place, stove.orientation, planned) == SemanticAction(Verb.PLACE, "on the stove")
    # ... unless the estimate sits clearly on another verb's attractor (the paper's "Move 'on the stove'")
    moved_over = dictionary.to_ds(SemanticAction(Verb.MOVE, "on the stove")).position
    assert dictionary.correction_target(moved_over, stove.orientation, planned) == SemanticAction(Verb.MOVE, "on the stove")
    assert dictionary.correction_target(moved_over, stove.orientation, None) == SemanticAction(Verb.MOVE, "on the stove")


def test_a_twist_between_tilt_and_untilt_is_read_by_orientation_alone():
    dictionary = ActionDictionary(kitchen().with_holdings(robot="gallon of water"))
    tilt = dictionary.to_ds(SemanticAction(Verb.TILT, "cooking pot"))
    untilt = dictionary.to_ds(SemanticAction(Verb.UNTILT, "cooking pot"))
    # an estimate two thirds of the way from tilted back to level: within the verb margin of
    # tilt, but the person twisted the hand, so the planner's verb is not kept
    between = average_quat(np.stack([tilt.orientation, untilt.orientation]), np.array([1 / 3, 2 / 3]))
    distances = dictionary.distances(untilt.position, between)
    assert distances[dictionary.index(SemanticAction(Verb.TILT, "cooking pot"))] < 0.03
    planned = SemanticAction(Verb.TILT, "cooking pot")
    assert dictionary.correction_target(untilt.position, between, planned) == SemanticAction(Verb.UNTILT, "cooking pot")


def test_tilt_attractor_is_tilted_by_20_degrees():
    scene = kitchen().with_holdings(robot="gallon of water")
    tilt = attractor_for(SemanticAction(Verb.TILT, "cooking pot"), scene)
    untilt = attractor_for(SemanticAction(Verb.UNTILT, "cooking pot"), scene)
    assert np.degrees(quat_angle(tilt.orientation, untilt.orientation)) == pytest.approx(20.0)
    np.testing.assert_allclose(tilt.position, untilt.position)


def test_invalid_action_lookup_names_the_valid_ones():
    dictionary = ActionDictionary(kitchen())
    with pytest.raises(NudgebotError, match="not valid here; expected one of: pick"):
        dictionary.to_ds(SemanticAction(Verb.PLACE, "on the stove"))


def test_pose_distance_is_zero_on_itself_and_weights_rotation():
    q = DOWN_QUAT
    assert pose_distance_sq(np.zeros(3), q, np.zeros(3), -q, 0.1) == 0.0
    tilted = attractor_for(SemanticAction(Verb.TILT, "cooking pot"), kitchen().with_holdings(robot="gallon of water"))
    d = np.sqrt(pose_distance_sq(np.zeros(3), q, np.zeros(3), tilted.orientation, 0.1))
    assert d == pytest.approx(0.1 * np.radians(20), rel=0.01)  # chord ≈ angle


def test_geometry_validation():
    with pytest.raises(NudgebotError, match="different heights"):
        ActionGeometry(move_height_m=0.12)
    with pytest.raises(NudgebotError, match="tilt_deg"):
        ActionGeometry(tilt_deg=0)


def test_holding_after_an_action():
    pot = SemanticAction(Verb.PICK, "cooking pot")
    stove = SemanticAction(Verb.PLACE, "on the stove")
    tilt = SemanticAction(Verb.TILT, "gallon of water")
    assert holding_after(pot, None) == "cooking pot"
    assert holding_after(stove, "cooking pot") is None
    assert holding_after(tilt, "cooking pot") == "cooking pot"
    assert holding_after(SemanticAction(Verb.MOVE, "beans"), None) is None


def _states(seed: int, steps: int):
    """The kitchen's states along a random valid action sequence (scene_after each step)."""
    from nudgebot.task.state import scene_after

    rng = np.random.default_rng(seed)
    scene = kitchen()
    yield scene
    for _ in range(steps):
        options = valid_actions(scene)
        scene = scene_after(scene, options[int(rng.integers(len(options)))])
        yield scene


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_the_dictionary_is_a_bijection_in_every_state_a_random_sequence_reaches(seed):
    for scene in _states(seed, 8):
        dictionary = ActionDictionary(scene)
        for action in valid_actions(scene):
            assert action in dictionary
            name = dictionary.canonical(action)
            assert dictionary.to_semantic(dictionary.to_ds(action)) == name
            assert dictionary.to_semantic(dictionary.to_ds(name)) == name
        ds = dictionary.ds
        assert not any(ds[i].same_attractor(ds[j]) for i in range(len(ds)) for j in range(i))
        assert set(dictionary.aliases.values()) <= set(dictionary.semantic)


def test_a_pot_standing_on_the_stove_is_moved_over_under_one_name():
    from nudgebot.task.state import scene_after

    scene = scene_after(kitchen().with_holdings(robot="cooking pot"), SemanticAction(Verb.PLACE, "on the stove"))
    dictionary = ActionDictionary(scene)
    over_pot, over_stove = SemanticAction(Verb.MOVE, "cooking pot"), SemanticAction(Verb.MOVE, "on the stove")
    assert dictionary.to_ds(over_pot).same_attractor(dictionary.to_ds(over_stove))
    name = dictionary.canonical(over_stove)
    assert {over_pot, over_stove} == {name, *dictionary.aliases} & {over_pot, over_stove}
    assert (over_pot in dictionary.semantic) != (over_stove in dictionary.semantic)  # the planner sees one
    assert dictionary.to_semantic(dictionary.to_ds(over_stove)) == dictionary.to_semantic(dictionary.to_ds(over_pot))


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), offset=st.tuples(*[st.floats(-0.06, 0.06)] * 3))
def test_a_correction_is_always_a_name_the_planner_is_offered(seed, offset):
    # planned by any valid name (an alias too), an estimate near any attractor: the correction is the
    # motion's one name, which the planner's valid-action list holds
    rng = np.random.default_rng(seed)
    for scene in _states(seed, 6):
        dictionary = ActionDictionary(scene)
        options = valid_actions(scene)
        planned = options[int(rng.integers(len(options)))]
        near = dictionary.ds[int(rng.integers(len(dictionary)))]
        target = dictionary.correction_target(near.position + np.array(offset), near.orientation, planned,
                                              verb_margin_m=0.1)
        assert target in dictionary.semantic
        # turned down in the step (its correction failed under the push): the next one, never it again;
        # everything turned down: the nearest all the same
        if len({dictionary.index(a) for a in dictionary.semantic}) > 1:
            second = dictionary.correction_target(near.position + np.array(offset), near.orientation, planned,
                                                  verb_margin_m=0.1, exclude={target})
            assert second in dictionary.semantic and dictionary.index(second) != dictionary.index(target)
        assert dictionary.correction_target(near.position + np.array(offset), near.orientation, planned,
                                            verb_margin_m=0.1, exclude=set(dictionary.semantic)) == target


def test_a_same_verb_correction_onto_an_alias_is_given_its_one_name():
    from nudgebot.task.state import scene_after

    on_stove = scene_after(kitchen().with_holdings(robot="cooking pot"), SemanticAction(Verb.PLACE, "on the stove"))
    scene = scene_after(on_stove, SemanticAction(Verb.PICK, "gallon of water"))
    dictionary = ActionDictionary(scene)
    over_stove = SemanticAction(Verb.MOVE, "on the stove")
    assert over_stove in dictionary.aliases                              # move 'cooking pot' names it
    place = dictionary.to_ds(SemanticAction(Verb.PLACE, "on the stove"))
    estimate = place.position + np.array([0.0, 0.0, 0.02])               # nearest: the place
    target = dictionary.correction_target(estimate, place.orientation, SemanticAction(Verb.MOVE, "beans"),
                                          verb_margin_m=0.1)
    assert target == dictionary.canonical(over_stove) == SemanticAction(Verb.MOVE, "cooking pot")
