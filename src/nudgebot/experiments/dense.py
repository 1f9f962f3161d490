"""Generated dense kitchens (issue 21): 20–40 objects 9–12 cm apart, with and without a person.

:func:`dense_scene` grows a cluster by dart throwing in the band in front of the
arm: every new object at least ``min_gap_m`` from the others and within
``max_gap_m`` of one of them. :func:`no_person_trial` runs a scripted sequence of
planned actions with nobody there; :func:`push_trial` plans a move and has the
person push toward a neighbour whose attractor is 10–15 cm from the planned one.
Both return a :class:`TrialResult`. ``tools/dense_sweep.py`` runs many seeds and
writes the figures in docs/design.md; the tests run a few.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from nudgebot.errors import NudgebotError
from nudgebot.robot.reach import reachable
from nudgebot.scenario import scenario_from_mapping
from nudgebot.session.events import EventLog
from nudgebot.task.actions import ActionDictionary, SemanticAction, Verb, attractor_for
from nudgebot.task.scene import Scene, SceneObject
from nudgebot.task.state import scene_after


@dataclass(frozen=True)
class DenseLayoutConfig:
    """objects: (min, max) count; min_gap_m / max_gap_m: nearest-neighbour spacing, m; radius_m: band of
    horizontal distance from the base, m; half_angle_deg: the band's half width about +x; height_m: (min,
    max) of the table height the objects stand on, m."""

    objects: tuple[int, int] = (20, 40)
    min_gap_m: float = 0.09
    max_gap_m: float = 0.12
    radius_m: tuple[float, float] = (0.53, 0.74)   # where the hand pointing down does every action (docs/design.md)
    half_angle_deg: float = 80.0
    height_m: tuple[float, float] = (0.0, 0.1)

    def __post_init__(self) -> None:
        if not (1 <= self.objects[0] <= self.objects[1]):
            raise NudgebotError(f"DenseLayoutConfig.objects: expected 1 <= min <= max, got {self.objects}")
        if not 0.0 < self.min_gap_m < self.max_gap_m:
            raise NudgebotError(f"DenseLayoutConfig: expected 0 < min_gap_m < max_gap_m, got "
                                f"{self.min_gap_m}, {self.max_gap_m}")


def dense_scene(rng: np.random.Generator, config: DenseLayoutConfig = DenseLayoutConfig()) -> Scene:
    """A cluster of objects, a third of each category (A boxes, B spots, C fruit), base frame."""
    count = int(rng.integers(config.objects[0], config.objects[1] + 1))
    z = float(rng.uniform(*config.height_m))
    r_lo, r_hi = config.radius_m
    half = math.radians(config.half_angle_deg)
    points: list[np.ndarray] = []  # (2,) m each
    for _ in range(200 * count):
        if len(points) == count:
            break
        radius = math.sqrt(rng.uniform(r_lo**2, r_hi**2))  # uniform over the band's area
        angle = rng.uniform(-half, half)
        point = np.array([radius * math.cos(angle), radius * math.sin(angle)])
        if points:
            gaps = np.linalg.norm(np.array(points) - point, axis=1)  # (n,) m
            if gaps.min() < config.min_gap_m or gaps.min() > config.max_gap_m:
                continue
        points.append(point)
    kinds = (("A", "box"), ("B", "spot"), ("C", "fruit"))
    objects = []
    for i, point in enumerate(points):
        category, word = kinds[i % 3]
        objects.append(SceneObject(f"{word} {i // 3}", category, (round(float(point[0]), 4),
                                                                  round(float(point[1]), 4), round(z, 4))))
    return Scene(tuple(objects))


def scene_mapping(scene: Scene) -> list[dict]:
    """The scene's objects as a scenario file's ``[[objects]]`` tables."""
    return [{"name": o.name, "category": o.category, "position": list(o.position)} for o in scene.objects]


def planned_sequence(scene: Scene, rng: np.random.Generator, length: int = 4) -> list[SemanticAction]:
    """A sequence from an empty hand — move, pick, place, move, … on random objects — of actions the
    planner would be offered (valid and reachable, :class:`~nudgebot.task.actions.ActionDictionary`)."""
    verbs = [Verb.MOVE, Verb.PICK, Verb.PLACE, Verb.MOVE, Verb.PICK, Verb.PLACE]
    out, state = [], scene
    for verb in verbs[:length]:
        pool = [a for a in ActionDictionary(state, reachable=reachable).semantic if a.verb is verb]
        if not pool:
            break
        action = pool[int(rng.integers(len(pool)))]
        out.append(action)
        state = scene_after(state, action)
    return out


def push_pair(scene: Scene, rng: np.random.Generator, near_m: tuple[float, float] = (0.10, 0.15)
              ) -> tuple[str, str] | None:
    """(planned, pushed-to): two objects whose move attractors are ``near_m`` apart and both offered to the
    planner, at random; None if there are none."""
    moves = [a for a in ActionDictionary(scene, reachable=reachable).semantic if a.verb is Verb.MOVE]
    positions = np.array([attractor_for(a, scene).position for a in moves]).reshape(-1, 3)
    gaps = np.linalg.norm(positions[:, None, :] - positions[None, :, :], axis=2)  # (n, n) m
    pairs = np.argwhere((gaps >= near_m[0]) & (gaps <= near_m[1]))
    if len(pairs) == 0:
        return None
    i, j = pairs[int(rng.integers(len(pairs)))]
    return moves[i].item, moves[j].item


@dataclass(frozen=True)
class TrialResult:
    """One generated run: planned and completed actions, corrections (from, to), interactions the watch
    started (``correction_started`` events), stalls, the pushed-to object (None without a person)."""

    seed: int
    objects: int
    planned: int
    completed: int
    outcomes: tuple[str, ...]
    corrections: tuple[tuple[str, str], ...]
    interactions: int
    stalls: int
    pushed_to: str | None = None
    corrected_completed: bool = False


def run_mapping(mapping: dict, seed: int, duration_s: float, belief_worker: bool, human=None, name: str | None = None,
                force_estimate: str = "observer"):
    """Run a scenario mapping headless until idle (or ``duration_s``); the closed session. ``human``: the
    simulated person's HumanConfig (default: HumanConfig()); ``force_estimate``: the simulated arm's."""
    from nudgebot.session.config import SessionConfig
    from nudgebot.sim.build import build_session
    from nudgebot.sim.human import HumanConfig

    scenario = scenario_from_mapping(mapping, name=name or f"dense-{seed}")
    session = build_session(scenario, EventLog(None), seed=seed, config=SessionConfig(belief_worker=belief_worker),
                            human_config=HumanConfig() if human is None else human, force_estimate=force_estimate)
    try:
        session.run(duration_s, until_idle=True)
    finally:
        session.close()
    return session


def _result(session, seed: int, planned: int, pushed_to: str | None = None) -> TrialResult:
    events = session.events.events
    corrected = [a for a in session.actions if a["corrected_from"] is not None]
    return TrialResult(
        seed=seed, objects=len(session.scenario.scene.objects), planned=planned,
        completed=sum(a["outcome"] == "succeeded" for a in session.actions),
        outcomes=tuple(a["outcome"] for a in session.actions),
        corrections=tuple((c["from"], c["to"]) for c in session.corrections),
        interactions=sum(e["type"] == "correction_started" for e in events),
        stalls=sum(e["type"] == "action_stalled" for e in events), pushed_to=pushed_to,
        corrected_completed=bool(corrected) and all(a["outcome"] == "succeeded" for a in corrected))


def no_person_trial(seed: int, length: int = 4, belief_worker: bool = False,
                    config: DenseLayoutConfig = DenseLayoutConfig()) -> TrialResult:
    """A generated dense layout, ``length`` planned actions, nobody there."""
    rng = np.random.default_rng(seed)
    scene = dense_scene(rng, config)
    actions = planned_sequence(scene, rng, length)
    mapping = {"objects": scene_mapping(scene), "run": {"seed": seed},
               "planner": {"backend": "scripted", "replies": [a.reply for a in actions]}}
    session = run_mapping(mapping, seed, 15.0 * length, belief_worker)
    return _result(session, seed, len(actions))


def push_trial(seed: int, force_n: float = 15.0, belief_worker: bool = False,
               config: DenseLayoutConfig = DenseLayoutConfig()) -> TrialResult | None:
    """A generated dense layout; the planner moves over one object, the person pushes toward a neighbour
    10–15 cm away (None if the layout has no such pair)."""
    rng = np.random.default_rng(seed)
    scene = dense_scene(rng, config)
    pair = push_pair(scene, rng)
    if pair is None:
        return None
    planned, target = pair
    action = SemanticAction(Verb.MOVE, planned)
    mapping = {"objects": scene_mapping(scene), "run": {"seed": seed},
               "planner": {"backend": "scripted", "replies": [action.reply]},
               "human": {"push": [{"when": action.text, "to": target, "force_n": force_n, "after_s": 0.5}]}}
    session = run_mapping(mapping, seed, 25.0, belief_worker)
    return _result(session, seed, 1, pushed_to=target)
