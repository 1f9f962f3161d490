"""What the reach check accepts the arm reaches from rest, nobody touching it, in a time bounded by the
distance; what it refuses it says why in plain numbers; the iiwa's reach and the FR3's differ; the
check is batched and cached. tools/reach_grid.py runs the full grid."""

import math
import time
from dataclasses import replace

import numpy as np
import pytest

from nudgebot.errors import NudgebotError
from nudgebot.robot.chain import IIWA14
from nudgebot.robot.reach import rest_pose, walk, why_unreachable, why_unreachable_many, wrist_span
from nudgebot.robot.route import route_from
from nudgebot.scenario import PlannerSettings, RunSettings, Scenario, scenario_from_mapping
from nudgebot.session.config import SessionConfig
from nudgebot.session.events import EventLog
from nudgebot.sim.build import build_session
from nudgebot.task.actions import DOWN_QUAT, SemanticAction, Verb
from nudgebot.task.scene import Scene, SceneObject


def time_bound_s(distance_m: float) -> float:
    """The time an accepted attractor is reached in, from rest (docs/design.md: measured over the grid)."""
    return 8.0 + 20.0 * distance_m


def point(radius_m, angle_deg, z_m):
    a = math.radians(angle_deg)
    return np.array([radius_m * math.cos(a), radius_m * math.sin(a), z_m])


# (radius m, angle deg, attractor z m): behind the base (the mug; high), at the band's lowest attractor
# and outer edge; the grid tool runs more
ACCEPTED = [(0.50, 139, 0.22), (0.65, 120, 0.5), (0.745, -90, -0.08), (0.65, -150, 0.2)]
REFUSED = [(0.35, 0, 0.2), (0.205, 90, 0.5), (0.316, 18, 0.25)]


@pytest.mark.parametrize("where", ACCEPTED)
def test_an_accepted_attractor_is_reached_from_rest_in_a_time_bounded_by_the_distance(where):
    target = point(*where)
    assert why_unreachable(target, DOWN_QUAT) is None
    verb, height = (Verb.MOVE, 0.25) if target[2] - 0.25 >= -0.2 else (Verb.PICK, 0.12)
    scene = Scene((SceneObject("mug", "A", tuple(np.round(target - [0.0, 0.0, height], 4).tolist())),))
    scenario = Scenario(scene, PlannerSettings("scripted", (SemanticAction(verb, "mug").reply,)), (), (),
                        RunSettings(seed=0), "reach")
    session = build_session(scenario, EventLog(None), config=SessionConfig(belief_worker=False))
    distance = float(np.linalg.norm(target - rest_pose()[0]))
    session.run(time_bound_s(distance), until_idle=True)
    session.close()
    assert [a["outcome"] for a in session.actions] == ["succeeded"], session.actions
    assert session.corrections == [] and not any(e["type"] == "correction_started" for e in session.events.events)


@pytest.mark.parametrize("where", REFUSED)
def test_a_refused_attractor_says_why_in_plain_numbers(where):
    why = why_unreachable(point(*where), DOWN_QUAT)
    assert why is not None and "too close to the iiwa's shoulder" in why and "np." not in why


def test_a_push_toward_an_object_the_arm_cannot_reach_is_refused_naming_the_field_and_the_object():
    """The simulated person's pushes are checked when the simulated session is built (a real arm ignores them)."""
    scenario = scenario_from_mapping({"scene": "kitchen",
                                      "planner": {"backend": "scripted", "replies": ["# Pick ; cooking pot &"]},
                                      "human": {"push": [{"when": "pick 'cooking pot'", "to": "chicken breast"}]}})
    # a file cannot put it there (the loader refuses it): the scene is changed after loading
    scenario = replace(scenario, scene=scenario.scene.with_position("chicken breast", (0.3, 0.1, 0.0)))
    with pytest.raises(NudgebotError) as error:
        build_session(scenario, EventLog(None))
    message = str(error.value)
    assert message.startswith("human.push[0].to: 'chicken breast' at [0.3, 0.1, 0.0]") and "np." not in message


def test_a_position_outside_the_band_is_named_with_plain_numbers():
    with pytest.raises(NudgebotError) as error:
        scenario_from_mapping({"objects": [{"name": "mug", "category": "A", "position": [0.1, 0.05, 0.0]}]})
    assert "objects[0]" in str(error.value) and "[0.1, 0.05, 0.0]" in str(error.value)


def test_the_elbow_bounds_the_wrist_where_the_limit_spring_starts():
    """Joint 4 kept 0.155 rad inside its ±120° limit: the wrist at least 0.464 m from the shoulder."""
    low, high = wrist_span(IIWA14)
    assert abs(low - math.sqrt(0.42**2 + 0.40**2 + 2 * 0.42 * 0.40 * math.cos(2.0944 - 0.155))) < 1e-3
    assert 0.80 < high < 0.82


@pytest.mark.parametrize("where, iiwa, fr3", [((0.3, 0.2, 0.3), False, True), ((0.4, 0.2, 0.3), False, True),
                                               ((0.5, 0.2, 0.7), True, False), ((0.7, 0.2, 0.5), True, False),
                                               ((0.55, 0.1, 0.25), True, True)])
def test_the_iiwa_and_the_fr3_reach_differently(where, iiwa, fr3):
    """The FR3's elbow folds further (to −174°), the iiwa's arm is longer (0.82 m shoulder to wrist, 0.70 m)."""
    assert (why_unreachable(where, DOWN_QUAT, "iiwa") is None) is iiwa
    assert (why_unreachable(where, DOWN_QUAT, "fr3") is None) is fr3
    assert why_unreachable(where, DOWN_QUAT, "FR3") == why_unreachable(where, DOWN_QUAT, "fr3")


def test_many_attractors_are_judged_in_one_batch_and_remembered():
    rng = np.random.default_rng(7)
    positions = np.column_stack((rng.uniform(0.45, 0.7, 40), rng.uniform(-0.4, 0.4, 40), rng.uniform(0.1, 0.45, 40)))
    positions += rng.uniform(0, 1e-3, positions.shape)  # not in the cache yet
    orientations = np.repeat(DOWN_QUAT[None], 40, axis=0)
    start = time.perf_counter()
    fresh = why_unreachable_many(positions, orientations)
    first = time.perf_counter() - start
    start = time.perf_counter()
    again = why_unreachable_many(positions, orientations)
    second = time.perf_counter() - start
    assert fresh == again and first < 3.0 and second < 0.05, (first, second)
    assert fresh == [why_unreachable(p, DOWN_QUAT) for p in positions]


def test_behind_the_base_to_beside_it_the_straight_line_fails_and_a_route_round_the_base_is_followed():
    """The issue's jar (its move attractor) to the rack: both reachable from rest, not from each other straight."""
    jar, rack = np.array([-0.30, -0.35, 0.30]), np.array([0.05, 0.55, 0.45])
    assert why_unreachable(jar, DOWN_QUAT) is None and why_unreachable(rack, DOWN_QUAT) is None
    to_jar = route_from(IIWA14, IIWA14.home, jar, DOWN_QUAT)
    assert to_jar.ok
    straight = walk(IIWA14, to_jar.walk.q, [(rack[None], DOWN_QUAT[None])])
    route = route_from(IIWA14, to_jar.walk.q[0], rack, DOWN_QUAT)
    assert not straight.ok[0] and route.ok and len(route.vias) >= 1
    assert np.all(np.hypot(route.vias[:, 0], route.vias[:, 1]) > 0.5)  # the vias keep clear of the base axis
