"""An update's read-out: the mass is made on first read, once; a computed estimate carries its own."""

import numpy as np

from nudgebot.belief.estimate import BeliefEstimate
from nudgebot.belief.filter import BeliefConfig, BeliefFilter
from nudgebot.ds import DSAction
from nudgebot.task.actions import DOWN_QUAT as DOWN
from nudgebot.task.actions import ActionDictionary, SemanticAction, Verb
from nudgebot.task.scene import kitchen


def test_the_mass_is_made_on_first_read_and_kept():
    dictionary = ActionDictionary(kitchen().with_holdings(robot="cooking pot"))
    belief = BeliefFilter(BeliefConfig(particles=200), np.random.default_rng(0))
    belief.set_candidates(dictionary.arrays)
    belief.reset_to(dictionary.to_ds(SemanticAction(Verb.PLACE, "on the counter")))
    estimate = belief.update(np.array([0.5, 0.0, 0.3]), DOWN, np.array([0.05, 0.02, 0.0, 0.0, 0.0, 0.0]), 0.5)
    assert not estimate.mass_made  # nothing binned until asked
    first = estimate.mass
    assert estimate.mass_made
    assert first.shape == (len(dictionary.ds),) and abs(float(first.sum()) - 1.0) < 1e-12
    assert estimate.mass is first


def test_a_computed_estimate_returns_the_mass_it_was_given():
    action = DSAction(np.array([0.5, 0.0, 0.2]), DOWN)
    mass = np.array([0.25, 0.75])
    estimate = BeliefEstimate.computed(action, 120.0, 0.1, 30, mass)
    assert estimate.mass is mass and estimate.action is action
    assert (estimate.ess, estimate.resample_rate, estimate.replenished) == (120.0, 0.1, 30)
