"""The closed loop: planner action → DS → compliant control → a push → belief → correction.

:class:`Session` owns the state of one run. Control runs at 1 kHz, the belief at ``belief_hz``
(≥ 100 Hz), the hand-intent filter at ``hand_hz``; the planner is asked through
:class:`~nudgebot.session.planning.PlannerLink`, the robot holding compliant while it thinks.
An action starts (particles reset to it), is tracked, and completes at its attractor (pick
attaches, place releases), fails on timeout or when it stalls (``action_stalled``); then the
planner is asked again. Corrections (docs/design.md): only during an interaction (begun by contact,
:class:`~nudgebot.session.correction.CorrectionWatch`) does the arm track the belief's estimate,
and only while the person's hand is on the arm does the belief replenish. A bump returns to the
planned action; an interaction that is over maps the estimate to the nearest valid action, whose
attractor the arm then goes to; if that differs from the executing action it is a correction:
recorded, executed, and told to the planner.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from nudgebot.belief.filter import BeliefFilter
from nudgebot.belief.hand_intent import HandIntent
from nudgebot.belief.worker import BeliefWorker
from nudgebot.ds import DSAction, DSActionSet
from nudgebot.geometry import pose_error_norms
from nudgebot.planner.planner import Planner
from nudgebot.planner.prompts import PlannerState
from nudgebot.robot.base import Robot
from nudgebot.scenario import Scenario
from nudgebot.session.config import SessionConfig
from nudgebot.session.controller import CO_CARRY_GAIN_SCALE, CompliantController
from nudgebot.session.correction import CorrectionWatch, Outcome, correction_record
from nudgebot.session.events import EventLog
from nudgebot.session.interfaces import ZERO_WRENCH, Person, Physics
from nudgebot.session.planning import PlannerLink
from nudgebot.session.stall import StallConfig, StallWatch
from nudgebot.session.trace import Trace
from nudgebot.task.actions import ActionDictionary, SemanticAction, Verb
from nudgebot.task.route import Legs, RoutePlanner
from nudgebot.task.state import planner_state
from nudgebot.task.world import World

__all__ = ["Session", "SessionConfig"]


@dataclass
class _Running:
    """The action being executed."""

    planned: SemanticAction               # what the planner chose
    executing: SemanticAction             # what the robot does (the correction, once detected)
    ds: DSAction
    t_start: float
    state: PlannerState                   # the planner state it was chosen in
    corrected_from: SemanticAction | None = None


class Session:
    """One run of the loop on ``robot`` (connected) in ``world``.

    In simulation ``physics`` advances the world after every command and ``person`` pushes the arm and
    moves a hand; on a real arm both are None: the arm's own clock paces the loop (``read_unchecked``
    waits for its next state) and the real person's force shows in its external-wrench estimate.
    ``reachable(position (3,), orientation (4,)) -> bool``, if given, keeps the actions the arm cannot
    reach from the planner. ``route``, if given, chooses the via poses of each action's route
    (:class:`~nudgebot.task.route.Legs`); without it every action moves straight, as in the paper.
    """

    def __init__(self, scenario: Scenario, planner: Planner, events: EventLog,
                 config: SessionConfig = SessionConfig(), rng: np.random.Generator | None = None, *,
                 robot: Robot, world: World, person: Person | None = None, physics: Physics | None = None,
                 reachable: Callable[[np.ndarray, np.ndarray], bool] | None = None,
                 route: RoutePlanner | None = None) -> None:
        self.scenario = scenario
        self.planner = planner
        self.events = events
        self.config = config
        self.rng = rng if rng is not None else np.random.default_rng(scenario.run.seed)
        self.world = world
        self.robot = robot
        self.physics = physics
        self.dt = robot.timestep_s
        self.controller = CompliantController(config.confidence, config.impedance, config.start_ramp_s, self.dt)
        self.monitor = self.controller.monitor
        self._ramp_at, self._command = self.controller.ramp, self.controller.command  # bound once: 1 kHz
        # its own stream: in a worker the generator lives in another process
        belief_rng = self.rng.spawn(1)[0]
        self.belief = (BeliefWorker if config.belief_worker else BeliefFilter)(config.belief, belief_rng)
        self.person = person
        self.trace = Trace(scenario.scene.names)
        self.hand_intent = HandIntent(self.trace.objects, config.hand_particles, config.hand_confidence, self.rng)
        self.actions: list[dict] = []
        self.corrections: list[dict] = []
        self._reachable = reachable  # actions the arm cannot reach: not offered
        self._dictionary = ActionDictionary(self.world.scene, reachable=self._reachable)
        self._running: _Running | None = None
        self.legs = Legs(route)  # the running action's route: via legs, then its own DS
        self.watch = CorrectionWatch(config.correction, config.contact)
        self.stall = StallWatch(StallConfig(tolerance_m=config.complete_position_m,
                                            tolerance_rad=config.complete_angle_rad))
        # the first action waits for the force estimate's tare (nudgebot.session.contact)
        self.planning = PlannerLink(planner, events, max(config.first_query_s, config.contact.tare_s),
                                    config.replan_after_hold_s, config.pace_planner)
        self._last: dict = {"action": None, "outcome": None, "correction": None, "executed": None}
        self._sync_payload()
        start = self.robot.read()
        self._estimate = DSAction(start.ee_position, start.ee_quat)
        self._estimate_last = None
        self._hold(self._estimate)
        self._steps = 0
        self._belief_every = max(1, round(1.0 / (config.belief_hz * self.dt)))
        self._hand_every = max(1, round(1.0 / (config.hand_hz * self.dt)))
        self._record_every = max(1, round(1.0 / (config.record_hz * self.dt)))
        self.stop_requested = False
        self.wall_time_s = 0.0
        self._force_applied = False
        self._belief_c = 1.0  # the confidence the belief was last given: its resample rate is 1 − it
        self.user_force: np.ndarray | None = None  # (3,) N world, e.g. a mouse drag in the viewer

    # -- public ------------------------------------------------------------------------------------------
    @property
    def human_approaching(self) -> str | None:
        """The object the person's hand is approaching (hand-intent filter), or None."""
        return self.hand_intent.approaching

    @property
    def running_action(self) -> SemanticAction | None:
        """The action the arm executes now (the correction, once one is detected), or None."""
        return self._running.executing if self._running is not None else None

    @property
    def planned_action(self) -> SemanticAction | None:
        """The planner's choice for the action running now, or None."""
        return self._running.planned if self._running is not None else None

    @property
    def thinking(self) -> bool:
        """A planner decision is pending."""
        return self.planning.thinking

    @property
    def tracked(self) -> DSAction:
        """The DS the arm tracks now: the running action's, the belief's estimate during an
        interaction, or a hold at the pose where the last action ended."""
        return self._estimate

    @property
    def expected_next_state(self) -> PlannerState | None:
        """The planner state the running action is expected to end in, if it was prepared for a prefetch."""
        return self.planning.expected_next_state

    @property
    def rejected_replies(self) -> int:
        """Planner replies rejected so far (unparsable or not a valid action)."""
        return self.planning.rejected_replies

    @property
    def unreachable_actions(self) -> tuple:
        """The scene's actions the arm cannot reach from rest, so never offered to the planner."""
        return tuple(self._dictionary.unreachable)

    @property
    def time_s(self) -> float:
        return self._steps * self.dt

    def run(self, duration_s: float | None = None, until_idle: bool = False,
            progress: Callable[["Session"], None] | None = None, progress_every_s: float = 0.5) -> None:
        """Advance the loop for ``duration_s`` sim seconds (default: the scenario's), or until the planner
        has nothing left to do when ``until_idle`` (a scripted backend out of replies)."""
        duration_s = self.scenario.run.duration_s if duration_s is None else duration_s
        start_wall = time.perf_counter()
        end_step = self._steps + int(round(duration_s / self.dt))
        report_every = max(1, int(progress_every_s / self.dt))
        if self._steps == 0:
            self.events.emit("session_started", 0.0, scenario=self.scenario.name,
                             backend=getattr(self.planner.backend, "name", "?"),
                             unreachable=[a.text for a in self._dictionary.unreachable])
        try:
            while self._steps < end_step and not self.stop_requested:
                self._tick()
                if progress is not None and self._steps % report_every == 0:
                    progress(self)
                if until_idle and self.idle:
                    break
        finally:
            self.wall_time_s += time.perf_counter() - start_wall

    @property
    def idle(self) -> bool:
        """No action running and the planner has given up (nothing left to do)."""
        return self._running is None and self.planning.idle

    def attractor(self, action: SemanticAction) -> DSAction | None:
        """The DS of ``action`` in the current scene state, or None if it is not valid now."""
        return self._dictionary.to_ds(action) if action in self._dictionary else None

    def close(self) -> None:
        self.events.emit("session_ended", self.time_s, wall_time_s=round(self.wall_time_s, 3))
        self.planning.close()
        self.belief.close()
        self.robot.disconnect()

    # -- the 1 kHz tick ------------------------------------------------------------------------------------
    def _tick(self) -> None:
        """One control period (plain floats: nudgebot.session.controller); the belief, hand filter, event
        checks and trace run at lower rates."""
        step, robot, running = self._steps, self.robot, self._running
        t = step * self.dt
        slow = step % self._belief_every == 0
        record = step % self._record_every == 0
        if running is None:
            self._plan(t)
            running = self._running
        # the robot's buffers (a real arm waits here for its next state): read before the physics step
        state = robot.read_unchecked()
        ramp = self._ramp_at(t)
        twist = state.ee_twist.tolist()  # 6 floats [m/s, rad/s] world
        gain_scale = CO_CARRY_GAIN_SCALE if running is not None and running.executing.verb is Verb.CO_CARRY else 1.0
        command, desired, confidence, g_trans, g_rot = self._command(
            self._estimate, state.ee_position, state.ee_quat, twist, ramp, self.watch.touching, gain_scale)
        wrench = ZERO_WRENCH
        if self.physics is not None:  # the simulated person's push, or the viewer's checked drag
            if self.person is not None:
                wrench = self.person.force(t, self.dt, state.ee_position, state.ee_quat, state.ee_twist, desired)
            if self.user_force is not None:
                wrench = wrench + np.concatenate((self.user_force, np.zeros(3)))
            if self._force_applied or (wrench is not ZERO_WRENCH and wrench.any()):
                self._force_applied = self.physics.apply_external_wrench_unchecked(wrench)
        # the command goes out first: a real arm's cycle ends there. The belief update and the checks act on
        # this tick's state and take effect from the next command on
        robot.send_wrench_unchecked(command)
        if slow:
            # only while the person's hand is on the arm does the belief replenish (r = 1 − c) with its noise
            # raised; only during an interaction does the arm track its estimate, else the executing
            # action's own DS (docs/design.md: the arm's own lag is not a person)
            person, guiding = self.watch.person_present, self.watch.person_guiding
            c = self._belief_c = self.monitor.confidence.value if guiding else 1.0
            # a worker answers with the previous update's estimate (None right after a reset). A robot's
            # state is valid by construction (the simulator raises once MuJoCo diverges; a driver reports
            # unit quaternions), and c and the ramp are in [0, 1]: no second check at 100 Hz. Once the
            # person has let go the arm moves on the estimate itself: its motion is no evidence, and an arm
            # slowed by friction would pull the belief toward a nearer attractor, so the estimate is held
            estimate = (None if person and not guiding else
                        self.belief.update_validated(state.ee_position, state.ee_quat, state.ee_twist, c, ramp))
            if estimate is not None:
                self._estimate_last = estimate
                if person:
                    self._estimate = estimate.action
            if self.config.feedforward:  # Λ(q) held over a belief period: it changes slowly with q
                self.controller.inertia = robot.task_inertia()
        if self.person is not None and step % self._hand_every == 0:
            self._update_hand(t)
        if slow:
            self._log_pushes()  # first: a push began before the watch can see it, so the log stays in time order
            if self._running is None or not self.watch.baseline.tared:
                self._between_actions(t, self._belief_every * self.dt)
            if self._running is not None:
                self._watch_correction(t, self._belief_every * self.dt, confidence.value, self.monitor.mean_error[0],
                                       state)
                self.world.follow_hand(state.ee_position)
                if self._running is not None:
                    self._check_completion(t, state)
        if record:
            force = wrench[:3] if self.physics is not None else self.external_force()
            self._record(t, state, twist, desired, confidence, (g_trans, g_rot), force)
        if self.physics is not None:
            self.physics.step()
        self._steps += 1

    # -- planning ------------------------------------------------------------------------------------------
    def _planner_state(self) -> PlannerState:
        state, cfg = self.robot.read(), self.config
        return planner_state(self.world.scene, self._last, self.human_approaching, self._dictionary,
                             state.ee_position, state.ee_quat, cfg.complete_position_m, cfg.complete_angle_rad)

    def _prefetch_next(self) -> None:
        """While an action runs, let the planner prepare the decision it is expected to need next."""
        run, cfg = self._running, self.config
        if cfg.prefetch_planner and run is not None:
            self.planning.prefetch(self.world.scene, run.executing, run.corrected_from is not None, run.ds,
                                   self.human_approaching, cfg.complete_position_m, cfg.complete_angle_rad,
                                   self._reachable)

    def _plan(self, t: float) -> None:
        chosen = self.planning.poll(t, self._planner_state, lambda: self.world.scene)
        if chosen is not None:
            self._start(*chosen, t)

    # -- corrections (docs/design.md) ------------------------------------------------------------------
    def _watch_correction(self, t: float, dt: float, c: float, tracking_error: float, state) -> None:
        """Called every ``dt`` s while an action runs: step the watch with confidence ``c``, the windowed
        tracking error (m/s, the contact fallback of an arm without a force estimate) and the arm's state
        (where the hand is, whether it has come to rest at the estimate's attractor), and act on its verdict."""
        run, estimate = self._running, self.robot.external_wrench_estimate()
        contact = self.watch.in_contact(estimate, tracking_error)
        cfg, target = self.config, self._estimate.position
        hand_m = state.ee_position
        settled = (math.dist(hand_m, target) < cfg.complete_position_m
                   and math.hypot(*state.ee_twist[:3].tolist()) < cfg.complete_speed_m_s)
        outcome, inter = self.watch.update(t, dt, c, contact, hand_m, target, settled)
        if outcome is Outcome.STARTED:
            self.events.emit("correction_started", t, action=run.executing, confidence=round(c, 3),
                             contact=contact, force_n=round(self.watch.force_n, 2))
            return
        if outcome is Outcome.NONE:
            return
        if outcome is Outcome.IDLE:
            # nothing moved: no person steers the arm. The steady force goes into the bias and the action
            # goes on (docs/design.md "Contact means a person")
            self.watch.baseline.absorb(estimate)
            self.events.emit("correction_dismissed", t, action=run.executing, pushed_s=round(inter.pushed_s, 3),
                             reason=("contact without end" if inter.pushed_s >= self.config.correction.max_push_s
                                     else "nothing moved"), force_n=round(self.watch.force_n, 2))
            self._follow(self.legs.start(self._joints, run.ds))  # on to its attractor, by a route from here
            self.monitor.reset(1.0, settle=True)
            return
        target = run.executing if outcome is Outcome.BUMP else self._dictionary.correction_target(
            self._estimate.position, self._estimate.orientation, run.executing)
        if target == run.executing:
            self.events.emit("correction_dismissed", t, action=run.executing, pushed_s=round(inter.pushed_s, 3))
            # a bump, or a push that ended where the action was going: its own attractor, which completion checks
            self._follow(self.legs.start(self._joints, run.ds))
            if outcome is Outcome.BUMP:
                # nothing meant: the action goes on confident until the arm tracks it again; left to climb
                # back from near 0 at the ascent rate, the gains stayed low, the arm drifted where the bump
                # sent it and the stall watch failed the action (docs/sweep.md)
                self.monitor.reset(1.0, settle=True)
            return
        push = self.person.records[-1] if self.person is not None and self.person.records else None
        correction = correction_record(t, inter, push, run.executing.text, target.text)
        self.corrections.append(correction)
        self.events.emit("correction_detected", t, **correction)
        self.planner.record_correction(run.state, run.executing, target)
        run.corrected_from, run.executing = run.planned, target
        run.ds = self._dictionary.to_ds(target)
        # the arm converges to the corrected action's own attractor, by a route from where it is
        self._follow(self.legs.start(self._joints, run.ds))
        # the corrected action starts like a planner action: confident (c is already ≥ correction_high,
        # so gains barely change), with no soft start since the robot is already moving
        self.monitor.reset(1.0)
        self._prefetch_next()  # the next prompt now reports the correction

    def _sync_payload(self) -> None:
        """Tell the arm what its hand holds weighs (the held object's ``mass_kg``, 0 for nothing)."""
        held = self.world.robot_holding
        self.robot.set_payload(self.world.scene[held].mass_kg if held is not None else 0.0)

    def _between_actions(self, t: float, dt: float) -> None:
        """The force estimate's tare at the start, then its slow drift while the arm holds."""
        baseline = self.watch.baseline
        was_tared = baseline.tared
        self.watch.between_actions(t, dt, self.robot.external_wrench_estimate())
        if baseline.tared and not was_tared:
            self.events.emit("contact_tared", t, bias_n=[round(float(v), 3) for v in baseline.bias],
                             noise_n=round(baseline.noise_n, 3), on_n=round(baseline.on_n, 3),
                             off_n=round(baseline.off_n, 3))

    # -- action lifecycle ----------------------------------------------------------------------------------
    def _hold(self, ds: DSAction) -> None:
        """Track a DS at the current pose: compliant, still."""
        self.belief.set_candidates(DSActionSet(ds.position[None], ds.orientation[None], np.array([ds.a_pos]),
                                               np.array([ds.a_rot])))
        self.belief.reset_to(ds)
        self._estimate = ds

    def _joints(self) -> np.ndarray:
        return self.robot.read().q

    def _follow(self, ds: DSAction) -> None:
        """Track ``ds`` (an action's own DS or a via leg's), the belief reset onto it."""
        self.belief.reset_to(ds)
        self._estimate = ds

    def _start(self, action: SemanticAction, state: PlannerState, t: float) -> None:
        ds = self._dictionary.to_ds(action)
        self.belief.set_candidates(self._dictionary.arrays)
        self._follow(self.legs.start(self._joints, ds))
        self.controller.start(t)
        self.watch.reset()
        self.stall.reset()
        self._running = _Running(action, action, ds, t, state)
        if self.person is not None:
            self.person.on_action_started(action, t, self._aim)
        self._prefetch_next()
        self.events.emit("action_started", t, action=action, attractor=ds.position)

    def _aim(self, rule) -> tuple[np.ndarray, np.ndarray | None]:
        """Where a person following ``rule`` wants the hand: the planner's verb on their object if that
        is a valid action ("put it there instead"), else over the object; its orientation too."""
        for verb in (rule.when.verb, Verb.MOVE):
            action = SemanticAction(verb, rule.to)
            if action in self._dictionary:
                ds = self._dictionary.to_ds(action)
                return ds.position.copy(), ds.orientation.copy()
        return self.world.positions[rule.to] + np.array([0.0, 0.0, self.world.geometry.move_height_m]), None

    def _check_completion(self, t: float, state) -> None:
        run, cfg = self._running, self.config
        if self.watch.interaction is not None:
            self.stall.reset()  # a person is guiding the arm: progress counts from when they let go
            return
        if t - run.t_start > cfg.action_timeout_s:
            return self._finish(t, "failed", state, "timeout")
        leg = self.legs.passed(state.ee_position, state.ee_quat)
        if leg is not None:  # a via reached: the next leg starts like an action, ramped in from the speed it has
            self._follow(leg[0])
            self.controller.start(t, leg[1])
            self.stall.reset()
        tracked = self.legs.tracked
        distance_m, angle_rad = pose_error_norms(tracked.position, tracked.orientation, state.ee_position,
                                                 state.ee_quat)
        if (not self.legs.on_via and distance_m < cfg.complete_position_m and angle_rad < cfg.complete_angle_rad
                and math.hypot(*state.ee_twist[:3].tolist()) < cfg.complete_speed_m_s):
            return self._finish(t, "succeeded", state)
        stall = self.stall.update(t, distance_m, angle_rad)
        if stall is not None:
            self.events.emit("action_stalled", t, action=run.executing, distance_m=round(stall.distance_m, 4),
                             angle_rad=round(stall.angle_rad, 4), still_s=round(stall.still_s, 3))
            self._finish(t, "failed", state, "stalled")

    def _finish(self, t: float, outcome: str, state, reason: str | None = None) -> None:
        run = self._running
        held = self.world.robot_holding
        effect = self.world.apply_effect(run.executing, state.ee_position) if outcome == "succeeded" else None
        if effect is not None:
            self._sync_payload()
        if effect == "attached":
            self.events.emit("object_attached", t, object=self.world.robot_holding)
        elif effect == "released":
            self.events.emit("object_released", t, object=held, at=run.executing.item)
        if outcome == "succeeded" and self.person is not None:  # first: a listener of the event sees the
            self.person.on_action_completed(run.executing, t)                # person's view of it
        fields = {} if reason is None else {"reason": reason}
        self.events.emit("action_completed" if outcome == "succeeded" else "action_failed", t,
                         action=run.executing, planned=run.planned, outcome=outcome, **fields)
        self.actions.append({"action": run.executing.text, "t_start": round(run.t_start, 3), "t_end": round(t, 3),
                             "outcome": outcome,
                             "corrected_from": run.corrected_from.text if run.corrected_from else None})
        # let run without a correction: remembered as accepted in the situation it was chosen in
        self.planner.record_outcome(run.state, run.executing, outcome,
                                    accepted=outcome == "succeeded" and run.corrected_from is None)
        self._last = {"action": run.executing, "outcome": outcome, "executed": run.executing,
                      "correction": run.executing if run.corrected_from is not None else None}
        self._running = None
        self._dictionary = ActionDictionary(self.world.scene, reachable=self._reachable)
        self._hold(DSAction(state.ee_position, state.ee_quat))
        self.planning.next_query_s = t

    # -- the person's hand, records --------------------------------------------------------------------------
    def _update_hand(self, t: float) -> None:
        dt = self._hand_every * self.dt
        position, velocity = self.person.step_hand(t, dt, lambda name: self.world.positions[name])
        if self.hand_intent.update(position, velocity, self.world.positions):
            self.events.emit("human_intent", t, approaching=self.hand_intent.approaching)
            self._prefetch_next()  # the next prompt names what the person approaches

    def _record(self, t, state, twist, desired, confidence, gains, force) -> None:
        """twist, desired: 6 floats each, world (measured, commanded); gains: (g_trans, g_rot) effective
        damping; force (3,) N world."""
        self.trace.add((t, math.dist(twist[:3], desired[:3]), math.dist(twist[3:], desired[3:]), confidence.value,
                        confidence.trans, confidence.rot, float(gains[0]), float(gains[1]), 1.0 - self._belief_c,
                        math.hypot(*force.tolist()), *state.ee_position.tolist()), self.object_mass())

    def object_mass(self) -> dict[str, float]:
        """Posterior mass per object of the last belief update while an action runs, else {}."""
        est = self._estimate_last
        if est is None or self._running is None or len(est.mass) != len(self._dictionary):
            return {}
        return self._dictionary.mass_per_object(est.mass)

    def external_force(self) -> np.ndarray:
        """(3,) N world: the force others apply at the end effector, as the arm estimates it (zeros if it cannot)."""
        estimate = self.robot.external_wrench_estimate()
        return np.zeros(3) if estimate is None else estimate[:3]

    def _log_pushes(self) -> None:
        if self.person is not None:
            for name, t, fields in self.person.push_events():
                self.events.emit(name, t, **fields)
