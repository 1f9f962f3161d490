"""A route the arm can follow from where it is to an attractor: straight when it can (the paper's
linear DS), else through via poses on a circle about the base axis (docs/design.md "From any reachable pose
to any reachable pose").

Straight lines between two reachable poses may not be followable: the line behind the base to beside
it passes near the base axis, where joint 1 is undetermined, or through the region a hand pointing
down reaches only with a joint at its limit. A circle about the base axis at the rest pose's height
(``VIA_CIRCLES``, the hand as at rest) is followable within the joint limits, so the route rises
to it at the start's bearing, swings round it in steps of at most ``ARC_STEP_RAD`` (the short way,
else the long way), and goes from it at the target's bearing to the target; first it tries the
shorter routes that skip the start's end or the circle. Each candidate is walked
(:func:`nudgebot.robot.reach.walk`) from the arm's joints; the first that is followed is the route.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from nudgebot.robot.chain import Chain, chain_named, forward
from nudgebot.robot.reach import Walk, quat_from_matrix, walk

__all__ = ["ARC_STEP_RAD", "MAX_LEG_M", "Route", "candidate_vias", "route_from", "route_planner", "routes_from",
           "split_legs"]

ARC_STEP_RAD = math.radians(60.0)
# the longest leg the session runs as one DS: the DS's speed grows with the distance to its attractor
# (0.5–0.6 /s), and a hand sent off at more than about 0.3 m/s lags its DS (docs/design.md)
MAX_LEG_M = 0.5
# on the legs to a route's vias the joints keep this far inside their limits (the last leg: the reach
# check's 0.155 rad): near the elbow's limit the moving hand lags its DS (docs/design.md)
VIA_CLEAR_RAD = 0.3
# the via circle per arm: radius m and height m of the hand about the base axis, hand down as at rest.
# Wide enough that a chord of ARC_STEP_RAD stays where the hand pointing down is reached (the iiwa:
# its middle 0.54 m from the axis, the wrist 0.55 m from the shoulder, above the elbow's 0.464 m)
VIA_CIRCLES = {"iiwa": (0.62, 0.35), "FR3": (0.50, 0.40)}


class Route(NamedTuple):
    """vias (M, 3) m and via_orientations (M, 4) wxyz: the poses to pass before the target, in order
    (M = 0: straight); ok: the walk followed it; walk: that walk (None if none was walked)."""

    vias: np.ndarray
    via_orientations: np.ndarray
    ok: bool
    walk: Walk | None


def _circle(chain: Chain) -> tuple[float, float, np.ndarray]:
    """The via circle's radius (m), height (m) and hand orientation (4,) wxyz (the rest pose's)."""
    _, r, _ = forward(chain, chain.home[None])
    radius, height = VIA_CIRCLES[chain.name]
    return radius, height, quat_from_matrix(r)[0]


def candidate_vias(chain: Chain, start_p: np.ndarray, target_p: np.ndarray) -> list[np.ndarray]:
    """The via positions (M, 3) m of each candidate route from ``start_p`` to ``target_p`` (3,) m,
    in the order they are tried: straight, over the circle at the target's bearing, round the
    circle from the start's bearing the short and the long way, and round it by the front (the rest
    pose's bearing), each way the short one."""
    radius, height, _ = _circle(chain)
    a_start, a_target = math.atan2(start_p[1], start_p[0]), math.atan2(target_p[1], target_p[0])
    turn = math.remainder(a_target - a_start, math.tau)  # the short way, in (−π, π]

    def on_circle(angles) -> np.ndarray:
        return np.array([(radius * math.cos(a), radius * math.sin(a), height) for a in angles]).reshape(-1, 3)

    candidates = [np.zeros((0, 3)), on_circle([a_target])]
    for sweep in (turn, turn - math.copysign(math.tau, turn) if turn else 0.0):
        pieces = max(1, math.ceil(abs(sweep) / ARC_STEP_RAD))
        candidates.append(on_circle([a_start + sweep * k / pieces for k in range(pieces + 1)]))
    # last: back to the rest pose's bearing on the circle, then round from there (the way the reach
    # check found from rest)
    for sweep in (math.remainder(a_target, math.tau),):
        pieces = max(1, math.ceil(abs(sweep) / ARC_STEP_RAD))
        back = math.remainder(-a_start, math.tau)
        back_pieces = max(1, math.ceil(abs(back) / ARC_STEP_RAD))
        way_back = [a_start + back * k / back_pieces for k in range(back_pieces + 1)]
        candidates.append(on_circle(way_back + [sweep * k / pieces for k in range(1, pieces + 1)]))
    return candidates


