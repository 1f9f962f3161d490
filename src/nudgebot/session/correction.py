"""Correction detection (docs/design.md "Foundations" and "No correction without a person").

:class:`CorrectionWatch` is the state machine the session steps at the belief
rate while an action runs. Only evidence of a person starts an *interaction*:
contact in the arm's external wrench estimate (a push's force or a twist's moment), or, for an arm without one,
tracking error above ``push_error_m_s`` (which a feed-forward controller in free
motion does not reach). Low confidence alone starts nothing: the arm's own lag
is not a person (the paper replenishes on confidence alone; issue 21 is what
that does in a dense scene). While an interaction runs, and only then, the
session lets the belief leave the planned action.

One whose active push lasted less than ``min_push_s`` before the person let go
for ``release_s`` is a *bump* and is dismissed (the caller returns the belief
to the planned action); otherwise, once confidence has stayed above ``high``
with no contact for ``hold_s`` (or the arm has come to rest at the estimate's attractor for
that long), the interaction is *over* and the caller maps
the belief's estimate to the nearest dictionary action: a different one is a
correction, and either way the arm then tracks that action's own attractor.

Contact comes from the arm's external wrench estimate, less its tared biases, with hysteresis
(holding a compliant arm in place takes little force, so a touch in progress ends only below the
release threshold): the force above its threshold, or the moment above its own (a person who only
turns the hand, tilt for untilt, pushes no force). The thresholds are set by the estimate's noise floor,
never below ``contact_force_n`` and ``contact_release_n`` (N) and ``contact_moment_nm`` and
``contact_release_nm`` (N·m) (:mod:`nudgebot.session.contact`).

An interaction whose contact moves nothing — the wrench estimate stays above its threshold while the hand
stays within ``idle_move_m`` and ``idle_turn_rad`` of where it was and so does the belief's estimate, for
``idle_s`` — is no person steering the arm: it ends (*idle*), the steady wrench that
started it is taken into the bias, and the action goes on; so does one whose contact has lasted
``max_push_s`` in all. So a force the estimate cannot explain (an unmodelled payload, a drifting
sensor) never freezes the arm.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from nudgebot._checks import check_nonnegative, check_positive
from nudgebot.errors import NudgebotError
from nudgebot.geometry import quat_angle
from nudgebot.session.contact import ContactConfig, ForceBaseline


@dataclass(frozen=True)
class CorrectionConfig:
    """high: confidence at which an interaction has recovered; hold_s: how long c must stay above it;
    min_push_s: shorter active contact is a bump; release_s: no contact for this long, the person has
    let go; contact_force_n / contact_release_n: the smallest external force (N) that starts / ends a
    touch (the tared noise floor may raise both); contact_moment_nm / contact_release_nm: the same for the
    external moment (N·m), a twist of the hand; push_error_m_s: without a force estimate, tracking
    error (m/s) that counts as a push; idle_s, idle_move_m, idle_turn_rad: an interaction in which neither
    the hand nor the belief's estimate moved more than idle_move_m (m) or turned more than idle_turn_rad
    (rad) for idle_s (s) ends as idle, and so does one whose
    contact has lasted max_push_s (s) in all (no correction takes that long: a steady force the estimate
    cannot explain, which may move the arm, such as an unmodelled payload)."""

    high: float = 0.9
    hold_s: float = 0.3
    min_push_s: float = 0.3
    release_s: float = 0.2
    contact_force_n: float = 2.0
    contact_release_n: float = 0.5
    contact_moment_nm: float = 1.0
    contact_release_nm: float = 0.3
    push_error_m_s: float = 0.08
    idle_s: float = 2.0
    idle_move_m: float = 0.01
    idle_turn_rad: float = 0.02
    max_push_s: float = 10.0

    def __post_init__(self) -> None:
        if not 0.0 < self.high <= 1.0:
            raise NudgebotError(f"CorrectionConfig.high (correction_high): expected 0 < high <= 1, got {self.high!r}")
        if not 0.0 < self.contact_release_n <= self.contact_force_n:
            raise NudgebotError(f"CorrectionConfig: expected 0 < contact_release_n <= contact_force_n, got "
                                f"{self.contact_release_n} and {self.contact_force_n} N")
        if not 0.0 < self.contact_release_nm <= self.contact_moment_nm:
            raise NudgebotError(f"CorrectionConfig: expected 0 < contact_release_nm <= contact_moment_nm, got "
                                f"{self.contact_release_nm} and {self.contact_moment_nm} N·m")
        check_nonnegative("CorrectionConfig", hold_s=self.hold_s, min_push_s=self.min_push_s,
                          release_s=self.release_s, push_error_m_s=self.push_error_m_s)
        check_positive("CorrectionConfig", idle_s=self.idle_s, idle_move_m=self.idle_move_m,
                       idle_turn_rad=self.idle_turn_rad, max_push_s=self.max_push_s)


@dataclass
class Interaction:
    """A stretch that began with contact: the person may be correcting. Times in s."""

    t_start: float
    pushed_s: float = 0.0      # contact time so far
    peak_force_n: float = 0.0  # largest estimated external force so far (0 without an estimate)
    impulse_ns: float = 0.0    # its integral over the interaction
    quiet_s: float = 0.0       # time since the last contact
    recovered_s: float = 0.0   # time c has stayed >= high, or the arm settled at the estimate, without contact
    idle_s: float = 0.0        # time neither the hand nor the estimate has moved idle_move_m
    peak_moment_nm: float = 0.0  # largest estimated external moment so far (N·m)
    anchor: tuple | None = None  # (hand (3,) m, estimate's attractor (3,) m, their orientations (4,) wxyz
    #                              or None) when they last moved


class Outcome(enum.Enum):
    NONE = "none"          # nothing new
    STARTED = "started"    # an interaction began (someone touched the robot)
    BUMP = "bump"          # it was a bump: dismiss it, return the belief to the planned action
    OVER = "over"          # it is over: map the estimate to an action (a different one is a correction)
    IDLE = "idle"          # it moved nothing for idle_s: no person; dismiss it, the force goes into the bias


class Verdict(NamedTuple):
    outcome: Outcome
    interaction: Interaction | None   # the interaction the outcome is about (None for NONE before any)


class CorrectionWatch:
    """State: the interaction in progress, contact (with hysteresis), the force estimate's baseline."""

    def __init__(self, config: CorrectionConfig = CorrectionConfig(), contact: ContactConfig = ContactConfig()) -> None:
        self.config = config
        self.baseline = ForceBaseline(contact, config.contact_force_n, config.contact_release_n,
                                      config.contact_moment_nm, config.contact_release_nm)
        self.interaction: Interaction | None = None
        self.touching = False   # contact known from a force estimate; the monitor counts a held robot as error
        self.force_n = 0.0      # the last estimated external force (N) less the bias, 0 when the arm cannot tell
        self.moment_nm = 0.0    # the last estimated external moment (N·m) less its bias, likewise
        self.twist_only = False  # the touch on began by its moment alone (a turn of the hand, no push)

    def reset(self) -> None:
        """A new action: no interaction (contact is physical and carries over)."""
        self.interaction = None

    @property
    def person_present(self) -> bool:
        """An interaction is in progress: there was evidence of a person, and it is not over yet."""
        return self.interaction is not None

    @property
    def person_guiding(self) -> bool:
        """In contact now, or let go less than ``release_s`` ago: the person's hand is on the arm."""
        inter = self.interaction
        return inter is not None and inter.quiet_s < self.config.release_s

    def in_contact(self, wrench_estimate: np.ndarray | None, tracking_error_m_s: float) -> bool:
        """Is someone pushing the robot? ``wrench_estimate`` (6,) [N, N·m] world, or None if the arm
        cannot tell (then the tracking error, m/s, decides). Contact starts with the force or the moment
        above its threshold; a touch begun by its moment alone (a twist) ends when both are below their
        release thresholds, one begun by a push when its force is. Updates :attr:`touching`."""
        cfg, baseline = self.config, self.baseline
        if wrench_estimate is None:
            self.touching, self.twist_only, self.force_n, self.moment_nm = False, False, 0.0, 0.0
            return tracking_error_m_s > cfg.push_error_m_s
        force, moment = baseline.corrected(wrench_estimate), baseline.corrected_moment(wrench_estimate)
        self.force_n = math.sqrt(float(np.dot(force, force)))
        self.moment_nm = math.sqrt(float(np.dot(moment, moment)))
        if not self.touching:
            self.touching = self.force_n > baseline.on_n or self.moment_nm > baseline.on_nm
            self.twist_only = self.touching and self.force_n <= baseline.on_n
        elif self.twist_only:
            self.touching = self.force_n > baseline.off_n or self.moment_nm > baseline.off_nm
        else:  # a push's touch ends with its force: the moment's tail after a push and turn is no hand
            self.touching = self.force_n > baseline.off_n
        return self.touching

    def between_actions(self, t: float, dt: float, wrench_estimate: np.ndarray | None) -> None:
        """No action runs (or the tare is not over): the baseline tares, then follows a slow drift."""
        baseline = self.baseline
        if not baseline.tared:
            baseline.tare_sample(t, wrench_estimate)
        else:
            baseline.follow(wrench_estimate, dt)

    def update(self, t: float, dt: float, confidence: float, contact: bool, hand_m: np.ndarray | None = None,
               estimate_m: np.ndarray | None = None, settled: bool = False, hand_q: np.ndarray | None = None,
               estimate_q: np.ndarray | None = None) -> Verdict:
        """One step of ``dt`` s at sim time ``t`` with confidence c and contact (see :meth:`in_contact`,
        whose force estimate the interaction's effort accumulates); ``hand_m`` (3,) m and ``estimate_m``
        (3,) m, the hand's position and the belief's attractor, and ``hand_q``, ``estimate_q`` (4,) wxyz their
        orientations (None: position alone), tell an interaction that moves nothing;
        ``settled``: the arm has come to rest at the estimate's attractor (the person let it arrive where
        they pushed it: over like a recovered confidence)."""
        cfg, inter = self.config, self.interaction
        if inter is None:
            if not contact:  # low confidence alone is no person: the arm's own lag, or c climbing back
                return Verdict(Outcome.NONE, None)
            inter = self.interaction = Interaction(t, peak_force_n=self.force_n, peak_moment_nm=self.moment_nm)
            if hand_m is not None and estimate_m is not None:
                inter.anchor = _anchor(hand_m, estimate_m, hand_q, estimate_q)
            return Verdict(Outcome.STARTED, inter)
        if self._idle(inter, dt, contact, _anchor(hand_m, estimate_m, hand_q, estimate_q)):
            self.interaction = None
            return Verdict(Outcome.IDLE, inter)
        inter.peak_force_n = max(inter.peak_force_n, self.force_n)
        inter.peak_moment_nm = max(inter.peak_moment_nm, self.moment_nm)
        inter.impulse_ns += self.force_n * dt
        if contact:
            inter.pushed_s += dt
            inter.quiet_s = 0.0
        else:
            inter.quiet_s += dt
        if inter.pushed_s < cfg.min_push_s and inter.quiet_s >= cfg.release_s:
            # a bump: too short to mean anything; the belief returns to the planned action
            self.interaction = None
            return Verdict(Outcome.BUMP, inter)
        recovered = (confidence >= cfg.high or settled) and not contact
        inter.recovered_s = inter.recovered_s + dt if recovered else 0.0
        if inter.recovered_s < cfg.hold_s:
            return Verdict(Outcome.NONE, inter)
        self.interaction = None
        return Verdict(Outcome.OVER, inter)

    def _idle(self, inter: Interaction, dt: float, contact: bool, now: tuple | None) -> bool:
        """Advance the interaction's idle time: contact that neither moves nor turns the hand or the
        estimate (``now``: see :func:`_anchor`, None if unknown). True once that has lasted ``idle_s`` (no
        contact: the arm is converging, confidence recovering)."""
        if inter.pushed_s >= self.config.max_push_s:
            return True
        if now is None:
            return False
        if not contact or inter.anchor is None:
            inter.anchor, inter.idle_s = now, 0.0
            return False
        cfg = self.config
        if _moved(inter.anchor, now, cfg.idle_move_m, cfg.idle_turn_rad):
            inter.anchor, inter.idle_s = now, 0.0
            return False
        inter.idle_s += dt
        return inter.idle_s >= cfg.idle_s


