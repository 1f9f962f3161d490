"""From one reachable pose to another, nobody there: random pairs of attractors the arm reaches
(behind the base, beside it, in front; high and low), each transition run in closed loop.

:func:`sample_targets` draws "move over it" attractors the reach check accepts (hand down, from
0.08 to 0.55 m high, all round the base but within 15° of straight behind it); :func:`run_chain`
has the scripted planner move over them one after another in one simulated session, so each
move is one pair (the previous target to this one), and reports each transition: whether it
completed, in what time, by how many vias, with what peak tracking error and least confidence,
and whether it stalled or an interaction started. ``tools/pair_sweep.py`` runs many chains;
tests/experiments/test_pairs.py runs a few (docs/design.md "From any reachable pose to any
reachable pose").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from nudgebot.robot.reach import rest_pose, why_unreachable
from nudgebot.scenario import PlannerSettings, RunSettings, Scenario
from nudgebot.session.config import SessionConfig
from nudgebot.session.events import EventLog
from nudgebot.sim.build import build_session
from nudgebot.task.actions import DOWN_QUAT, ActionGeometry, SemanticAction, Verb
from nudgebot.task.scene import Scene, SceneObject

__all__ = ["PairSampling", "Transition", "run_chain", "sample_targets", "time_bound_s", "way_length", "where"]

TIME_BOUND_S = (10.0, 15.0)  # a transition completes within a + b · the way's length (s, s/m): docs/design.md


def time_bound_s(way_m: float) -> float:
    """The time (s) a transition completes in whose way (straight, or through its vias) is ``way_m`` long."""
    return TIME_BOUND_S[0] + TIME_BOUND_S[1] * way_m


def way_length(start, vias: np.ndarray, target) -> float:
    """The length (m) of the way from ``start`` (3,) m through ``vias`` (M, 3) m to ``target`` (3,) m."""
    points = np.vstack((np.asarray(start, dtype=float)[None], np.asarray(vias).reshape(-1, 3),
                        np.asarray(target, dtype=float)[None]))
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())


@dataclass(frozen=True)
class PairSampling:
    """Where targets are drawn: bearing within ``max_bearing_deg`` of straight ahead (either side),
    hand height and distance from the base axis in the given ranges (m); consecutive targets at
    least ``min_step_m`` apart."""

    max_bearing_deg: float = 165.0
    height_m: tuple[float, float] = (0.08, 0.55)
    radius_m: tuple[float, float] = (0.35, 0.82)
    min_step_m: float = 0.15


def where(position) -> str:
    """A target's class: behind / beside / front (by bearing), high / low (above or below 0.3 m)."""
    bearing = abs(math.degrees(math.atan2(position[1], position[0])))
    side = "behind" if bearing > 110.0 else "beside" if bearing > 60.0 else "front"
    return f"{side} {'high' if position[2] >= 0.3 else 'low'}"


def sample_targets(rng: np.random.Generator, count: int, sampling: PairSampling = PairSampling()) -> np.ndarray:
    """(count, 3) m: attractors (hand down) the reach check accepts, consecutive ones apart."""
    targets: list[np.ndarray] = []
    previous = rest_pose()[0]
    while len(targets) < count:
        bearing = math.radians(rng.uniform(-sampling.max_bearing_deg, sampling.max_bearing_deg))
        radius = rng.uniform(*sampling.radius_m)
        target = np.round([radius * math.cos(bearing), radius * math.sin(bearing), rng.uniform(*sampling.height_m)], 4)
        if np.linalg.norm(target - previous) < sampling.min_step_m or why_unreachable(target, DOWN_QUAT) is not None:
            continue
        targets.append(target)
        previous = target
    return np.array(targets)


@dataclass(frozen=True)
class Transition:
    """One move from the previous target (the rest pose first) to ``target`` (3,) m: ``distance_m``
    straight, ``way_m`` by the route taken (through its ``vias``)."""

    start: tuple[float, float, float]
    target: tuple[float, float, float]
    distance_m: float
    way_m: float
    outcome: str
    duration_s: float
    vias: int
    peak_error_m_s: float
    min_confidence: float
    stalled: bool
    interactions: int

    @property
    def within_bound(self) -> bool:
        return self.outcome == "succeeded" and self.duration_s <= time_bound_s(self.way_m)


def run_chain(targets: np.ndarray, seed: int = 0, geometry: ActionGeometry = ActionGeometry()) -> list[Transition]:
    """Move over each target in turn (one simulated session, scripted planner, nobody there)."""
    objects = tuple(SceneObject(f"spot {i}", "C", tuple((t - (0.0, 0.0, geometry.move_height_m)).tolist()))
                    for i, t in enumerate(targets))
    replies = tuple(SemanticAction(Verb.MOVE, o.name).reply for o in objects)
    duration = sum(time_bound_s(4.0) for _ in targets)
    scenario = Scenario(Scene(objects), PlannerSettings("scripted", replies), (), (),
                        RunSettings(seed=seed, duration_s=duration), "pairs")
    session = build_session(scenario, EventLog(None), config=SessionConfig(belief_worker=False))
    session.run(duration, until_idle=True)
    session.close()
    t = session.trace.column("t")
    error, confidence = session.trace.column("error_trans_m_s"), session.trace.column("confidence")
    events = session.events.events
    out, start = [], rest_pose()[0]
    for k, action in enumerate(session.actions):
        t0, t1 = action["t_start"], action["t_end"]
        during = (t >= t0) & (t <= t1)
        target = targets[k]
        vias = session.legs.planned[k] if k < len(session.legs.planned) else np.zeros((0, 3))
        out.append(Transition(
            tuple(np.round(start, 4).tolist()), tuple(target.tolist()), float(np.linalg.norm(target - start)),
            way_length(start, vias, target), action["outcome"], round(t1 - t0, 3), len(vias),
            float(error[during].max()) if during.any() else 0.0,
            float(confidence[during].min()) if during.any() else 1.0,
            any(e["type"] == "action_stalled" and t0 <= e["t"] <= t1 for e in events),
            sum(e["type"] == "correction_started" and t0 <= e["t"] <= t1 for e in events)))
        start = target
    return out
