"""The belief filter in a child process: the same numbers as in-process, one update later."""

import os
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from nudgebot.belief.filter import BeliefConfig, BeliefFilter
from nudgebot.belief.worker import BeliefWorker
from nudgebot.errors import NudgebotError
from nudgebot.task.actions import ActionDictionary, SemanticAction, Verb
from nudgebot.task.scene import kitchen

CONFIG = BeliefConfig(particles=200)


@pytest.fixture(scope="module")
def dictionary():
    return ActionDictionary(kitchen().with_holdings(robot="cooking pot"))


@pytest.fixture
def worker():
    w = BeliefWorker(CONFIG, np.random.default_rng(7))
    yield w
    w.close()


def observations(dictionary, count, seed=0):
    """(position, quaternion, twist, c) as the robot would see them pushed toward the stove."""
    rng = np.random.default_rng(seed)
    planned = dictionary.to_ds(SemanticAction(Verb.PLACE, "on the counter"))
    intended = dictionary.to_ds(SemanticAction(Verb.PLACE, "on the stove"))
    result = []
    for _ in range(count):
        position = planned.position + rng.normal(0, 0.05, 3)
        result.append((position, planned.orientation, intended.velocity(position, planned.orientation)
                       + rng.normal(0, 0.01, 6), float(rng.uniform(0.2, 1.0))))
    return planned, result


def same(a, b):
    assert np.array_equal(a.action.position, b.action.position)
    assert np.array_equal(a.action.orientation, b.action.orientation)
    assert np.array_equal(a.action.gains, b.action.gains)
    assert np.array_equal(a.mass, b.mass)
    assert (a.ess, a.resample_rate, a.replenished) == (b.ess, b.resample_rate, b.replenished)
    # the worker's estimate comes with its kernel array made from the message: the same values
    assert np.array_equal(a.action.packed, b.action.packed)


def test_the_worker_gives_the_in_process_numbers_one_update_later(dictionary, worker):
    local = BeliefFilter(CONFIG, np.random.default_rng(7))
    planned, seen = observations(dictionary, 40)
    for belief in (local, worker):
        belief.set_candidates(dictionary.arrays)
        belief.reset_to(planned)
    here = [local.update(*o) for o in seen]
    there = [worker.update(*o) for o in seen]
    assert there[0] is None  # nothing before the first update
    for a, b in zip(here[:-1], there[1:]):
        same(a, b)
    assert abs(float(there[-1].mass.sum()) - 1.0) < 1e-12
    assert worker.last is there[-1]


def test_a_reset_discards_the_update_in_flight(dictionary, worker):
    local = BeliefFilter(CONFIG, np.random.default_rng(7))
    planned, seen = observations(dictionary, 6, seed=1)
    for belief in (local, worker):
        belief.set_candidates(dictionary.arrays)
        belief.reset_to(planned)
        belief.update(*seen[0])  # the worker's answer to this one is still in flight
        belief.reset_to(planned)
    assert worker.last is None
    assert worker.update(*seen[1]) is None  # the in-flight answer was for the old action
    same(local.update(*seen[1]), worker.update(*seen[2]))


def test_bad_input_raises_here_and_the_worker_goes_on(dictionary, worker):
    planned, seen = observations(dictionary, 3, seed=2)
    worker.set_candidates(dictionary.arrays)
    worker.reset_to(planned)
    position, quat, twist, c = seen[0]
    for bad in ((np.array([np.nan, 0.0, 0.0]), quat, twist, c), (position, quat * 3.0, twist, c),
                (position, quat, twist[:3], c), (position, quat, twist, 1.5)):
        with pytest.raises(NudgebotError, match=r"BeliefFilter.update.*expected"):
            worker.update(*bad)
    with pytest.raises(NudgebotError, match="expected at least one finite candidate"):
        worker.set_candidates(type(dictionary.arrays)(np.full((1, 3), np.nan), np.array([[1.0, 0, 0, 0]]),
                                                      np.array([-0.5]), np.array([-0.75])))
    worker.set_candidates(dictionary.arrays)  # the child still answers
    assert worker.update(*seen[1]) is None
    assert worker.update(*seen[2]) is not None