def routes_from(chain: Chain, q: np.ndarray, target_p: np.ndarray, target_quat: np.ndarray,
                straight: bool = True) -> list[Route]:
    """For arms at joints ``q`` (N, 7) rad and attractors ``target_p`` (N, 3) m, ``target_quat``
    (N, 4) wxyz: the first candidate route (:func:`candidate_vias`) each follows; the last tried if
    none is (``ok`` False). ``straight`` False skips the straight line (known not to be followed).
    Each candidate is walked for all the arms still without a route at once (a candidate's vias
    padded by repeating its last: a segment of no length)."""
    q = np.asarray(q, dtype=float).reshape(-1, 7)
    target_p = np.asarray(target_p, dtype=float).reshape(-1, 3)
    target_quat = np.asarray(target_quat, dtype=float).reshape(-1, 4)
    start_p = forward(chain, q)[0]
    _, _, down = _circle(chain)
    options = [candidate_vias(chain, s, t)[0 if straight else 1:] for s, t in zip(start_p, target_p)]
    routes: list[Route | None] = [None] * len(q)
    for k in range(len(options[0]) if options else 0):
        todo = [i for i, route in enumerate(routes) if route is None or not route.ok]
        if not todo:
            break
        count = max(len(options[i][k]) for i in todo)
        segments = []
        for m in range(count):
            vias = np.array([options[i][k][min(m, len(options[i][k]) - 1)] for i in todo])
            segments.append((vias, np.repeat(down[None], len(todo), axis=0)))
        segments.append((target_p[todo], target_quat[todo]))
        result = walk(chain, q[todo], segments, VIA_CLEAR_RAD)
        for row, i in enumerate(todo):
            row_walk = Walk(result.q[row:row + 1], result.miss[row:row + 1], result.turn[row:row + 1],
                            result.held[row:row + 1], result.ok[row:row + 1])
            vias = options[i][k]
            routes[i] = Route(vias, np.repeat(down[None], len(vias), axis=0), bool(result.ok[row]), row_walk)
    return routes


def _walk_each(chain: Chain, q: np.ndarray, routes: list[tuple[np.ndarray, np.ndarray]], target_p: np.ndarray,
               target_quat: np.ndarray) -> Walk:
    """One batched walk from joints ``q`` (7,) rad of each route (vias (M, 3) m, orientations (M, 4))
    to the target; the routes padded to one length by repeating their last via."""
    count = max(len(vias) for vias, _ in routes)
    segments = []
    for m in range(count):
        segments.append((np.array([vias[min(m, len(vias) - 1)] for vias, _ in routes]),
                         np.array([turns[min(m, len(turns) - 1)] for _, turns in routes])))
    segments.append((np.repeat(target_p[None], len(routes), axis=0), np.repeat(target_quat[None], len(routes), axis=0)))
    return walk(chain, np.repeat(q[None], len(routes), axis=0), segments, VIA_CLEAR_RAD)


