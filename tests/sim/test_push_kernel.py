"""The compiled push (nudgebot.sim.push_kernel) against SimulatedHuman.force, its reference."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nudgebot.scenario import PushRule
from nudgebot.sim import push_kernel
from nudgebot.sim.human import SimulatedHuman
from nudgebot.task.actions import SemanticAction, Verb

WHEN = SemanticAction(Verb.PLACE, "on the counter")
DT = 0.001
LEVEL = np.array([0.0, 1.0, 0.0, 0.0])  # (4,) wxyz
AIM = np.array([0.4, 0.4, 0.2])


def begun(rule, aim_q=None, position=np.array([0.5, 0.0, 0.35])):
    """A person whose push has begun (its first period run in Python, as the loop does)."""
    human = SimulatedHuman((rule,), ())
    human.arm(rule, 0.0, AIM, aim_q)
    human.force(rule.after_s, DT, position, LEVEL, np.zeros(6), np.zeros(6))
    return human


def one_period(human, t, position, quat, twist, heading):
    """The kernel's wrench and state for period t, then the reference's, from the same person."""
    params, state = human.push_kernel_state()
    ends = push_kernel.push_ends(t, params, state)
    wrench = np.zeros(6)
    if not ends:
        push_kernel.push_force(t, DT, position, quat, twist, heading, params, state, wrench)
    reference = human.force(t, DT, position, quat, twist, heading)
    return ends, wrench, state, reference


def unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


vectors = st.lists(st.floats(-0.5, 0.5), min_size=3, max_size=3).map(np.array)
quats = st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4).filter(lambda q: np.linalg.norm(q) > 0.1).map(unit)


@settings(max_examples=200, deadline=None)
@given(offset=vectors, velocity=vectors, heading=st.lists(st.floats(-0.5, 0.5), min_size=6, max_size=6).map(np.array),
       quat=quats, aim_q=st.one_of(st.none(), quats), elapsed=st.floats(0.001, 1.0),
       bump=st.booleans())
def test_one_period_compiled_is_the_reference(offset, velocity, heading, quat, aim_q, elapsed, bump):
    rule = PushRule(WHEN, "on the stove", force_n=15.0, after_s=0.2, duration_s=0.5 if bump else None)
    human = begun(rule, None if bump else aim_q)
    position, twist = AIM + offset, np.concatenate((velocity, velocity[::-1]))
    ends, wrench, state, reference = one_period(human, 0.2 + elapsed, position, quat, twist, heading)
    if ends:  # the end runs in Python: the reference must be ending it (or, at a fade of 0, may)
        assert human.records[0].t_end is not None or not reference.any()
        return
    np.testing.assert_allclose(wrench, reference, rtol=1e-12, atol=1e-12)
    after = human.push_kernel_state()[1]
    np.testing.assert_allclose(state, after, rtol=1e-12, atol=1e-12, equal_nan=True)


# a wanted turn of 2°: within the 5° the person counts as done, so only the position decides
@pytest.mark.parametrize("aim_q", [None, np.array([0.0, np.cos(np.radians(1.0)), np.sin(np.radians(1.0)), 0.0])])
def test_a_whole_push_compiled_holds_releases_and_ends_as_the_reference(aim_q):
    """A robot heading for the aim: the person holds, is satisfied, releases and fades out, period by period."""
    rule = PushRule(WHEN, "on the stove", force_n=15.0, after_s=0.0)
    human = begun(rule, aim_q)
    position = np.array([0.5, 0.0, 0.35])
    direction = unit(AIM - position)
    speed = min(human.config.guide_speed_m_s, human.config.approach_rate_per_s * np.linalg.norm(AIM - position))
    twist = np.concatenate((direction * speed, np.zeros(3)))
    released = False
    for k in range(1, 3000):
        ends, wrench, state, reference = one_period(human, k * DT, position, LEVEL, twist, twist)
        if ends:
            break
        np.testing.assert_allclose(wrench, reference, rtol=1e-12, atol=1e-12)
        released = released or state[push_kernel.S_RELEASED_AT] == state[push_kernel.S_RELEASED_AT]
    else:
        pytest.fail("the compiled push never ended")
    assert released and human.records[0].t_end == pytest.approx(k * DT)
