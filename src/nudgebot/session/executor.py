"""The action executor: one action at a time, through start, its legs, completion, a stall, a correction
and its finish, each step an event.

The planner's choice starts an action: the belief's candidates become the scene's actions, the particles
reset onto the action's first leg (:class:`~nudgebot.task.route.Legs`) and the arm tracks it. At the
belief's rate the executor watches for a person (:class:`~nudgebot.session.correction.CorrectionWatch`):
a bump returns to the action, an interaction that is over maps the belief's estimate to the nearest valid
action, and one that differs is a correction (recorded, executed, told to the planner). The action ends
at its attractor (the world's effect applied: pick attaches, place releases), on timeout, or when it
stalls; then the arm holds where it is and the planner is asked again. With asking on
(``SessionConfig.ask``), a decision whose prediction set holds several actions is first a question to
the person: the arm holds, and a nudge or the wait decides which starts (:mod:`nudgebot.session.asking`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from nudgebot.ds import DSAction, DSActionSet
from nudgebot.geometry import pose_error_norms
from nudgebot.planner.planner import Planner
from nudgebot.planner.prompts import PlannerState
from nudgebot.robot.base import Robot
from nudgebot.session.asking import AskingMode
from nudgebot.session.carry_mode import CarryMode
from nudgebot.session.config import SessionConfig
from nudgebot.session.controller import CompliantController
from nudgebot.session.correction import CorrectionWatch, Outcome, correction_record
from nudgebot.session.events import EventLog
from nudgebot.session.interfaces import Harness
from nudgebot.session.planning import PlannerLink
from nudgebot.session.stall import StallConfig, StallWatch
from nudgebot.task.actions import ActionDictionary, SemanticAction, Verb
from nudgebot.task.route import Legs, RoutePlanner
from nudgebot.task.state import planner_state
from nudgebot.task.world import World

__all__ = ["ActionExecutor", "RunningAction"]


@dataclass
class RunningAction:
    """The action being executed."""

    planned: SemanticAction               # what the planner chose
    executing: SemanticAction             # what the robot does (the correction, once detected)
    ds: DSAction
    t_start: float
    state: PlannerState                   # the planner state it was chosen in
    corrected_from: SemanticAction | None = None


class ActionExecutor:
    """Runs the planner's actions on ``robot`` in ``world``; ``tracked`` is the DS the control loop follows.

    ``belief`` is the session's filter (its candidates and resets follow the action), ``controller`` the
    1 kHz law (its soft start and confidence monitor), ``harness`` the simulated world around the arm (its
    person hears of each action; None on a real arm), ``approaching()`` the object the person's hand nears
    (or None). ``reachable`` and ``route`` as for the session.
    """

    def __init__(self, config: SessionConfig, events: EventLog, planner: Planner, robot: Robot, world: World,
                 belief, controller: CompliantController, harness: Harness | None,
                 approaching: Callable[[], str | None],
                 reachable: Callable[[np.ndarray, np.ndarray], bool] | None, route: RoutePlanner | None) -> None:
        self.config, self.events, self.planner, self.robot, self.world = config, events, planner, robot, world
        self.belief, self.controller, self.monitor, self.harness = belief, controller, controller.monitor, harness
        self.approaching = approaching
        self.actions: list[dict] = []
        self.corrections: list[dict] = []
        self._reachable = reachable  # actions the arm cannot reach: not offered
        self.dictionary = ActionDictionary(world.scene, reachable=reachable)
        self.running: RunningAction | None = None
        self.turned_down: set[SemanticAction] = set()  # corrections' actions that failed in this step: not again
        self.legs = Legs(route)  # the running action's route: via legs, then its own DS
        self.watch = CorrectionWatch(config.correction, config.contact)
        self.stall = StallWatch(StallConfig(tolerance_m=config.complete_position_m,
                                            tolerance_rad=config.complete_angle_rad))
        # the first action waits for the force estimate's tare (nudgebot.session.contact)
        self.planning = PlannerLink(planner, events, max(config.first_query_s, config.contact.tare_s),
                                    config.replan_after_hold_s, config.pace_planner)
        self._last: dict = {"action": None, "outcome": None, "correction": None, "executed": None}
        self.asking = None if config.ask is None else AskingMode(  # asking by waiting (session.asking)
            config.ask, events, lambda: self.dictionary, robot, belief, self.watch, self.monitor, self.hold, self._answer)
        self.carry = CarryMode(config.co_carry, robot, world, events, self.watch.baseline)  # heavy items
        if world.scene.co_carried is not None:  # a run that starts in co-carry: the person's share from the start
            self.carry.enter(world.scene.co_carried, 0.0)
        self.carry.sync_payload()
        start = robot.read()
        self.tracked = DSAction(start.ee_position, start.ee_quat)
        self.hold(self.tracked)

    # -- planning ------------------------------------------------------------------------------------------
    def planner_state(self) -> PlannerState:
        state, cfg = self.robot.read(), self.config
        return planner_state(self.world.scene, self._last, self.approaching(), self.dictionary,
                             state.ee_position, state.ee_quat, cfg.complete_position_m, cfg.complete_angle_rad)

    def prefetch_next(self) -> None:
        """While an action runs, let the planner prepare the decision it is expected to need next."""
        run, cfg = self.running, self.config
        if cfg.prefetch_planner and run is not None:
            self.planning.prefetch(self.world.scene, run.executing, run.corrected_from is not None, run.ds,
                                   self.approaching(), cfg.complete_position_m, cfg.complete_angle_rad, self._reachable)

    def plan(self, t: float) -> None:
        """Between actions: start the planner's choice once it has one, or ask which of several it means
        when asking is on and the prediction set holds more than one (session.asking)."""
        if self.asking is not None and self.asking.ask is not None:
            return
        chosen = self.planning.poll(t, self.planner_state, lambda: self.world.scene)
        if chosen is None:
            return
        if self.asking is not None and self.asking.begin(chosen[0], self.planning.last_decision, chosen[1], t):
            if self.harness is not None:
                # the person sees the top option offered first: a simulated one answers as to its start
                self.harness.action_started(chosen[0], t, self._aim)
            return
        self._start(*chosen, t)

    def _answer(self, chosen: SemanticAction, ask, t: float) -> None:
        """Start the question's chosen candidate; one other than the top is the person's correction of it."""
        self._start(chosen, ask.state, t)
        if chosen != ask.top:
            self.planner.record_correction(ask.state, ask.top, chosen)
            self.running.corrected_from = ask.top
            self.prefetch_next()  # the next prompt reports the correction

    # -- at the belief's rate --------------------------------------------------------------------------------
    def supervise(self, t: float, dt: float, c: float, tracking_error: float, state) -> None:
        """Every ``dt`` s: the force estimate's tare and drift between actions; while an action runs, the
        watch for a person (confidence ``c``, the windowed tracking error in m/s), then its completion; in
        co-carry first the payload's handover and the watch for the person letting go."""
        if self.carry.active and self.carry.let_go(t) and self.running is not None:
            self._finish(t, "failed", state, "the person let go")
        if self.asking is not None and self.asking.ask is not None:
            # the force estimate's drift is not followed while a nudge may come
            outcome, inter, _ = self._watch_step(t, dt, c, tracking_error, state, None)
            return self.asking.step(t, c, outcome, inter, self.tracked)
        if self.running is None or not self.watch.baseline.tared:
            self._between_actions(t, dt)
        if self.running is not None:
            self._watch_correction(t, dt, c, tracking_error, state)
            self.world.follow_hand(state.ee_position)
            self._check_completion(t, state)

    def _watch_step(self, t: float, dt: float, c: float, tracking_error: float, state, run) -> tuple:
        """One step of the watch with the arm's state: contact (in co-carry, a lead along ``run``'s plan is
        none), where the hand is and whether it has come to rest at the tracked attractor, position and
        orientation (a twist, tilt for untilt, moves no position). Returns (outcome, interaction, estimate)."""
        estimate = self.robot.external_wrench_estimate()
        contact = self.watch.in_contact(estimate, tracking_error)
        if (contact and run is not None and self.carry.active and estimate is not None
                and self.watch.interaction is None):
            contact = not self.carry.leads_along(t, estimate, state.ee_position, run)  # where the plan goes
        cfg, target, target_q = self.config, self.tracked.position, self.tracked.orientation
        distance_m, angle_rad = pose_error_norms(target, target_q, state.ee_position, state.ee_quat)
        settled = (distance_m < cfg.complete_position_m and angle_rad < cfg.complete_angle_rad
                   and math.hypot(*state.ee_twist[:3].tolist()) < cfg.complete_speed_m_s)
        outcome, inter = self.watch.update(t, dt, c, contact, state.ee_position, target, settled, state.ee_quat,
                                           target_q)
        return outcome, inter, estimate

    def _watch_correction(self, t: float, dt: float, c: float, tracking_error: float, state) -> None:
        """Step the watch with the arm's state (where the hand is, whether it has come to rest at the
        estimate's attractor), and act on its verdict."""
        run = self.running
        outcome, inter, estimate = self._watch_step(t, dt, c, tracking_error, state, run)
        if outcome is Outcome.STARTED:
            self.events.emit("correction_started", t, action=run.executing, confidence=round(c, 3),
                             contact=True, force_n=round(self.watch.force_n, 2),
                             moment_nm=round(self.watch.moment_nm, 2))
            return
        if outcome is Outcome.NONE:
            return
        if outcome is Outcome.IDLE:
            # nothing moved: no person steers the arm. The steady force goes into the bias and the action
            # goes on (docs/design.md "Contact means a person")
            self.watch.baseline.absorb(estimate)
            self.events.emit("correction_dismissed", t, action=run.executing, pushed_s=round(inter.pushed_s, 3),
                             reason=("contact without end" if inter.pushed_s >= self.config.correction.max_push_s
                                     else "nothing moved"), force_n=round(self.watch.force_n, 2),
                             moment_nm=round(self.watch.moment_nm, 2))
            self.follow(self.legs.start(self._joints, run.ds))  # on to its attractor, by a route from here
            self.monitor.reset(1.0, settle=True)
            return
        target = run.executing if outcome is Outcome.BUMP else self.dictionary.correction_target(
            self.tracked.position, self.tracked.orientation, run.executing, exclude=self.turned_down)
        if target == run.executing:
            # the reason says which rule dismissed it: contact shorter than min_push_s, or an estimate that
            # maps back to the running action
            self.events.emit("correction_dismissed", t, action=run.executing, pushed_s=round(inter.pushed_s, 3),
                             reason="bump" if outcome is Outcome.BUMP else "ended at the running action",
                             peak_force_n=round(inter.peak_force_n, 2), peak_moment_nm=round(inter.peak_moment_nm, 2))
            # a bump, or a push that ended where the action was going: its own attractor, which completion checks
            self.follow(self.legs.start(self._joints, run.ds))
            if outcome is Outcome.BUMP:
                # nothing meant: the action goes on confident until the arm tracks it again; left to climb
                # back from near 0 at the ascent rate, the gains stayed low, the arm drifted where the bump
                # sent it and the stall watch failed the action (docs/sweep.md)
                self.monitor.reset(1.0, settle=True)
            return
        pushes = self.harness.pushes if self.harness is not None else ()
        correction = correction_record(t, inter, pushes[-1] if pushes else None, run.executing.text, target.text)
        self.corrections.append(correction)
        self.events.emit("correction_detected", t, **correction)
        self.planner.record_correction(run.state, run.executing, target)
        run.corrected_from, run.executing = run.planned, target
        run.ds = self.dictionary.to_ds(target)
        # the arm converges to the corrected action's own attractor, by a route from where it is
        self.follow(self.legs.start(self._joints, run.ds))
        # the corrected action starts like a planner action: confident (c is already ≥ correction_high,
        # so gains barely change), with no soft start since the robot is already moving
        self.monitor.reset(1.0)
        self.prefetch_next()  # the next prompt now reports the correction

    def _between_actions(self, t: float, dt: float) -> None:
        """The force estimate's tare at the start, then its slow drift while the arm holds."""
        baseline = self.watch.baseline
        was_tared = baseline.tared
        self.watch.between_actions(t, dt, self.robot.external_wrench_estimate())
        if baseline.tared and not was_tared:
            self.events.emit("contact_tared", t, bias_n=[round(float(v), 3) for v in baseline.bias],
                             noise_n=round(baseline.noise_n, 3), on_n=round(baseline.on_n, 3),
                             off_n=round(baseline.off_n, 3),
                             bias_nm=[round(float(v), 3) for v in baseline.bias_moment],
                             noise_nm=round(baseline.noise_nm, 3), on_nm=round(baseline.on_nm, 3),
                             off_nm=round(baseline.off_nm, 3))

    # -- the lifecycle ---------------------------------------------------------------------------------------
    def hold(self, ds: DSAction) -> None:
        """Track a DS at the current pose: compliant, still."""
        self.belief.set_candidates(DSActionSet(ds.position[None], ds.orientation[None], np.array([ds.a_pos]),
                                               np.array([ds.a_rot])))
        self.belief.reset_to(ds)
        self.tracked = ds

    def _joints(self) -> np.ndarray:
        return self.robot.read().q

    def follow(self, ds: DSAction) -> None:
        """Track ``ds`` (an action's own DS or a via leg's), the belief reset onto it."""
        self.belief.reset_to(ds)
        self.tracked = ds

    def _start(self, action: SemanticAction, state: PlannerState, t: float) -> None:
        ds = self.dictionary.to_ds(action)
        self.belief.set_candidates(self.dictionary.arrays)
        self.follow(self.legs.start(self._joints, ds))
        self.controller.start(t)
        self.watch.reset()
        self.stall.reset()
        self.running = RunningAction(action, action, ds, t, state)
        self.carry.action_started()
        if self.harness is not None:
            self.harness.action_started(action, t, self._aim)
        self.prefetch_next()
        self.events.emit("action_started", t, action=action, attractor=ds.position)

    def _aim(self, rule) -> tuple[np.ndarray, np.ndarray | None]:
        """Where a person following ``rule`` wants the hand: the planner's verb on their object if that
        is a valid action ("put it there instead"), else over the object; its orientation too."""
        for verb in (rule.when.verb, Verb.MOVE):
            action = SemanticAction(verb, rule.to)
            if action in self.dictionary:
                ds = self.dictionary.to_ds(action)
                return ds.position.copy(), ds.orientation.copy()
        return self.world.positions[rule.to] + np.array([0.0, 0.0, self.world.geometry.move_height_m]), None

    def _check_completion(self, t: float, state) -> None:
        run, cfg = self.running, self.config
        if self.watch.interaction is not None:
            self.stall.reset()  # a person is guiding the arm: progress counts from when they let go
            return
        if t - run.t_start > cfg.action_timeout_s:
            return self._finish(t, "failed", state, "timeout")
        leg = self.legs.passed(state.ee_position, state.ee_quat)
        if leg is not None:  # a via reached: the next leg starts like an action, ramped in from the speed it has
            self.follow(leg[0])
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
        run = self.running
        held = self.world.robot_holding
        effect = self.world.apply_effect(run.executing, state.ee_position) if outcome == "succeeded" else None
        if effect == "co-carry":
            self.carry.started(held, t)
        elif effect == "released" and self.carry.active:
            self.carry.end(t, "placed")
        if effect is not None:
            self.carry.sync_payload(t)
        if effect == "attached":
            self.events.emit("object_attached", t, object=self.world.robot_holding)
        elif effect == "released":
            self.events.emit("object_released", t, object=held, at=run.executing.item)
        if outcome == "succeeded" and self.harness is not None:  # first: a listener of the event sees the
            self.harness.action_completed(run.executing, t)                  # person's view of it
        fields = {} if reason is None else {"reason": reason}
        self.events.emit("action_completed" if outcome == "succeeded" else "action_failed", t,
                         action=run.executing, planned=run.planned, outcome=outcome, **fields)
        self.actions.append({"action": run.executing.text, "t_start": round(run.t_start, 3), "t_end": round(t, 3),
                             "outcome": outcome,
                             "corrected_from": run.corrected_from.text if run.corrected_from else None})
        # let run without a correction: remembered as accepted in the situation it was chosen in
        self.planner.record_outcome(run.state, run.executing, outcome,
                                    accepted=outcome == "succeeded" and run.corrected_from is None)
        if outcome == "succeeded":
            self.turned_down.clear()
        elif run.corrected_from is not None:  # a correction's action that failed: the person pushed on elsewhere
            self.turned_down.add(run.executing)
        self._last = {"action": run.executing, "outcome": outcome, "executed": run.executing,
                      "correction": run.executing if run.corrected_from is not None else None}
        self.running = None
        self.dictionary = ActionDictionary(self.world.scene, reachable=self._reachable)
        self.hold(DSAction(state.ee_position, state.ee_quat))
        self.planning.next_query_s = t
