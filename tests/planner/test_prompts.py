"""The paper's prompts: golden files, appendix B sentences, the §II-D outcome sentence."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from nudgebot.errors import NudgebotError
from nudgebot.planner.prompts import PlannerState, hint_sentence, outcome_sentence, system_prompt, user_prompt
from nudgebot.task.actions import SemanticAction, valid_actions
from nudgebot.task.scene import kitchen

GOLDEN = Path(__file__).parent / "golden"

# Loaded by path: works whatever pytest's import mode, and the script stays runnable on its own.
_spec = importlib.util.spec_from_file_location("regenerate_golden", Path(__file__).with_name("regenerate_golden.py"))
regenerate_golden = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(regenerate_golden)

# Appendix B, Interaction 3 and 4 prompts, copied from the paper with "circular 'cooking pot'" removed.
PAPER_LIST = ("place 'on the stove', place 'on the counter', tilt 'cooking pot', untilt 'cooking pot', "
              "move 'gallon of water', move 'cooking pot', move 'on the stove', move 'on the counter'.")
PAPER_INTERACTION_3 = ("In the previous step, the human did not correct the robot's action. The robot is holding "
                       "'cooking pot'. The human is holding 'Nothing'. The robot is approaching 'Nothing'. The human "
                       "is approaching 'Nothing'. The available actions are: " + PAPER_LIST)
PAPER_INTERACTION_4 = ("In the previous step, the human corrected the robot's action by pushing it to: 'on the stove'. "
                       "The final action executed by the robot was: Move 'on the stove'. The robot is holding "
                       "'cooking pot'. The human is holding 'Nothing'. The robot is approaching 'on the counter'. "
                       "The human is approaching 'Nothing'. The available actions are: " + PAPER_LIST)


def a(text: str) -> SemanticAction:
    return SemanticAction.parse_text(text)


@pytest.mark.parametrize("name", sorted(regenerate_golden.cases()))
def test_golden_files_match(name):
    expected = (GOLDEN / name).read_text(encoding="utf-8")
    assert regenerate_golden.cases()[name] == expected, (
        f"{name} changed; if intended, run python tests/planner/regenerate_golden.py")


def test_interaction_3_reads_as_the_paper():
    assert user_prompt(regenerate_golden.INTERACTION_3) == PAPER_INTERACTION_3


def test_interaction_4_correction_reads_as_the_paper():
    assert user_prompt(regenerate_golden.INTERACTION_4) == PAPER_INTERACTION_4


def test_outcome_sentence_is_section_ii_d():
    assert outcome_sentence(a("place 'on the stove'"), "succeeded") == \
        'The last action, "Place on the stove" was executed successfully.'
    assert outcome_sentence(a("pick 'cooking pot'"), "failed") == \
        'The last action, "Pick cooking pot" was not executed successfully.'
    with pytest.raises(NudgebotError, match="succeeded, failed"):
        outcome_sentence(a("pick 'cooking pot'"), "ok")


def test_outcome_follows_correction_sentence_and_precedes_holdings():
    state = PlannerState(human_approaching="beans", last_action=a("place 'on the stove'"), last_outcome="succeeded",
                         valid_actions=(a("move 'on the stove'"), a("move 'in the sink'")))
    assert user_prompt(state) == (
        "In the previous step, the human did not correct the robot's action. The last action, \"Place on the stove\" "
        "was executed successfully. The robot is holding 'Nothing'. The human is holding 'Nothing'. The robot is "
        "approaching 'Nothing'. The human is approaching 'beans'. The available actions are: move 'on the stove', "
        "move 'in the sink'.")


def test_hint_is_appended_last():
    state = regenerate_golden.INTERACTION_3
    hint = hint_sentence(state, a("place 'on the stove'"))
    assert hint == ("Last time in this same situation (the robot holding 'cooking pot', the human holding 'Nothing', "
                    "the human approaching 'Nothing') the human corrected the robot to: place 'on the stove'. "
                    "Choose that action: # Place ; on the stove &")
    assert user_prompt(state, hint) == PAPER_INTERACTION_3 + " " + hint


def test_system_prompt_is_appendix_a_with_scene_items_and_co_carry():
    scene = kitchen()
    text = system_prompt(scene)
    for sentence in ("Role: You are a robotic assistant named ChefBot, tasked with aiding a human in the kitchen "
                     "environment.",
                     "Action Execution: Always begin actions with '#', separate commands and items with ';', and "
                     "conclude with '&'.",
                     "Example Command: # Pick ; cooking pot &",
                     "- One Command at a time.",
                     "Human Priority: Always prioritize assisting the human collaboratively and efficiently."):
        assert sentence in text
    assert "- Co-carry:" in text
    assert ("- Category B (Environment Items): 'on the stove', 'in the sink', 'on the counter'\n" in text)
    assert ("- Category C (Items without Mount): 'lettuce', 'chicken breast', 'beans'\n" in text)


def test_system_prompt_marks_heavy_items_and_empty_categories():
    text = system_prompt(regenerate_golden.paper_scene())
    assert "- Category C (Items without Mount): none" in text
    from nudgebot.task.scene import Scene, SceneObject
    heavy = Scene((SceneObject("stock pot", "A", (0.5, 0.0, 0.0), heavy=True),
                   SceneObject("on the stove", "B", (0.3, 0.3, 0.0))))
    assert "'stock pot' (heavy)" in system_prompt(heavy)


def test_state_from_scene_uses_the_scene_rules():
    scene = kitchen().with_holdings(robot="cooking pot", human="cutting board")
    state = PlannerState.from_scene(scene, human_approaching="beans")
    assert state.robot_holding == "cooking pot" and state.human_holding == "cutting board"
    assert state.valid_actions == tuple(valid_actions(scene))
    with pytest.raises(NudgebotError, match="comes from the scene"):
        PlannerState.from_scene(scene, robot_holding="x")


@pytest.mark.parametrize("fields, match", [
    ({"last_outcome": "done", "last_action": SemanticAction.parse_text("pick 'cooking pot'")}, "succeeded, failed"),
    ({"last_outcome": "succeeded"}, "needs the last_action"),
    ({"valid_actions": ("place 'on the stove'",)}, "SemanticAction items"),
    ({"valid_actions": "place 'on the stove'"}, "sequence of SemanticAction"),
    ({"valid_actions": (SemanticAction.parse_text("pick 'x'"),) * 2}, "duplicates"),
    ({"robot_holding": ""}, "object name or None"),
    ({"correction": "on the stove"}, "SemanticAction or None"),
])
def test_state_validation(fields, match):
    with pytest.raises(NudgebotError, match=match):
        PlannerState(**fields)


def test_state_dict_round_trip():
    state = regenerate_golden.INTERACTION_4
    assert PlannerState.from_dict(state.to_dict()) == state
    with pytest.raises(NudgebotError):
        PlannerState.from_dict({"valid_actions": "nope"})


def test_the_user_prompt_says_when_the_robot_and_the_person_carry_an_item_together():
    from nudgebot.task.scene import Scene, SceneObject

    scene = Scene((SceneObject("stock pot", "A", (0.6, 0.0, 0.0), heavy=True, mass_kg=3.0),
                   SceneObject("on the stove", "B", (0.5, 0.4, 0.0))), "stock pot", "stock pot")
    text = user_prompt(PlannerState.from_scene(scene))
    assert ("The robot is holding 'stock pot'. The human is holding 'stock pot'. The robot and the human are "
            "carrying 'stock pot' together (co-carry mode): the robot follows the human's lead.") in text
    alone = user_prompt(PlannerState.from_scene(scene.with_holdings(human=None)))
    assert "together" not in alone
