"""The stall watch: no progress toward the attractor for a distance-scaled bound is a stall."""

import numpy as np
import pytest

from nudgebot.errors import NudgebotError
from nudgebot.session.stall import StallConfig, StallWatch

DT = 0.01  # s, the rate the session checks at


def run(watch, distances, t0=0.0):
    """Feed a distance sequence (m, no rotation); the (time, Stall) of every report."""
    reports = []
    for i, d in enumerate(distances):
        stall = watch.update(t0 + i * DT, d, 0.0)
        if stall is not None:
            reports.append((t0 + i * DT, stall))
    return reports


def test_an_exponentially_converging_action_never_stalls():
    # A_p = −0.5 /s from 0.6 m, the slowest default DS: no report on its way in
    t = np.arange(0.0, 20.0, DT)
    assert run(StallWatch(), 0.6 * np.exp(-0.5 * t)) == []


def test_an_arm_stuck_short_of_its_attractor_is_reported_after_a_bound_that_grows_with_the_distance():
    for distance in (0.03, 0.3):
        watch = StallWatch()
        reports = run(watch, [distance] * 3000)
        first_t, stall = reports[0]
        assert first_t == pytest.approx(watch.patience_s(distance, 0.0), abs=DT)
        assert stall.distance_m == distance and stall.still_s == pytest.approx(first_t, abs=DT)
    assert StallWatch().patience_s(0.3, 0.0) > StallWatch().patience_s(0.03, 0.0)
    assert StallWatch().patience_s(0.3, 0.0) < 5.0  # never 30 s of sitting still


def test_progress_restarts_the_clock_and_within_tolerance_there_is_nothing_to_report():
    watch = StallWatch()
    # 0.2 m for 2 s, then 0.15 m (a fifth less): progress, the clock starts again
    assert run(watch, [0.2] * 200 + [0.15] * 200) == []
    assert run(StallWatch(), [0.01] * 3000) == []  # inside the 2 cm completion radius


def test_a_turn_that_stops_short_is_a_stall_too():
    watch = StallWatch()
    reports = [watch.update(i * DT, 0.0, 0.3) for i in range(1000)]
    assert any(r is not None and r.angle_rad == 0.3 for r in reports)


@pytest.mark.parametrize("kwargs", [{"base_s": 0.0}, {"speed_m_s": -1.0}, {"progress_fraction": 1.0}])
def test_bad_config_raises(kwargs):
    with pytest.raises(NudgebotError):
        StallConfig(**kwargs)
