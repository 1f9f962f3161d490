"""The hand-intent filter: which object the person's hand is approaching."""

import numpy as np

from nudgebot.hand_intent import HandIntent

OBJECTS = {"beans": np.array([0.6, -0.3, 0.1]), "lettuce": np.array([0.6, 0.3, 0.1]),
           "cooking pot": np.array([0.3, 0.0, 0.1])}  # (3,) m world


def reach(intent, start, goal, seconds, speed=0.3, dt=0.05):
    """Move the hand at ``speed`` m/s from ``start`` to ``goal`` (3,); the approaching objects seen."""
    position, seen, changes = np.array(start, dtype=float), [], 0
    for _ in range(int(round(seconds / dt))):
        offset = goal - position
        distance = np.linalg.norm(offset)
        velocity = offset / distance * min(speed, distance / dt) if distance > 1e-9 else np.zeros(3)
        position = position + velocity * dt
        changes += intent.update(position, velocity, OBJECTS)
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
