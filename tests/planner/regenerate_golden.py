"""Regenerate the planner's golden prompt files: ``python tests/planner/regenerate_golden.py``.

The cases are the paper's appendix B interactions 3 and 4 (robot holding the
cooking pot). Their scene holds exactly the objects the paper's action list
names: 'gallon of water' and 'cooking pot' (category A), 'on the stove' and
'on the counter' (category B). The golden test imports ``CASES`` from here, so
the files and the test can never describe different states.
"""

from __future__ import annotations

import sys
from pathlib import Path

try:
    import nudgebot  # noqa: F401
except ImportError:  # run from a checkout without installing
    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "src"))

from nudgebot.planner.prompts import PlannerState, system_prompt, user_prompt
from nudgebot.task.actions import SemanticAction
from nudgebot.task.scene import Scene, SceneObject

GOLDEN_DIR = Path(__file__).resolve().parent / "golden"


def paper_scene() -> Scene:
    return Scene(objects=(
        SceneObject("gallon of water", "A", (0.42, -0.38, 0.0)),
        SceneObject("cooking pot", "A", (0.62, 0.02, 0.0)),
        SceneObject("on the stove", "B", (0.36, 0.42, 0.0)),
        SceneObject("on the counter", "B", (0.66, -0.26, 0.0)),
    ), robot_holding="cooking pot")


# The paper's list, in its order, minus "circular 'cooking pot'": nudgebot has no
# circular action. (nudgebot's own rules, actions.valid_actions, also differ: they
# tilt over *another* category-A item and never move over the held one; the paper's
# list is used verbatim here so the golden prompt reads as the paper's.)
PAPER_ACTIONS = tuple(SemanticAction.parse_text(text) for text in (
    "place 'on the stove'", "place 'on the counter'", "tilt 'cooking pot'", "untilt 'cooking pot'",
    "move 'gallon of water'", "move 'cooking pot'", "move 'on the stove'", "move 'on the counter'"))

INTERACTION_3 = PlannerState(robot_holding="cooking pot", valid_actions=PAPER_ACTIONS)
INTERACTION_4 = PlannerState(robot_holding="cooking pot", robot_approaching="on the counter",
                             correction=SemanticAction.parse_text("place 'on the stove'"),
                             executed=SemanticAction.parse_text("move 'on the stove'"),
                             valid_actions=PAPER_ACTIONS)


def cases() -> dict[str, str]:
    """Golden file name -> its expected content."""
    return {
        "system_prompt.txt": system_prompt(paper_scene()) + "\n",
        "interaction3_user.txt": user_prompt(INTERACTION_3) + "\n",
        "interaction4_user.txt": user_prompt(INTERACTION_4) + "\n",
    }


def main() -> int:
    GOLDEN_DIR.mkdir(exist_ok=True)
    for name, text in cases().items():
        (GOLDEN_DIR / name).write_text(text, encoding="utf-8")
        print(f"wrote {GOLDEN_DIR / name}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
