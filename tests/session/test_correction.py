"""The correction state machine driven directly: bumps, sustained pushes, contact hysteresis."""

import numpy as np
import pytest

from nudgebot.errors import NudgebotError
from nudgebot.session.correction import CorrectionConfig, CorrectionWatch, Interaction, Outcome, correction_record
from nudgebot.session.interfaces import PushRecord

DT = 0.01  # s, the belief rate


def force(newtons: float) -> np.ndarray:
    return np.array([0.0, newtons, 0.0, 0.0, 0.0, 0.0])  # (6,) world


def drive(watch, t, seconds, confidence, newtons):
    """Step the watch for ``seconds`` with a constant confidence and push force; the verdicts."""
    verdicts = []
    for _ in range(int(round(seconds / DT))):
        contact = watch.in_contact(force(newtons), 0.0)
        verdicts.append(watch.update(t, DT, confidence, contact))
        t += DT
    return t, verdicts


def outcomes(verdicts):
    return [v.outcome for v in verdicts if v.outcome is not Outcome.NONE]


def test_quiet_and_confident_nothing_happens():
    watch = CorrectionWatch()
    _, verdicts = drive(watch, 0.0, 2.0, 1.0, 0.0)
    assert outcomes(verdicts) == [] and watch.interaction is None and not watch.person_present


def test_a_short_bump_is_dismissed_and_nothing_follows_while_c_recovers():
    watch = CorrectionWatch()
    t, v1 = drive(watch, 0.0, 0.1, 1.0, 10.0)        # 0.1 s of contact < min_push_s
    assert outcomes(v1) == [Outcome.STARTED]
    t, v2 = drive(watch, t, 0.5, 0.8, 0.0)           # let go; c dipped, between low and high
    assert outcomes(v2) == [Outcome.BUMP]
    bump = next(v for v in v2 if v.outcome is Outcome.BUMP)
    assert bump.interaction.pushed_s < watch.config.min_push_s
    # the bump ended after release_s of quiet, not later
    assert bump.interaction.quiet_s == pytest.approx(watch.config.release_s, abs=DT / 2)
    assert watch.interaction is None and not watch.person_present
    # while c climbs back (below high) nothing starts, and nothing once it is back
    _, v3 = drive(watch, t, 0.2, 0.95, 0.0)
    assert not watch.person_present and outcomes(v3) == []


def test_after_a_bump_low_confidence_alone_starts_nothing_but_a_new_touch_does():
    watch = CorrectionWatch()
    t, _ = drive(watch, 0.0, 0.1, 1.0, 10.0)
    t, v1 = drive(watch, t, 0.3, 0.3, 0.0)           # bump dismissed; c far below high, still recovering
    assert outcomes(v1) == [Outcome.BUMP] and not watch.person_present
    t, v2 = drive(watch, t, 1.0, 0.3, 0.0)           # no train of empty interactions while c climbs back
    assert outcomes(v2) == [] and watch.interaction is None
    _, v3 = drive(watch, t, 0.1, 0.3, 10.0)          # but the person touching again is heard at once
    assert outcomes(v3) == [Outcome.STARTED]


def test_a_sustained_push_is_over_once_c_has_stayed_high_for_hold_s():
    watch = CorrectionWatch()
    cfg = watch.config
    t, pushing = drive(watch, 0.0, 1.0, 0.2, 15.0)   # a real push: long contact, low confidence
    assert outcomes(pushing) == [Outcome.STARTED]
    assert watch.interaction.pushed_s == pytest.approx(1.0 - DT)  # the starting step counts no time
    t, letting_go = drive(watch, t, 0.3, 0.5, 0.0)   # let go, c still recovering: not over
    assert outcomes(letting_go) == []
    t, recovered = drive(watch, t, 1.0, 0.95, 0.0)   # c ≥ high with no contact
    assert outcomes(recovered) == [Outcome.OVER]
    steps = next(i for i, v in enumerate(recovered) if v.outcome is Outcome.OVER) + 1
    assert steps * DT == pytest.approx(cfg.hold_s, abs=DT / 2)
    assert watch.interaction is None and not watch.person_present


def test_contact_resets_the_recovery_clock():
    watch = CorrectionWatch()
    t, _ = drive(watch, 0.0, 0.5, 0.2, 15.0)
    t, first = drive(watch, t, 0.2, 0.95, 0.0)       # recovered for less than hold_s ...
    t, touch = drive(watch, t, 0.05, 0.95, 15.0)     # ... then a touch
    t, second = drive(watch, t, 0.25, 0.95, 0.0)     # hold_s − 0.05 s: still not long enough
    assert outcomes(first + touch + second) == []
    _, third = drive(watch, t, 0.1, 0.95, 0.0)
    assert outcomes(third) == [Outcome.OVER]


