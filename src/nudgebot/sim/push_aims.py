"""Whether a scenario's pushes aim where the simulated iiwa can go: checked when a simulated session is
built, so a push toward an unreachable pose is a configuration error, not a person pushing in vain."""

from __future__ import annotations

from nudgebot._checks import plain_floats
from nudgebot.errors import NudgebotError
from nudgebot.robot.reach import why_unreachable
from nudgebot.scenario import PushRule
from nudgebot.task.actions import SemanticAction, Verb, attractor_pose
from nudgebot.task.scene import Scene

__all__ = ["check_push_aim", "check_push_aims"]


def check_push_aims(rules: tuple[PushRule, ...], scene: Scene) -> None:
    """Every push of ``rules`` aims where the simulated iiwa can go, else a NudgebotError naming it."""
    for i, rule in enumerate(rules):
        check_push_aim(rule.when, rule.to, scene, f"human.push[{i}].to")


def check_push_aim(when: SemanticAction, to: str, scene: Scene, where: str) -> None:
    """The person pushes the hand to ``when``'s verb on ``to``, or over it: one of them must be reachable."""
    reasons = []
    for verb in dict.fromkeys((when.verb, Verb.MOVE)):
        position, orientation = attractor_pose(verb, scene[to].position)
        why = why_unreachable(position, orientation)
        if why is None:
            return
        reasons.append(f"{verb.value} at {plain_floats(position)} is {why}")
    raise NudgebotError(f"{where}: {to!r} at {plain_floats(scene[to].position)}: the person would push the hand where "
                        f"the arm cannot go ({'; '.join(reasons)}); expected an object the arm can reach")