def route_from(chain: Chain, q: np.ndarray, target_p: np.ndarray, target_quat: np.ndarray,
               straight: bool = True, shorten: bool = True) -> Route:
    """The first candidate route (:func:`candidate_vias`) the arm at joints ``q`` (7,) rad follows to
    the attractor ``target_p`` (3,) m, ``target_quat`` (4,) wxyz, tried in turn; the last if none is
    (``ok`` False). ``straight`` False skips the straight line. With ``shorten``,
    each via of the route found is then left out, first to last, where the route without it is still
    followed (fewer, longer legs: each leg slows down at its end); each round walks all the vias still
    to try in one batch and drops the first that may go."""
    q = np.asarray(q, dtype=float)
    target_p, target_quat = np.asarray(target_p, dtype=float), np.asarray(target_quat, dtype=float)
    route = routes_from(chain, q[None], target_p[None], target_quat[None], straight)[0]
    vias, down = route.vias, _circle(chain)[2]
    if not (shorten and route.ok and len(vias) > 1):
        return route
    keep, start = list(range(len(vias))), 0
    while start < len(vias):
        trials = [[i for i in keep if i != skip] for skip in range(start, len(vias)) if skip in keep]
        skips = [skip for skip in range(start, len(vias)) if skip in keep]
        trials, skips = [t for t in trials if t], [s for t, s in zip(trials, skips) if t]
        if not trials:
            break
        result = _walk_each(chain, q, [(vias[t], np.repeat(down[None], len(t), axis=0)) for t in trials],
                            target_p, target_quat)
        ok = np.flatnonzero(result.ok)
        if not len(ok):
            break
        keep, start = trials[int(ok[0])], skips[int(ok[0])] + 1
        route = Route(vias, route.via_orientations, True, _row(result, int(ok[0])))
    return Route(vias[keep], np.repeat(down[None], len(keep), axis=0), True, route.walk)


def _row(result: Walk, row: int) -> Walk:
    return Walk(result.q[row:row + 1], result.miss[row:row + 1], result.turn[row:row + 1],
                result.held[row:row + 1], result.ok[row:row + 1])


def split_legs(start_p: np.ndarray, vias: np.ndarray, via_orientations: np.ndarray, target_p: np.ndarray,
               target_quat: np.ndarray, max_leg_m: float) -> tuple[np.ndarray, np.ndarray]:
    """The vias (M', 3) m and orientations (M', 4) of a route from ``start_p`` with every leg longer
    than ``max_leg_m`` cut into equal pieces along it (each new via turned as the leg's end)."""
    ends = list(zip(vias, via_orientations)) + [(target_p, target_quat)]
    out_p, out_q, here = [], [], np.asarray(start_p, dtype=float)
    for k, (end_p, end_q) in enumerate(ends):
        pieces = max(1, math.ceil(float(np.linalg.norm(end_p - here)) / max_leg_m))
        for i in range(1, pieces):
            out_p.append(here + (end_p - here) * i / pieces)
            out_q.append(end_q)
        if k < len(vias):
            out_p.append(end_p)
            out_q.append(end_q)
        here = end_p
    return np.array(out_p).reshape(-1, 3), np.array(out_q).reshape(-1, 4)


def route_planner(arm: str = "iiwa", max_leg_m: float = MAX_LEG_M):
    """The session's route planner for ``arm`` (:data:`nudgebot.task.route.RoutePlanner`): the vias of
    :func:`route_from` from the arm's joints, each leg longer than ``max_leg_m`` split
    (:func:`split_legs`) where the split route is still followed; none (the straight line) if no
    candidate is followed."""
    chain = chain_named(arm)

    def plan(q: np.ndarray, target_p: np.ndarray, target_quat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        route = route_from(chain, q, target_p, target_quat)
        if not route.ok:
            return np.zeros((0, 3)), np.zeros((0, 4))
        start_p = forward(chain, np.asarray(q, dtype=float)[None])[0][0]
        vias, turns = split_legs(start_p, route.vias, route.via_orientations, target_p, target_quat, max_leg_m)
        if len(vias) > len(route.vias):
            segments = [(v[None], o[None]) for v, o in zip(vias, turns)] + [(target_p[None], target_quat[None])]
            if not walk(chain, np.asarray(q, dtype=float)[None], segments).ok[0]:
                return route.vias, route.via_orientations
        return vias, turns

    return plan