def test_low_confidence_alone_is_no_person_and_starts_nothing():
    # the arm's own lag lowers c with nobody there (issue 21): only contact is evidence of a person
    watch = CorrectionWatch()
    _, verdicts = drive(watch, 0.0, 2.0, 0.0, 0.0)
    assert outcomes(verdicts) == [] and not watch.person_present
    _, verdicts = drive(watch, 2.0, 0.02, 1.0, 10.0)  # a touch starts one, whatever c is
    assert outcomes(verdicts) == [Outcome.STARTED] and watch.person_present


def test_without_a_force_estimate_tracking_error_beyond_the_push_error_is_the_person():
    watch = CorrectionWatch()
    for error, present in ((0.05, False), (0.1, True)):
        contact = watch.in_contact(None, error)
        watch.update(0.0, DT, 0.0, contact)
        assert watch.person_present is present


def test_contact_hysteresis_starts_above_the_force_and_ends_below_the_release():
    cfg = CorrectionConfig(contact_force_n=2.0, contact_release_n=0.5)
    watch = CorrectionWatch(cfg)
    assert not watch.in_contact(force(1.5), 0.0)     # below the start threshold
    assert watch.in_contact(force(2.5), 0.0)         # above: touching
    assert watch.in_contact(force(1.0), 0.0)         # a touch in progress continues above the release
    assert watch.touching
    assert not watch.in_contact(force(0.4), 0.0)     # below the release: ended
    assert not watch.in_contact(force(1.0), 0.0)     # and needs the start threshold again
    assert watch.in_contact(-force(2.1), 0.0)        # direction does not matter


def test_without_a_force_estimate_the_tracking_error_decides():
    watch = CorrectionWatch()
    watch.touching = True
    assert watch.in_contact(None, 0.1) and not watch.touching
    assert not watch.in_contact(None, 0.05)


def test_reset_clears_the_interaction_but_not_contact():
    watch = CorrectionWatch()
    drive(watch, 0.0, 0.1, 0.5, 10.0)
    watch.reset()
    assert watch.interaction is None and not watch.person_present and watch.touching


def test_correction_record_uses_the_push_when_known():
    inter = Interaction(t_start=1.23456, pushed_s=0.8)
    push = PushRecord("on the stove", "place 'on the counter'", False, 1.0, 2.0, 14.987, 3.14159)
    record = correction_record(3.0004, inter, push, "place 'on the counter'", "place 'on the stove'")
    assert record == {"t_push_start": 1.0, "t_detected": 3.0, "from": "place 'on the counter'",
                      "to": "place 'on the stove'", "peak_force_n": 14.99, "impulse_ns": 3.142}
    unknown = correction_record(3.0, inter, None, "a", "b")
    assert unknown["t_push_start"] == 1.235 and unknown["peak_force_n"] == 0.0


def test_without_an_overlapping_push_the_effort_is_the_force_estimates():
    watch = CorrectionWatch()
    drive(watch, 0.0, 0.5, 0.5, 12.0)                # e.g. a mouse drag: no person's push record
    inter = watch.interaction
    assert inter.peak_force_n == pytest.approx(12.0)
    assert inter.impulse_ns == pytest.approx(12.0 * (0.5 - DT))    # the starting step counts no time
    stale = PushRecord("in the sink", "move 'beans'", False, -3.0, -2.0, 19.0, 5.0)   # ended before
    record = correction_record(1.0, inter, stale, "a", "b")
    assert (record["t_push_start"], record["peak_force_n"], record["impulse_ns"]) == (0.0, 12.0, 5.88)
    ongoing = PushRecord("in the sink", "a", False, 0.1, None, 15.0, 4.0)             # still pushing
    assert correction_record(1.0, inter, ongoing, "a", "b")["peak_force_n"] == 15.0


@pytest.mark.parametrize("kwargs", [{"high": 0.0}, {"high": 1.2},
                                    {"contact_release_n": 3.0}, {"contact_release_n": 0.0}, {"hold_s": -1.0}])
def test_bad_config_raises(kwargs):
    with pytest.raises(NudgebotError):
        CorrectionConfig(**kwargs)
