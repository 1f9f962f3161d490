"""Split-conformal prediction sets: the finite-sample coverage, monotone in ε, never empty; the config."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import Phase, given, settings
from hypothesis import strategies as st

from nudgebot.errors import NudgebotError
from nudgebot.planner.conformal import (
    AskConfig,
    Asker,
    Calibration,
    check_epsilon,
    nonconformity,
    prediction_set,
    quantile,
    shipped_calibration,
    softmax,
)


def _synthetic(rng: np.random.Generator, rows: int, options: int) -> list[tuple[dict[str, float], str]]:
    """Exchangeable rows: random scores, the wanted option drawn from the softmax itself (a calibrated
    model), so every row comes from the same distribution."""
    out = []
    for _ in range(rows):
        scores = {f"o{i}": float(v) for i, v in enumerate(rng.normal(0.0, 2.0, options))}
        p = np.array(list(softmax(scores).values()))
        out.append((scores, f"o{int(rng.choice(options, p=p))}"))
    return out


@settings(max_examples=8, deadline=None, phases=[Phase.generate])  # each example is slow to shrink
@given(seed=st.integers(0, 2**32 - 1), epsilon=st.sampled_from([0.05, 0.1, 0.2, 0.3]),
       n=st.integers(20, 120), options=st.integers(2, 8))
def test_coverage_on_exchangeable_data_within_the_finite_sample_bound(seed, epsilon, n, options):
    # Averaged over many calibration draws, P(wanted ∈ set) ≥ 1 − ε; the threshold's own set (before the
    # fallback to the top option, which can only add coverage) covers less than 1 − ε + 1/(n + 1) (no ties).
    rng = np.random.default_rng(seed)
    draws, tests = 50, 30
    covered = covered_by_threshold = 0
    for _ in range(draws):
        calibration = _synthetic(rng, n, options)
        q = quantile([nonconformity(softmax(s), w) for s, w in calibration], epsilon)
        for s, w in _synthetic(rng, tests, options):
            p = softmax(s)
            covered += w in prediction_set(p, q)
            covered_by_threshold += p[w] >= 1.0 - q - 1e-12
    trials = draws * tests
    rate, rate_threshold = covered / trials, covered_by_threshold / trials
    # the calibration draws dominate the spread: the coverage of one draw is Beta-distributed with
    # variance ≈ ε(1 − ε)/(n + 2); a mean over `draws` of them, plus the test rows' own noise
    sd = math.sqrt(epsilon * (1 - epsilon) / (n + 2) / draws + epsilon * (1 - epsilon) / trials)
    assert rate >= rate_threshold >= 1 - epsilon - 4 * sd
    assert rate_threshold <= 1 - epsilon + 1 / (n + 1) + 4 * sd


@settings(max_examples=50, deadline=None)
@given(scores=st.lists(st.floats(-20, 20), min_size=1, max_size=10),
       calibration=st.lists(st.floats(0, 1), min_size=1, max_size=50),
       eps=st.lists(st.floats(0.01, 0.99), min_size=2, max_size=2))
def test_the_set_grows_as_epsilon_shrinks_and_is_never_empty(scores, calibration, eps):
    probabilities = softmax({f"o{i}": v for i, v in enumerate(scores)})
    small, large = sorted(eps)
    q_small, q_large = quantile(calibration, small), quantile(calibration, large)
    assert q_small >= q_large
    wide, narrow = prediction_set(probabilities, q_small), prediction_set(probabilities, q_large)
    assert narrow and wide
    assert set(narrow) <= set(wide)
    top = max(probabilities, key=probabilities.get)
    assert probabilities[wide[0]] == probabilities[top]  # most probable first


def test_an_empty_threshold_falls_back_to_the_top_option():
    probabilities = {"a": 0.5, "b": 0.3, "c": 0.2}
    assert prediction_set(probabilities, 0.0) == ("a",)   # p ≥ 1: no option qualifies
    assert prediction_set(probabilities, 1.0) == ("a", "b", "c")
    assert prediction_set(probabilities, 0.75) == ("a", "b")


def test_quantile_rank():
    values = [0.1 * i for i in range(1, 10)]      # n = 9
    assert quantile(values, 0.1) == pytest.approx(0.9)   # ⌈10 · 0.9⌉ = 9th
    assert quantile(values, 0.2) == pytest.approx(0.8)   # ⌈10 · 0.8⌉ = 8th
    assert quantile(values, 0.05) == 1.0                  # ⌈9.5⌉ = 10 > n: everything is kept
    assert quantile([0.3] * 19, 0.05) == pytest.approx(0.3)  # (19 + 1)(0.95) = 19 exactly


def test_softmax_sums_to_one_and_keeps_order():
    p = softmax({"a": 1000.0, "b": 999.0, "c": -1000.0})
    assert sum(p.values()) == pytest.approx(1.0)
    assert p["a"] > p["b"] > p["c"]


@pytest.mark.parametrize("epsilon", [0, 1, -0.1, 1.5, "0.1", True, float("nan")])
def test_bad_epsilon_names_what_was_expected(epsilon):
    with pytest.raises(NudgebotError, match="strictly between 0 and 1"):
        check_epsilon(epsilon, "--ask-epsilon")
    with pytest.raises(NudgebotError, match="--ask-epsilon"):
        AskConfig(epsilon=epsilon)


@pytest.mark.parametrize("wait", [0, -1, 601, float("inf"), float("nan"), "4", None])
def test_bad_wait_names_what_was_expected(wait):
    with pytest.raises(NudgebotError, match="--ask-wait: expected seconds"):
        AskConfig(wait_s=wait)


def test_bad_inputs():
    with pytest.raises(NudgebotError, match="not among the options"):
        nonconformity({"a": 1.0}, "b")
    with pytest.raises(NudgebotError, match="at least one"):
        softmax({})
    with pytest.raises(NudgebotError, match="calibration"):
        quantile([], 0.1)
    with pytest.raises(NudgebotError, match="plain, hinted"):
        Calibration({"plain": (0.1,)})


def test_the_shipped_calibration_and_the_asker():
    calibration = shipped_calibration()
    assert len(calibration.scores["plain"]) >= 50 and len(calibration.scores["hinted"]) >= 50
    asker = Asker(AskConfig(epsilon=0.2), calibration)
    assert asker.q_hat[False] == calibration.q_hat(0.2, False)
    scores = {"# Pick ; a &": 0.0, "# Pick ; b &": -0.01, "# Move ; c &": -30.0}
    assert asker.candidates(scores, hinted=False)[0] == "# Pick ; a &"
    assert set(Asker(AskConfig(epsilon=0.2), Calibration({"plain": (0.6,) * 20, "hinted": (0.6,) * 20}))
               .candidates(scores, False)) == {"# Pick ; a &", "# Pick ; b &"}
