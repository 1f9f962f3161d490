"""The planner's prompts: the paper's system prompt and its user-prompt sentences.

The system prompt is the paper's appendix A as plain text, with two additions:
the scene's own objects listed by category (the paper's prompt "specifies the
objects in the world", §II-D) and the co-carry ability (§II-A names it; the
appendix omits it).

The user prompt is built from a :class:`PlannerState` with the sentences of the
paper's appendix B and §II-D, e.g.::

    In the previous step, the human did not correct the robot's action. The robot
    is holding 'cooking pot'. The human is holding 'Nothing'. The robot is
    approaching 'Nothing'. The human is approaching 'Nothing'. The available
    actions are: place 'on the stove', place 'on the counter', ...
"""

from __future__ import annotations

from nudgebot.errors import NudgebotError
from nudgebot.task.actions import SemanticAction
from nudgebot.task.scene import Scene
from nudgebot.task.state import OUTCOMES, PlannerState

NOTHING = "Nothing"  # the paper's word for "no object"


_SYSTEM_HEAD = """\
Role: You are a robotic assistant named ChefBot, tasked with aiding a human in the kitchen environment.

Objective: Your mission is to facilitate kitchen tasks effectively, focusing on optimal interaction with items and the environment.

Item Categories:
- Category A (Items with Mount): These are items the robot can pick up, typically containers. (Examples: 'gallon of water', 'cooking pot', 'cutting board')
- Category B (Environment Items): Places where items can be set down when held. (Examples: 'on the stove', 'in the sink', 'on the counter')
- Category C (Items without Mount): Food items that can only be manipulated when placed atop a Category A item. (Examples: 'lettuce', 'chicken breast', 'beans')
"""

_SYSTEM_TAIL = """\
Abilities:
- Pick: Executable only when the robot is empty-handed and over a Category A item, combining Move and Pick actions.
- Move: Allows navigation over any item.
- Place: Places items in hand at a Category B location. Placement should be generic, not specific.
- Tilt/Untilt: Enables tilting objects held over a Category A item and subsequently reverting them to their original state.
- Co-carry: Executable only when the robot is holding a heavy item; enters co-carry mode, in which the robot helps the human carry the heavy item, following the human's lead.

Operation Instructions:
- Feedback Learning: Absorb lessons from human corrections and action feedback to refine actions independently of direct interventions.
- Action Execution: Always begin actions with '#', separate commands and items with ';', and conclude with '&'.
- Response Requirement: Every action response must include a reasoning step, clarifying the robot's decision-making process.

Example Command: # Pick ; cooking pot &

Special Notes:
- One Command at a time.
- Human corrections: Human will directly correct you to the right place. If last time human corrected you on the stove, next time when the same state happens, considering the command "go to the stove".
- Interaction history and feedback on action results are provided. Use this information to improve performance.
- Human Priority: Always prioritize assisting the human collaboratively and efficiently."""

_CATEGORY_TITLES = {"A": "Category A (Items with Mount)", "B": "Category B (Environment Items)",
                    "C": "Category C (Items without Mount)"}


def scene_items_text(scene: Scene) -> str:
    """The scene's objects by category, one line per category; heavy items are marked."""
    lines = ["Items in this scene:"]
    for category, title in _CATEGORY_TITLES.items():
        names = [f"'{o.name}'" + (" (heavy)" if o.heavy else "") for o in scene.of_category(category)]
        lines.append(f"- {title}: {', '.join(names) if names else 'none'}")
    return "\n".join(lines) + "\n"


def system_prompt(scene: Scene) -> str:
    """The paper's system prompt (appendix A) with this scene's objects and the co-carry ability."""
    if not isinstance(scene, Scene):
        raise NudgebotError(f"system_prompt: expected a Scene, got {type(scene).__name__}")
    return f"{_SYSTEM_HEAD}\n{scene_items_text(scene)}\n{_SYSTEM_TAIL}"


# ---------------------------------------------------------------- user prompt

def _name(value: str | None) -> str:
    return NOTHING if value is None else value


def executed_text(action: SemanticAction) -> str:
    """Appendix B's form of an executed action: ``Move 'on the stove'``."""
    return f"{action.verb.title} '{action.item}'"


def outcome_sentence(action: SemanticAction, outcome: str) -> str:
    """§II-D: ``The last action, "Place on the stove" was executed successfully.``"""
    if outcome not in OUTCOMES:
        raise NudgebotError(f"outcome: expected one of succeeded, failed, got {outcome!r}")
    verdict = "was executed successfully" if outcome == "succeeded" else "was not executed successfully"
    return f'The last action, "{action.verb.title} {action.item}" {verdict}.'


def situation_text(robot_holding: str | None, human_holding: str | None, human_approaching: str | None) -> str:
    """The situation a remembered correction belongs to, as a phrase."""
    return (f"the robot holding '{_name(robot_holding)}', the human holding '{_name(human_holding)}', "
            f"the human approaching '{_name(human_approaching)}'")


def hint_sentence(state: PlannerState, action: SemanticAction, accepted: bool = False) -> str:
    """The correction-memory hint (the retrieval the paper names as future work); ``accepted``: the
    remembered action is one the robot did there and the person let run, not a correction."""
    situation = situation_text(state.robot_holding, state.human_holding, state.human_approaching)
    what = (f"the robot did {action.text} and the human let it run" if accepted
            else f"the human corrected the robot to: {action.text}")
    # the reply form spelled out: a small model copies a token sequence far more reliably
    # than it maps "tilt 'cooking pot'" onto "# Tilt ; cooking pot &"
    return f"Last time in this same situation ({situation}) {what}. Choose that action: {action.reply}"


def actions_text(actions: tuple[SemanticAction, ...]) -> str:
    return ", ".join(a.text for a in actions) if actions else "none"


def user_prompt(state: PlannerState, hint: str | None = None) -> str:
    """The user prompt for one query, as one paragraph (paper, appendix B); ``hint`` is appended."""
    if not isinstance(state, PlannerState):
        raise NudgebotError(f"user_prompt: expected a PlannerState, got {type(state).__name__}")
    sentences: list[str] = []
    if state.correction is None:
        sentences.append("In the previous step, the human did not correct the robot's action.")
    else:
        sentences.append("In the previous step, the human corrected the robot's action by pushing it to: "
                         f"'{state.correction.item}'.")
        if state.executed is not None:
            sentences.append(f"The final action executed by the robot was: {executed_text(state.executed)}.")
    if state.last_action is not None and state.last_outcome is not None:
        sentences.append(outcome_sentence(state.last_action, state.last_outcome))
    sentences += [
        f"The robot is holding '{_name(state.robot_holding)}'.",
        f"The human is holding '{_name(state.human_holding)}'.",
        *([f"The robot and the human are carrying '{state.robot_holding}' together (co-carry mode): "
           f"the robot follows the human's lead."]
          if state.robot_holding is not None and state.robot_holding == state.human_holding else []),
        f"The robot is approaching '{_name(state.robot_approaching)}'.",
        f"The human is approaching '{_name(state.human_approaching)}'.",
        f"The available actions are: {actions_text(state.valid_actions)}.",
    ]
    if hint:
        sentences.append(hint)
    return " ".join(sentences)


def retry_message(reason: str, state: PlannerState) -> str:
    """The short follow-up after a rejected reply: what was wrong and what is valid."""
    return (f"Your reply could not be executed: {reason}. Reply with a short reasoning and exactly one "
            f"command of the form # Verb ; item & chosen from the available actions: "
            f"{actions_text(state.valid_actions)}.")
