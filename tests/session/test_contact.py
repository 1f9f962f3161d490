"""The force estimate's baseline and an interaction that moves nothing (nudgebot.session.contact,
nudgebot.session.correction)."""

from __future__ import annotations

import numpy as np
import pytest

from nudgebot.errors import NudgebotError
from nudgebot.session.contact import ContactConfig, ForceBaseline
from nudgebot.session.correction import CorrectionConfig, CorrectionWatch, Outcome


def tared(samples: np.ndarray, config: ContactConfig = ContactConfig()) -> ForceBaseline:
    """A baseline fed ``samples`` (k, 3) N at the belief rate over the tare window, then finished."""
    baseline = ForceBaseline(config, 2.0, 0.5)
    times = np.linspace(0.0, config.tare_s, len(samples), endpoint=False)
    for t, force in zip(times, samples):
        baseline.tare_sample(float(t), force)
    baseline.tare_sample(config.tare_s, samples[-1])
    return baseline


def test_the_tare_takes_the_mean_as_bias_and_sets_the_thresholds_by_the_noise():
    rng = np.random.default_rng(0)
    samples = np.array([3.0, -1.0, -9.8]) + rng.normal(0.0, 0.4, (3000, 3))
    baseline = tared(samples)
    assert baseline.tared
    np.testing.assert_allclose(baseline.bias, [3.0, -1.0, -9.8], atol=0.05)
    assert baseline.noise_n == pytest.approx(0.4 * np.sqrt(3), rel=0.05)
    assert baseline.on_n == pytest.approx(6.0 * baseline.noise_n)
    assert baseline.off_n == pytest.approx(3.0 * baseline.noise_n)


def test_a_quiet_estimate_keeps_the_floors_and_the_settling_samples_are_skipped():
    samples = np.zeros((30, 3))
    samples[:9] = 50.0  # the start-up transient, inside settle_s (0.1 of 0.3 s)
    baseline = tared(samples)
    assert np.all(baseline.bias == 0.0) and baseline.noise_n == 0.0
    assert (baseline.on_n, baseline.off_n) == (2.0, 0.5)


def test_the_bias_follows_a_slow_drift_but_not_a_touch():
    baseline = tared(np.zeros((30, 3)))
    for _ in range(1000):  # 10 s at 100 Hz of a 0.3 N drift: below the release threshold
        baseline.follow(np.array([0.3, 0.0, 0.0]), 0.01)
    assert baseline.bias[0] == pytest.approx(0.3 * (1.0 - (1.0 - 0.01 / 5.0) ** 1000))  # time constant drift_s
    before = baseline.bias.copy()
    baseline.follow(np.array([5.0, 0.0, 0.0]), 0.01)  # a touch
    assert np.array_equal(baseline.bias, before)
    baseline.absorb(np.array([5.0, 1.0, 0.0]))
    np.testing.assert_allclose(baseline.bias, [5.0, 1.0, 0.0])


def test_contact_is_judged_on_the_estimate_less_its_bias():
    watch = CorrectionWatch()
    for t in np.arange(0.0, 0.31, 0.01):
        watch.between_actions(float(t), 0.01, np.array([0.0, 0.0, -9.8, 0.0, 0.0, 0.0]))
    assert not watch.in_contact(np.array([0.0, 0.0, -9.8, 0.0, 0.0, 0.0]), 0.0)
    assert watch.in_contact(np.array([3.0, 0.0, -9.8, 0.0, 0.0, 0.0]), 0.0)


def test_an_interaction_that_moves_nothing_ends_as_idle_and_one_that_moves_does_not():
    config = CorrectionConfig(idle_s=1.0)
    hand, estimate = np.array([0.5, 0.0, 0.3]), np.array([0.5, 0.2, 0.3])
    still = CorrectionWatch(config)
    outcomes = [still.update(t, 0.01, 0.2, True, hand, estimate).outcome for t in np.arange(0.0, 1.2, 0.01)]
    assert outcomes[0] is Outcome.STARTED and Outcome.IDLE in outcomes
    assert outcomes.index(Outcome.IDLE) == pytest.approx(101, abs=1)  # idle_s after the start
    moving = CorrectionWatch(config)
    outcomes = [moving.update(t, 0.01, 0.2, True, hand + [0.0, 0.02 * t, 0.0], estimate).outcome
                for t in np.arange(0.0, 3.0, 0.01)]
    assert Outcome.IDLE not in outcomes
    endless = CorrectionWatch(CorrectionConfig(idle_s=5.0, max_push_s=3.0))  # contact that keeps moving the arm
    outcomes = [endless.update(t, 0.01, 0.2, True, hand + [0.0, 0.02 * t, 0.0], estimate).outcome
                for t in np.arange(0.0, 4.0, 0.01)]
    assert outcomes.index(Outcome.IDLE) == pytest.approx(301, abs=1)  # max_push_s of contact after the start
    let_go = CorrectionWatch(config)  # no contact after the start: the arm converging, c recovering
    outcomes = [let_go.update(t, 0.01, 0.2, t == 0.0, hand, estimate).outcome for t in np.arange(0.0, 3.0, 0.01)]
    assert Outcome.IDLE not in outcomes


@pytest.mark.parametrize("kwargs", [dict(tare_s=0.0), dict(settle_s=0.5), dict(on_noise_factor=1.0),
                                    dict(drift_s=-1.0)])
def test_a_bad_contact_config_is_refused(kwargs):
    with pytest.raises(NudgebotError, match="ContactConfig"):
        ContactConfig(**kwargs)
