"""Valid semantic actions and the bidirectional semantic ⇄ DS dictionary.

The rules follow the paper's system prompt (§II-A, appendix A):

- pick: the robot is empty-handed; a category-A item the human does not hold;
- place: the robot is holding something; at a category-B location;
- move: over any item except the one held;
- tilt / untilt: holding; over a category-A item other than the held one (20°, for pouring);
- co-carry: holding a heavy item, which the human then carries with the robot: it enters the mode
  (docs/design.md "Co-carry"), in which only place and move are offered until the item is placed
  or the person lets go.

Actions render as the paper writes them: ``place 'on the stove'``, and as a
reply ``# Place ; on the stove &``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from nudgebot.ds import ROTATION_WEIGHT_M_PER_RAD, DSAction, DSActionSet, pose_distance_sq
from nudgebot.errors import NudgebotError
from nudgebot.task.attractors import DOWN_QUAT, ActionGeometry, Verb, attractor_pose
from nudgebot.task.scene import Scene

__all__ = ["DOWN_QUAT", "ActionDictionary", "ActionGeometry", "SemanticAction", "Verb", "attractor_for",
           "attractor_pose", "holding_after", "parse_action_in", "valid_actions"]


@dataclass(frozen=True)
class SemanticAction:
    """A verb applied to a named object, e.g. ``place 'on the stove'``."""

    verb: Verb
    item: str

    def __post_init__(self) -> None:
        if not isinstance(self.verb, Verb):
            object.__setattr__(self, "verb", Verb.parse(str(self.verb)))

    @property
    def text(self) -> str:
        """The paper's prompt form: ``place 'on the stove'``."""
        return f"{self.verb.value} '{self.item}'"

    @property
    def reply(self) -> str:
        """The paper's reply form: ``# Place ; on the stove &``."""
        return f"# {self.verb.title} ; {self.item} &"

    @classmethod
    def parse_text(cls, text: str) -> "SemanticAction":
        """Inverse of :attr:`text`: ``"place 'on the stove'"`` -> SemanticAction."""
        verb, _, rest = text.strip().partition(" ")
        item = rest.strip().strip("'\"")
        if not item:
            raise NudgebotError(f"action {text!r}: expected the form verb 'item', e.g. place 'on the stove'")
        return cls(Verb.parse(verb), item)

    def __str__(self) -> str:
        return self.text


def valid_actions(scene: Scene) -> list[SemanticAction]:
    """All semantic actions valid in this scene state, in a stable order (verbs, then objects)."""
    held = scene.robot_holding
    actions: list[SemanticAction] = []
    category_a = [o for o in scene.of_category("A") if o.name != held]
    if held is None:
        actions += [SemanticAction(Verb.PICK, o.name) for o in category_a if o.name != scene.human_holding]
    else:
        actions += [SemanticAction(Verb.PLACE, o.name) for o in scene.of_category("B")]
        if scene.co_carried is None:  # in co-carry the item goes where the person leads: move and place only
            actions += [SemanticAction(Verb.TILT, o.name) for o in category_a]
            actions += [SemanticAction(Verb.UNTILT, o.name) for o in category_a]
            if scene[held].heavy:
                actions.append(SemanticAction(Verb.CO_CARRY, held))
    actions += [SemanticAction(Verb.MOVE, o.name) for o in scene.objects if o.name != held]
    return actions


def holding_after(action: SemanticAction, held: str | None) -> str | None:
    """What the robot holds once ``action`` has succeeded, holding ``held`` before it."""
    if action.verb is Verb.PICK:
        return action.item
    if action.verb is Verb.PLACE:
        return None
    return held


def attractor_for(action: SemanticAction, scene: Scene, geometry: ActionGeometry = ActionGeometry(),
                  a_pos: float | None = None, a_rot: float | None = None) -> DSAction:
    """The DS action that executes ``action`` in ``scene``."""
    position, orientation = attractor_pose(action.verb, scene[action.item].position, geometry)
    kwargs = {k: v for k, v in (("a_pos", a_pos), ("a_rot", a_rot)) if v is not None}
    return DSAction.from_scalar_gains(position, orientation, **kwargs)