def _anchor(hand_m: np.ndarray | None, estimate_m: np.ndarray | None, hand_q: np.ndarray | None,
            estimate_q: np.ndarray | None) -> tuple | None:
    """Where the hand and the estimate stand: positions (3,) m copied, orientations (4,) wxyz copied or
    None; None without both positions."""
    if hand_m is None or estimate_m is None:
        return None
    return (hand_m.copy(), estimate_m.copy(), None if hand_q is None else hand_q.copy(),
            None if estimate_q is None else estimate_q.copy())


def _moved(before: tuple, now: tuple, limit_m: float, limit_rad: float) -> bool:
    """Has the hand or the estimate moved more than ``limit_m`` or turned more than ``limit_rad`` between
    two anchors (a turn counts where both anchors know the orientation)?"""
    if math.dist(now[0], before[0]) > limit_m or math.dist(now[1], before[1]) > limit_m:
        return True
    return any(q0 is not None and q1 is not None and float(quat_angle(q0, q1)) > limit_rad
               for q0, q1 in ((before[2], now[2]), (before[3], now[3])))


def correction_record(t: float, interaction: Interaction, push, from_text: str, to_text: str) -> dict:
    """The JSON-able record of a detected correction.

    ``push``: the simulated person's latest push record (``t_start``, ``t_end``, ``peak_force_n``,
    ``impulse_ns``), exact, used if it overlaps the interaction; otherwise (a real person, a mouse
    drag in the viewer, or an older push) the effort is the interaction's, from the arm's external
    force estimate.
    """
    if push is not None and (push.t_end is None or push.t_end >= interaction.t_start):
        start, peak, impulse = push.t_start, push.peak_force_n, push.impulse_ns
    else:
        start, peak, impulse = interaction.t_start, interaction.peak_force_n, interaction.impulse_ns
    return {"t_push_start": round(start, 3), "t_detected": round(t, 3), "from": from_text, "to": to_text,
            "peak_force_n": round(peak, 2), "impulse_ns": round(impulse, 3)}
