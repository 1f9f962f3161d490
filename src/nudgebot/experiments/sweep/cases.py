"""Sweep cases: a random layout, a planned action, and a push toward another action or a bump, from a seed.

Case ``push-i`` draws from ``SeedSequence(seed, spawn_key=(0, i))``, ``bump-i`` from ``spawn_key=(1, i)``:
each case depends on the sweep's seed and its own id alone, so any one can be rerun by itself, and
adding bumps leaves the pushes as they were.

The layout is :func:`nudgebot.experiments.dense.dense_scene` with 5–8 objects at least 15 cm apart in
the band the arm reaches with its hand down. The planned action is a move or a pick the planner would
be offered whose attractor is at least 10 cm from the rest pose (so there is a motion to push during).
A push aims at the action the simulated person pushes toward — the planned verb on another object if
that is offered, else a move over it — whose attractor is at least 20 cm from the planned one, with a
peak force of 8–25 N; a bump is a contact of 0.05–0.25 s of up to 30 N in a uniformly random
direction. Either starts at a random time during the motion. The person who pushes lets go once the
robot heads their way by itself, and pushes again, up to twice, if it then does not come
(``CaseConfig.repushes``; docs/sweep.md says why).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from nudgebot._checks import check_nonnegative
from nudgebot.errors import NudgebotError
from nudgebot.experiments.dense import DenseLayoutConfig, dense_scene
from nudgebot.robot.reach import reachable, rest_pose
from nudgebot.task.actions import ActionDictionary, SemanticAction, Verb
from nudgebot.task.scene import Scene, SceneObject

KINDS = ("push", "bump")
_CASE_ID = re.compile(r"^(push|bump)-(\d+)$")
_DS_RATE_PER_S = 0.5        # the default DS's |A_p|: the distance left falls as exp(-0.5 t)
_START_RAMP_S = 0.6         # SessionConfig.start_ramp_s


@dataclass(frozen=True)
class CaseConfig:
    """What the cases are drawn from. layout: the generated layouts; planned_min_m: the planned
    attractor's least distance from the rest pose, m; intended_min_m: the intended attractor's least
    distance from the planned one, m; push_force_n, bump_force_n, bump_s: (min, max) N, N, s;
    onset_share: the onset is drawn from [onset_min_s, share × the motion's expected time]; repushes: how
    often the person pushes again after letting go if the robot then does not come to their target
    (HumanConfig.repushes; docs/sweep.md)."""

    layout: DenseLayoutConfig = DenseLayoutConfig(objects=(5, 8), min_gap_m=0.15, max_gap_m=0.45)
    planned_min_m: float = 0.10
    intended_min_m: float = 0.20
    push_force_n: tuple[float, float] = (8.0, 25.0)
    bump_force_n: tuple[float, float] = (1.0, 30.0)
    bump_s: tuple[float, float] = (0.05, 0.25)
    onset_min_s: float = 0.2
    onset_share: float = 0.5
    repushes: int = 2

    def __post_init__(self) -> None:
        check_nonnegative("CaseConfig", planned_min_m=self.planned_min_m, intended_min_m=self.intended_min_m,
                          onset_min_s=self.onset_min_s)
        for name in ("push_force_n", "bump_force_n", "bump_s"):
            lo, hi = getattr(self, name)
            if not 0.0 < lo <= hi:
                raise NudgebotError(f"CaseConfig.{name}: expected 0 < min <= max, got {(lo, hi)}")
        if isinstance(self.repushes, bool) or not isinstance(self.repushes, int) or self.repushes < 0:
            raise NudgebotError(f"CaseConfig.repushes: expected an integer >= 0, got {self.repushes!r}")
        if not 0.0 < self.onset_share <= 1.0:
            raise NudgebotError(f"CaseConfig.onset_share: expected 0 < share <= 1, got {self.onset_share}")


@dataclass(frozen=True)
class Case:
    """One generated episode. objects: (name, category, (x, y, z) m base frame) per object; planned,
    intended: action texts (``intended`` None for a bump); *_attractor: (3,) m world; force_n: peak
    force, N; onset_s: after the planned action starts, s; duration_s, direction (unit (3,) world):
    a bump's; session_seed: the session's filters' seed; repushes: the person's pushes again."""

    case_id: str
    kind: str
    sweep_seed: int
    objects: tuple[tuple[str, str, tuple[float, float, float]], ...]
    planned: str
    planned_attractor: tuple[float, float, float]
    intended: str | None
    intended_attractor: tuple[float, float, float] | None
    force_n: float
    onset_s: float
    duration_s: float | None
    direction: tuple[float, float, float] | None
    session_seed: int
    repushes: int = 0

    @property
    def scene(self) -> Scene:
        return Scene(tuple(SceneObject(name, category, position) for name, category, position in self.objects))


def case_id(kind: str, index: int) -> str:
    return f"{kind}-{index}"


def parse_case_id(text: str) -> tuple[str, int]:
    """(kind, index) of an id like ``push-12`` or ``bump-3``."""
    match = _CASE_ID.match(text)
    if match is None:
        raise NudgebotError(f"--case {text!r}: expected an id like push-12 or bump-3")
    return match.group(1), int(match.group(2))


def case_rng(seed: int, kind: str, index: int) -> np.random.Generator:
    """The case's own generator: the sweep's seed and the case's id alone decide it."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(KINDS.index(kind), index)))


def _rounded(values) -> tuple[float, ...]:
    return tuple(round(float(v), 4) for v in values)


def _expected_motion_s(distance_m: float) -> float:
    """Rough time (s) the default DS takes from rest to within 2 cm of an attractor ``distance_m`` away."""
    return _START_RAMP_S + math.log(max(distance_m, 0.02) / 0.02) / _DS_RATE_PER_S


def _planned_pool(dictionary: ActionDictionary, start_m: np.ndarray, config: CaseConfig) -> list[int]:
    """Indices of offered moves and picks whose attractor is at least planned_min_m from the rest pose."""
    return [i for i, (a, ds) in enumerate(zip(dictionary.semantic, dictionary.ds))
            if a.verb in (Verb.MOVE, Verb.PICK) and np.linalg.norm(ds.position - start_m) >= config.planned_min_m]


def _intended_for(planned: SemanticAction, item: str, dictionary: ActionDictionary) -> SemanticAction | None:
    """What a person pushing toward ``item`` means (the session's aim): the planned verb on it if
    offered, else a move over it, else nothing."""
    for verb in (planned.verb, Verb.MOVE):
        action = SemanticAction(verb, item)
        if action in dictionary:
            return action
    return None


def generate_case(seed: int, kind: str, index: int, config: CaseConfig = CaseConfig()) -> Case:
    """Case ``kind-index`` of the sweep with this seed (layouts without a fitting pair are redrawn)."""
    if kind not in KINDS:
        raise NudgebotError(f"case kind: expected one of {list(KINDS)}, got {kind!r}")
    rng = case_rng(seed, kind, index)
    start_m = rest_pose()[0]  # (3,) m world
    for _ in range(100):
        scene = dense_scene(rng, config.layout)
        dictionary = ActionDictionary(scene, reachable=reachable)
        pool = _planned_pool(dictionary, start_m, config)
        if not pool:
            continue
        planned_i = pool[int(rng.integers(len(pool)))]
        planned, planned_ds = dictionary.semantic[planned_i], dictionary.ds[planned_i]
        motion_s = _expected_motion_s(float(np.linalg.norm(planned_ds.position - start_m)))
        onset_s = float(rng.uniform(config.onset_min_s, max(config.onset_min_s, config.onset_share * motion_s)))
        intended = intended_at = duration_s = direction = None
        if kind == "push":
            options = []
            for obj in scene.objects:
                action = None if obj.name == planned.item else _intended_for(planned, obj.name, dictionary)
                if action is not None and np.linalg.norm(
                        dictionary.to_ds(action).position - planned_ds.position) >= config.intended_min_m:
                    options.append(action)
            if not options:
                continue
            chosen = options[int(rng.integers(len(options)))]
            intended, intended_at = chosen.text, _rounded(dictionary.to_ds(chosen).position)
            force_n = float(rng.uniform(*config.push_force_n))
        else:
            force_n = float(rng.uniform(*config.bump_force_n))
            duration_s = round(float(rng.uniform(*config.bump_s)), 4)
            vector = rng.normal(size=3)  # isotropic: uniform over directions once normalised
            direction = _rounded(vector / np.linalg.norm(vector))
        return Case(case_id=case_id(kind, index), kind=kind, sweep_seed=seed,
                    objects=tuple((o.name, o.category, o.position) for o in scene.objects),
                    planned=planned.text, planned_attractor=_rounded(planned_ds.position),
                    intended=intended, intended_attractor=intended_at, force_n=round(force_n, 3),
                    onset_s=round(onset_s, 3), duration_s=duration_s, direction=direction,
                    session_seed=int(rng.integers(2**31)), repushes=config.repushes)
    raise NudgebotError(f"case {case_id(kind, index)} (seed {seed}): no layout with a fitting planned and intended "
                        "action in 100 draws; expected a layout config that allows one")


def generate_cases(seed: int, pushes: int, bumps: int, config: CaseConfig = CaseConfig()) -> list[Case]:
    """push-0 … push-(pushes − 1), then bump-0 … bump-(bumps − 1)."""
    return ([generate_case(seed, "push", i, config) for i in range(pushes)]
            + [generate_case(seed, "bump", i, config) for i in range(bumps)])


def case_by_id(seed: int, text: str, config: CaseConfig = CaseConfig()) -> Case:
    """The case an id such as ``push-12`` names in the sweep with this seed."""
    return generate_case(seed, *parse_case_id(text), config)