def test_particle_sample_comes_with_the_next_answer(dictionary, worker):
    planned, seen = observations(dictionary, 4, seed=3)
    worker.set_candidates(dictionary.arrays)
    worker.reset_to(planned)
    at_reset = worker.particle_sample(50)  # all particles sit on the planned attractor
    assert at_reset.shape == (50, 3)
    np.testing.assert_array_equal(at_reset, np.tile(planned.position, (50, 1)))
    worker.update(*seen[0])
    worker.update(*seen[1])  # brings the sample taken after the first update
    moved = worker.particle_sample(200)
    assert moved.shape == (200, 3) and np.all(np.isfinite(moved))
    assert not np.array_equal(moved[:50], at_reset)
    assert worker.cpu_time_s() > 0.0


def test_a_dead_child_is_an_error_not_a_hang(dictionary, worker):
    worker.set_candidates(dictionary.arrays)
    worker._process.kill()
    worker._process.wait()
    assert not worker.alive
    with pytest.raises(NudgebotError, match="belief worker"):
        planned, seen = observations(dictionary, 2, seed=4)
        worker.reset_to(planned)


def test_close_stops_the_child_and_may_be_repeated():
    worker = BeliefWorker(CONFIG, np.random.default_rng(0))
    assert worker.alive
    worker.close()
    worker.close()
    assert not worker.alive
    with pytest.raises(NudgebotError, match="expected an explicit numpy.random.Generator"):
        BeliefWorker(CONFIG, 0)


def test_a_child_that_cannot_start_is_one_clear_error(monkeypatch):
    monkeypatch.setattr("sys.executable", "/nonexistent/python")
    with pytest.raises(NudgebotError, match="cannot start a child process.*belief_worker=False"):
        BeliefWorker(CONFIG, np.random.default_rng(0))


def worker_children() -> set[int]:
    """Pids of this process's belief-worker children (Linux /proc)."""
    pids = set()
    for entry in Path("/proc").iterdir():
        try:
            ppid = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
            command = (entry / "cmdline").read_bytes()
        except (OSError, ValueError, IndexError):
            continue
        if ppid == os.getpid() and b"nudgebot.belief.worker" in command:
            pids.add(int(entry.name))
    return pids


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="finds the child through /proc")
def test_the_time_spent_waiting_for_the_child_is_counted(dictionary):
    """An update whose previous answer is not there yet waits for it, and that wait is counted; an
    update with nothing in flight waits for nothing. The child is held stopped (SIGSTOP) until the
    main thread must be waiting, so the answer cannot come early whatever the machine's load."""
    before_start = worker_children()
    worker = BeliefWorker(CONFIG, np.random.default_rng(3))
    try:
        (child,) = worker_children() - before_start
        planned, seen = observations(dictionary, 3)
        worker.set_candidates(dictionary.arrays)
        worker.reset_to(planned)
        before = worker.wait_s
        os.kill(child, signal.SIGSTOP)
        try:
            worker.update(*seen[0])  # sent; the stopped child cannot answer it
            assert worker.wait_s == before  # nothing was in flight: nothing to wait for
            held_s = 0.3
            resume = threading.Timer(held_s, os.kill, (child, signal.SIGCONT))
            start = time.perf_counter()
            resume.start()
            worker.update(*seen[1])  # needs the first answer: waits until the child runs again
            elapsed = time.perf_counter() - start
        finally:
            os.kill(child, signal.SIGCONT)
        waited = worker.wait_s - before
        # the wait lies inside the call, and the call could not return before the child resumed
        assert 0.0 < waited <= elapsed and elapsed >= held_s
        assert worker.update(*seen[2]) is not None
    finally:
        worker.close()
