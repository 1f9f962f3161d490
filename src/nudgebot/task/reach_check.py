"""What a scene's objects let an arm do: each object's actions, as its category allows them, that
the arm reaches (docs/scenarios.md "Where objects may stand").

Category A (a container) allows pick and move over it, and, while another container is held, tilt
and untilt over it; B (a place) allows place and move, and tilt and untilt over a container set down
there; C (food) allows move. An action is lost when
its attractor is out of the arm's reach (:func:`nudgebot.robot.reach.why_unreachable_many`): the
scene loader refuses it, in one line naming the object, its field, the actions lost and why.

Below the scene module, which calls it: a scene here is anything with ``objects`` (each with
``name``, ``category``, ``position``), such as :class:`nudgebot.task.scene.Scene`.
"""

from __future__ import annotations

import contextlib
import contextvars
from typing import Iterator, NamedTuple

import numpy as np

from nudgebot.errors import NudgebotError
from nudgebot.robot.reach import why_unreachable_many
from nudgebot.task.attractors import ActionGeometry, Verb, attractor_pose

__all__ = ["ARM_NAMES", "Lost", "category_verbs", "check_scene_reach", "loading_arm", "loading_for", "lost_actions"]

ARM_NAMES = {"iiwa": "iiwa", "fr3": "FR3"}
# the arm a scene being loaded is checked for: the simulated iiwa unless a command runs another
_LOADING_ARM: contextvars.ContextVar[str] = contextvars.ContextVar("loading_arm", default="iiwa")


def loading_arm() -> str:
    """The arm scenes are checked for while loading (:func:`loading_for`; the iiwa by default)."""
    return _LOADING_ARM.get()


@contextlib.contextmanager
def loading_for(arm: str) -> Iterator[None]:
    """Within the block, scene files load checked for ``arm`` ("iiwa" or "fr3")."""
    if arm.lower() not in ARM_NAMES:
        raise NudgebotError(f"arm {arm!r}: expected one of {sorted(ARM_NAMES)}")
    token = _LOADING_ARM.set(arm.lower())
    try:
        yield
    finally:
        _LOADING_ARM.reset(token)


class Lost(NamedTuple):
    """An action an object's category allows that the arm cannot do: its verb, where it would put
    the hand (3,) m, and why (a sentence)."""

    verb: Verb
    hand_at: np.ndarray
    why: str


def category_verbs(obj, scene) -> tuple[Verb, ...]:
    """The verbs an object's category allows in ``scene``: tilt and untilt over a container need
    another one to pour from (over a place: a container set down there)."""
    containers = sum(o.category == "A" for o in scene.objects)
    if obj.category == "A":
        return (Verb.PICK, Verb.MOVE) + ((Verb.TILT, Verb.UNTILT) if containers > 1 else ())
    if obj.category == "B":
        return (Verb.PLACE, Verb.MOVE) + ((Verb.TILT, Verb.UNTILT) if containers > 1 else ())
    return (Verb.MOVE,)


def lost_actions(scene, arm: str = "iiwa", geometry: ActionGeometry = ActionGeometry()
                 ) -> dict[str, list[Lost]]:
    """For each object that loses any: the actions its category allows that ``arm`` cannot do."""
    asked = [(obj.name, verb, *attractor_pose(verb, obj.position, geometry))
             for obj in scene.objects for verb in category_verbs(obj, scene)]
    if not asked:
        return {}
    reasons = why_unreachable_many(np.array([a[2] for a in asked]), np.array([a[3] for a in asked]), arm)
    lost: dict[str, list[Lost]] = {}
    for (name, verb, position, _), why in zip(asked, reasons):
        if why is not None:
            lost.setdefault(name, []).append(Lost(verb, position, why))
    return lost


def _plain(values) -> str:
    return str([round(float(v), 4) for v in values])


def check_scene_reach(scene, arm: str = "iiwa", where: str = "scene", fields=None,
                      geometry: ActionGeometry = ActionGeometry()):
    """``scene`` if ``arm`` can do every action each object's category allows; else a NudgebotError,
    one line naming the first such object, its field (``fields[name]``, e.g. ``objects[2].position``,
    if given), its position, the actions lost and why."""
    lost = lost_actions(scene, arm, geometry)
    for obj in scene.objects:
        if obj.name in lost:
            field = fields[obj.name] if fields and obj.name in fields else "position"
            first = lost[obj.name][0]
            verbs = ", ".join(item.verb.value for item in lost[obj.name])
            allowed = ", ".join(v.value for v in category_verbs(obj, scene))
            name = ARM_NAMES.get(arm.lower(), arm)
            raise NudgebotError(
                f"{where}: {field}: {obj.name!r} at {_plain(obj.position)} is outside the {name}'s reach for "
                f"{verbs} ({first.verb.value} puts the hand at {_plain(first.hand_at)}, {first.why}); expected a "
                f"position where it can {allowed} (docs/scenarios.md)")
    return scene