class ActionDictionary:
    """The paper's interface manager: valid semantic actions ⇄ DS actions for one scene state.

    ``nearest`` maps an estimated attractor back to the closest dictionary entry under
    :func:`pose_distance_sq` (paper: argmin ‖x*_i − x̂*‖). ``reachable(position (3,), orientation (4,))
    -> bool``, if given, keeps only the actions whose attractor the arm can reach (the simulated iiwa's:
    :func:`nudgebot.robot.reach.reachable`); :attr:`unreachable` lists the others.

    Two valid actions with the same attractor are one motion (``move`` over a pot that stands on the
    stove is ``move`` over the stove): the first in :func:`valid_actions` order is the action's one
    name, the planner is offered only it, and :attr:`aliases` maps each other name to it, so the
    dictionary is a bijection between its actions and their attractors in every state.
    """

    def __init__(self, scene: Scene, geometry: ActionGeometry = ActionGeometry(),
                 rotation_weight_m_per_rad: float = ROTATION_WEIGHT_M_PER_RAD,
                 reachable: Callable[[np.ndarray, np.ndarray], bool] | None = None) -> None:
        self.scene = scene
        self.geometry = geometry
        self.rotation_weight_m_per_rad = float(rotation_weight_m_per_rad)
        pairs = [(a, attractor_for(a, scene, geometry)) for a in valid_actions(scene)]
        self.unreachable: tuple[SemanticAction, ...] = ()
        if reachable is not None:
            self.unreachable = tuple(a for a, ds in pairs if not reachable(ds.position, ds.orientation))
            pairs = [(a, ds) for a, ds in pairs if a not in self.unreachable]
        self.aliases: dict[SemanticAction, SemanticAction] = {}  # another name -> the action's one name
        kept: list[tuple[SemanticAction, DSAction]] = []
        for action, ds in pairs:
            same = next((name for name, other in kept if other.same_attractor(ds)), None)
            if same is None:
                kept.append((action, ds))
            else:
                self.aliases[action] = same
        self.semantic: tuple[SemanticAction, ...] = tuple(a for a, _ in kept)
        self.ds: tuple[DSAction, ...] = tuple(ds for _, ds in kept)
        self._index = {a: i for i, a in enumerate(self.semantic)}
        self._index.update({alias: self._index[name] for alias, name in self.aliases.items()})
        self.arrays = DSActionSet(
            np.array([d.position for d in self.ds]).reshape(-1, 3),
            np.array([d.orientation for d in self.ds]).reshape(-1, 4),
            np.array([d.a_pos for d in self.ds]),
            np.array([d.a_rot for d in self.ds]),
        )
        self.objects: tuple[str, ...] = tuple(dict.fromkeys(a.item for a in self.semantic))
        # (K,) index into self.objects for each action: posterior mass per object.
        self.object_of_action = np.array([self.objects.index(a.item) for a in self.semantic], dtype=int)

    def __len__(self) -> int:
        return len(self.semantic)

    def __contains__(self, action: object) -> bool:
        """A valid action now, by its name or another name of the same motion (:attr:`aliases`)."""
        return action in self._index

    def canonical(self, action: SemanticAction) -> SemanticAction:
        """The one name of ``action``'s motion (itself unless it is an alias)."""
        return self.aliases.get(action, action)

    def index(self, action: SemanticAction) -> int:
        try:
            return self._index[action]
        except KeyError:
            raise NudgebotError(
                f"action {action.text} is not valid here; expected one of: "
                + ", ".join(a.text for a in self.semantic)) from None

    def to_ds(self, action: SemanticAction) -> DSAction:
        return self.ds[self.index(action)]

    def to_semantic(self, ds: DSAction) -> SemanticAction:
        """Exact inverse of :meth:`to_ds` for a dictionary DS action; nearest entry otherwise."""
        for semantic, candidate in zip(self.semantic, self.ds):
            if candidate == ds:
                return semantic
        return self.semantic[self.nearest(ds.position, ds.orientation)]

    def distances(self, position: np.ndarray, orientation: np.ndarray) -> np.ndarray:
        """(K,) pose distance (m-equivalent) from an attractor (3,), (4,) to every entry."""
        return np.sqrt(pose_distance_sq(position, orientation, self.arrays.position, self.arrays.orientation,
                                        self.rotation_weight_m_per_rad))

    def nearest(self, position: np.ndarray, orientation: np.ndarray) -> int:
        """Index of the entry whose attractor is nearest to (position (3,) m, orientation (4,) wxyz)."""
        return int(np.argmin(self.distances(position, orientation)))

    def nearest_object(self, position: np.ndarray) -> str:
        """The object whose actions' attractors lie nearest to a position (3,) m."""
        dp = np.linalg.norm(self.arrays.position - np.asarray(position)[None, :], axis=1)
        return self.semantic[int(np.argmin(dp))].item

    def correction_target(self, position: np.ndarray, orientation: np.ndarray,
                          planned: SemanticAction | None, verb_margin_m: float = 0.03,
                          exclude: frozenset[SemanticAction] | set[SemanticAction] = frozenset()) -> SemanticAction:
        """The action the person means, given an estimated attractor.

        The nearest entry decides. A push mostly says *where*, so the planner's verb is kept
        on that object when its attractor is within ``verb_margin_m`` of the nearest one
        (pushed from place 'on the counter' to over the stove means place 'on the stove');
        a person who pushes the hand clearly down to pick height gets that verb. A twist
        says *how*: entries at the same position (tilt and untilt) are told apart by
        orientation alone, so there the nearest decides.

        ``exclude``: actions the person has already turned down in this step (a correction to one of them
        failed under their push); never chosen, unless they are all there is.
        """
        distances = self.distances(position, orientation)
        if exclude:
            banned = sorted({self._index[a] for a in exclude if a in self._index})
            if len(banned) < len(distances):
                distances = distances.copy()
                distances[banned] = np.inf
        best = int(np.argmin(distances))
        nearest = self.semantic[best]
        if planned is not None:
            same_verb = SemanticAction(planned.verb, nearest.item)
            index = self._index.get(same_verb)
            if index is not None and distances[index] <= distances[best] + verb_margin_m:
                where = self.arrays.position
                if not np.allclose(where[index], where[best], atol=1e-6):
                    return self.semantic[index]  # the motion's one name, if same_verb is an alias
        return nearest

    def mass_per_object(self, mass_per_action: np.ndarray) -> dict[str, float]:
        """Sum posterior mass (K,) over actions on the same object."""
        sums = np.bincount(self.object_of_action, weights=mass_per_action, minlength=len(self.objects))
        return {name: float(m) for name, m in zip(self.objects, sums)}


def parse_action_in(text: Any, where: str, scene: Scene, example: str = "move 'on the counter'") -> SemanticAction:
    """A file's action text (``"place 'on the stove'"``) as a SemanticAction on an object of ``scene``;
    else a NudgebotError naming ``where``."""
    if text is None:
        raise NudgebotError(f"{where}: missing; expected an action like \"{example}\"")
    if not isinstance(text, str):
        raise NudgebotError(f"{where}: expected an action like \"{example}\", got {text!r}")
    try:
        action = SemanticAction.parse_text(text)
    except NudgebotError as error:
        raise NudgebotError(f"{where}: {error}") from None
    if action.item not in scene:
        raise NudgebotError(f"{where}: unknown object {action.item!r}; expected one of {sorted(scene.names)}")
    return action
