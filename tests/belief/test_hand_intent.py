"""The hand-intent filter: which object the person's hand is approaching."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from nudgebot.belief.hand_intent import REACHED_M, HandIntent, approached

OBJECTS = {"beans": np.array([0.6, -0.3, 0.1]), "lettuce": np.array([0.6, 0.3, 0.1]),
           "cooking pot": np.array([0.3, 0.0, 0.1])}  # (3,) m world
KITCHEN = {"cooking pot": np.array([0.62, 0.02, 0.0]), "on the stove": np.array([0.36, 0.42, 0.0]),
           "on the counter": np.array([0.66, -0.26, 0.0]), "beans": np.array([0.26, 0.24, 0.0])}  # (3,) m world
REST = np.array([1.0, 0.0, 0.35])  # (3,) m world: the simulated person's hand at rest
ABOVE = np.array([0.0, 0.0, 0.12])  # the hand hovers this far above what it reaches for


def reach(intent, start, goal, seconds, speed=0.3, dt=0.05, objects=OBJECTS):
    """Move the hand at ``speed`` m/s from ``start`` to ``goal`` (3,) among ``objects``; the approaching
    objects seen."""
    position, seen, changes = np.array(start, dtype=float), [], 0
    for _ in range(int(round(seconds / dt))):
        offset = goal - position
        distance = np.linalg.norm(offset)
        velocity = offset / distance * min(speed, distance / dt) if distance > 1e-9 else np.zeros(3)
        position = position + velocity * dt
        changes += intent.update(position, velocity, objects)
        seen.append(intent.approaching)
    return position, seen, changes


def test_a_hand_reaching_for_an_object_is_approaching_it_and_stays_there_when_still():
    intent = HandIntent(tuple(OBJECTS), 200, 0.8, np.random.default_rng(0))
    start = np.array([1.0, 0.0, 0.35])
    position, seen, changes = reach(intent, start, OBJECTS["lettuce"] + [0.0, 0.0, 0.12], 3.0)
    assert seen[-1] == "lettuce" and changes == 1  # decided once, never flipping to another object
    assert set(seen) <= {None, "lettuce"}
    # arrived and still: it stays at the object it reached, and the filter (whose answer is not
    # needed then) does not run
    particles = intent.filter.state.copy()
    _, still, changes = reach(intent, position, position, 1.0)
    assert still == ["lettuce"] * len(still) and changes == 0
    np.testing.assert_array_equal(intent.filter.state, particles)


def test_the_hand_turning_to_another_object_changes_the_intent():
    intent = HandIntent(tuple(OBJECTS), 200, 0.8, np.random.default_rng(1))
    position, seen, _ = reach(intent, [1.0, 0.0, 0.35], OBJECTS["beans"] + [0.0, 0.0, 0.12], 3.0)
    assert seen[-1] == "beans"
    _, seen, _ = reach(intent, position, OBJECTS["cooking pot"] + [0.0, 0.0, 0.12], 3.0)
    assert seen[-1] == "cooking pot"


def test_a_hand_at_rest_approaches_nothing():
    intent = HandIntent(tuple(KITCHEN), 200, 0.8, np.random.default_rng(2))
    _, seen, changes = reach(intent, REST, REST, 1.0, objects=KITCHEN)
    assert seen == [None] * len(seen) and changes == 0


def test_a_hand_going_back_to_rest_approaches_nothing_once_it_leaves():
    intent = HandIntent(tuple(KITCHEN), 200, 0.8, np.random.default_rng(3))
    position, seen, _ = reach(intent, REST, KITCHEN["beans"] + ABOVE, 3.5, objects=KITCHEN)
    assert seen[-1] == "beans"
    position, seen, _ = reach(intent, position, REST, 4.0, objects=KITCHEN)
    assert np.allclose(position, REST)
    assert "beans" not in seen[3:]  # heading away from the beans from the first steps on
    assert seen[-1] is None


def test_a_hand_reaching_for_the_pot_after_it_moved_approaches_the_pot():
    intent = HandIntent(tuple(KITCHEN), 200, 0.8, np.random.default_rng(4))
    position, seen, _ = reach(intent, REST, KITCHEN["beans"] + ABOVE, 3.5, objects=KITCHEN)
    assert seen[-1] == "beans"
    # the robot carries the pot to the counter's corner, away from everything: the hand follows it there
    moved = dict(KITCHEN, **{"cooking pot": np.array([0.5, -0.45, 0.0])})
    _, seen, _ = reach(intent, position, moved["cooking pot"] + ABOVE, 3.5, objects=moved)
    assert seen[-1] == "cooking pot"


def test_a_hand_reaching_for_the_pot_on_the_stove_approaches_the_pot_not_the_stove():
    intent = HandIntent(tuple(KITCHEN), 200, 0.8, np.random.default_rng(5))
    position, seen, _ = reach(intent, REST, KITCHEN["on the counter"] + ABOVE, 3.5, objects=KITCHEN)
    assert seen[-1] == "on the counter"
    on_stove = dict(KITCHEN, **{"cooking pot": KITCHEN["on the stove"].copy()})  # placed: the stove's point
    position, seen, _ = reach(intent, position, on_stove["cooking pot"] + ABOVE, 4.0, objects=on_stove)
    assert seen[-1] == "cooking pot" and "on the stove" not in seen
    # the robot picks the pot up again and carries it off: the still hand is left over the stove alone
    lifted = dict(on_stove, **{"cooking pot": np.array([0.5, 0.1, 0.3])})
    assert intent.update(position, np.zeros(3), lifted) and intent.approaching is None


def test_a_still_hand_stays_at_what_it_reached_only_while_that_is_there():
    intent = HandIntent(tuple(OBJECTS), 200, 0.8, np.random.default_rng(6))
    position, seen, _ = reach(intent, REST, OBJECTS["lettuce"] + ABOVE, 3.0)
    assert seen[-1] == "lettuce"
    taken = dict(OBJECTS, lettuce=OBJECTS["lettuce"] + [0.0, -0.3, 0.2])
    assert intent.update(position, np.zeros(3), taken)  # changed
    assert intent.approaching is None


layouts = st.lists(st.tuples(st.floats(0.2, 0.75), st.floats(-0.6, 0.6), st.floats(-0.1, 0.3)),
                   min_size=1, max_size=8)


@settings(max_examples=60, deadline=None)
@given(layouts, st.integers(0, 2**31 - 1))
def test_a_still_hand_far_from_every_object_approaches_nothing(points, seed):
    objects = {f"object {i}": np.array(p) for i, p in enumerate(points)}
    intent = HandIntent(tuple(objects), 50, 0.8, np.random.default_rng(seed))
    hand = np.array([1.2, 0.0, 0.5])  # outside the workspace: over REACHED_M from every object
    for _ in range(5):
        intent.update(hand, np.zeros(3), objects)
        assert intent.approaching is None


@settings(max_examples=60, deadline=None)
@given(layouts, st.integers(0, 2**31 - 1))
def test_a_hand_moving_away_from_every_object_approaches_nothing(points, seed):
    objects = {f"object {i}": np.array(p) for i, p in enumerate(points)}
    intent = HandIntent(tuple(objects), 50, 0.8, np.random.default_rng(seed))
    hand, velocity = np.array([1.0, 0.0, 0.4]), np.array([0.3, 0.0, 0.1])  # away from the whole workspace
    for _ in range(10):
        hand = hand + velocity * 0.05
        intent.update(hand, velocity, objects)
        assert intent.approaching is None


masses = st.lists(st.floats(0, 1), min_size=4, max_size=4).filter(lambda m: sum(m) > 0)
points4 = st.lists(st.tuples(*[st.floats(-1, 1)] * 3), min_size=4, max_size=4)
vectors = st.tuples(*[st.floats(-1, 1)] * 3)


@settings(max_examples=300, deadline=None)
@given(masses, points4, st.lists(st.integers(0, 5), min_size=4, max_size=4), vectors, vectors)
def test_the_approached_object_holds_the_mass_and_lies_ahead_or_within_reach(mass, points, arrivals, hand, velocity):
    mass = np.array(mass) / sum(mass)
    points, hand, velocity = np.array(points), np.array(hand), np.array(velocity)
    best = approached(mass, points, np.array(arrivals), hand, velocity)
    if best is None:
        return
    together = np.linalg.norm(points - points[best], axis=1) <= 0.01
    assert mass[together].sum() > 0.5
    assert arrivals[best] == max(np.array(arrivals)[together])  # the one on top of its point
    offset = points[best] - hand
    distance = np.linalg.norm(offset)
    assert distance <= REACHED_M or offset @ velocity >= 0.5 * distance * np.linalg.norm(velocity) - 1e-12


def test_coincident_objects_pool_their_mass_and_the_latest_arrival_is_approached():
    points = np.array([[0.3, 0.4, 0.0], [0.6, 0.0, 0.0], [0.3, 0.4, 0.0]])  # stove, counter, pot on the stove
    mass = np.array([0.3, 0.4, 0.3])  # neither alone has half; together they do
    hand, velocity = np.array([0.8, 0.0, 0.3]), np.array([-0.5, 0.4, -0.3])
    assert approached(mass, points, np.array([0, 0, 7]), hand, velocity) == 2
    assert approached(mass, points, np.array([9, 0, 7]), hand, velocity) == 0
    assert approached(mass, points, np.array([0, 0, 7]), hand, -velocity) is None  # heading away
