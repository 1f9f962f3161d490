"""The control loop: planner action → DS → compliant control → a push → belief → correction.

:class:`Session` owns the state of one run and paces it: control at the arm's rate (1 kHz), and the other
rates in one table (:data:`RATES`): the belief and the action's supervision, the person's hand, the trace.
The :class:`~nudgebot.session.executor.ActionExecutor` runs the actions (start, legs, completion, stall,
correction, finish; it emits their events), asking the planner through
:class:`~nudgebot.session.planning.PlannerLink` while the robot holds compliant. Only during an
interaction (begun by contact, :class:`~nudgebot.session.correction.CorrectionWatch`) does the arm track
the belief's estimate, and only while the person's hand is on the arm does the belief replenish
(docs/design.md). In simulation a :class:`~nudgebot.session.interfaces.Harness` is the one source of the
external wrench and steps the physics; on a real arm the arm's clock paces the loop.
"""

from __future__ import annotations

import math
import time
from typing import Callable, NamedTuple

import numpy as np

from nudgebot.belief.filter import BeliefFilter
from nudgebot.belief.hand_intent import HandIntent
from nudgebot.belief.warm import warm_up as warm_up_belief
from nudgebot.belief.worker import BeliefWorker
from nudgebot.ds import DSAction
from nudgebot.planner.planner import Planner
from nudgebot.robot.base import Robot
from nudgebot.scenario import Scenario
from nudgebot.session.config import SessionConfig
from nudgebot.session.controller import CompliantController
from nudgebot.session.events import EventLog
from nudgebot.session.executor import ActionExecutor
from nudgebot.session.interfaces import ZERO_WRENCH, Harness
from nudgebot.session.quiet_periods import run_quiet
from nudgebot.session.trace import Trace
from nudgebot.task.actions import SemanticAction
from nudgebot.task.route import RoutePlanner
from nudgebot.task.world import World

__all__ = ["RATES", "Periods", "Session", "SessionConfig"]

# The loop's rates besides the arm's own (one control period per state it sends): each a SessionConfig
# field in Hz, run every round(1 / (rate · dt)) periods.
RATES = {
    "hand": "hand_hz",       # the simulated person's hand and the hand-intent filter
    "belief": "belief_hz",   # the belief update, then the executor's supervision (contact, completion)
    "record": "record_hz",   # one row of the trace
}


class Periods(NamedTuple):
    """Each rate of :data:`RATES` as the control periods between its runs."""

    hand: int
    belief: int
    record: int


class Session:
    """One run of the loop on ``robot`` (connected) in ``world``.

    In simulation ``harness`` gives the loop the external wrench (the simulated person's push, the
    viewer's drag), steps the physics after every command and moves the person's hand; on a real arm it is
    None: the arm's own clock paces the loop (``read_unchecked`` waits for its next state) and the real
    person's force shows in its external-wrench estimate. ``reachable(position (3,), orientation (4,)) ->
    bool``, if given, keeps the actions the arm cannot reach from the planner. ``route``, if given,
    chooses the via poses of each action's route (:class:`~nudgebot.task.route.Legs`); without it every
    action moves straight, as in the paper.
    """

    def __init__(self, scenario: Scenario, planner: Planner, events: EventLog,
                 config: SessionConfig = SessionConfig(), rng: np.random.Generator | None = None, *,
                 robot: Robot, world: World, harness: Harness | None = None,
                 reachable: Callable[[np.ndarray, np.ndarray], bool] | None = None,
                 route: RoutePlanner | None = None) -> None:
        self.scenario = scenario
        self.planner = planner
        self.events = events
        self.config = config
        self.rng = rng if rng is not None else np.random.default_rng(scenario.run.seed)
        self.world = world
        self.robot = robot
        self.harness = harness
        self.dt = robot.timestep_s
        self.controller = CompliantController(config.confidence, config.impedance, config.start_ramp_s, self.dt)
        self.monitor = self.controller.monitor
        self._ramp_at, self._command = self.controller.ramp, self.controller.command  # bound once: 1 kHz
        # its own stream: in a worker the generator lives in another process
        belief_rng = self.rng.spawn(1)[0]
        self.belief = (BeliefWorker if config.belief_worker else BeliefFilter)(config.belief, belief_rng)
        self.trace = Trace(scenario.scene.names)
        self.hand_intent = HandIntent(self.trace.objects, config.hand_particles, config.hand_confidence, self.rng)
        self.executor = ActionExecutor(config, events, planner, robot, world, self.belief, self.controller, harness,
                                       lambda: self.hand_intent.approaching, reachable, route)
        self.actions, self.corrections = self.executor.actions, self.executor.corrections  # the run's records
        # the compiled kernels loaded before the loop runs: a real arm's first period must not wait for them
        start = robot.read()
        self.controller.warm_up(self.executor.tracked, start.ee_position, start.ee_quat, start.ee_twist)
        if not config.belief_worker:
            warm_up_belief(config.belief)
        self._estimate_last = None
        self._steps = 0
        self._periods = Periods(**{name: max(1, round(1.0 / (getattr(config, field) * self.dt)))
                                   for name, field in RATES.items()})
        self.stop_requested = False
        self.wall_time_s = 0.0
        self._belief_c = 1.0  # the confidence the belief was last given: its resample rate is 1 − it
        # the quiet periods between the slower rates as one compiled call (Harness.run_quiet); False: every
        # period through the Python tick, the reference the compiled periods are tested against
        self.compiled_periods = True
        self._sent = False  # the command of period _steps is out, its slower work done, its step not yet

    # -- public ------------------------------------------------------------------------------------------
    human_approaching = property(lambda self: self.hand_intent.approaching,
                                 doc="The object the person's hand is approaching (hand-intent filter), or None.")
    running_action = property(lambda self: None if (r := self.executor.running) is None else r.executing,
                              doc="The action the arm executes now (the correction, once one is detected), or None.")
    planned_action = property(lambda self: None if (r := self.executor.running) is None else r.planned,
                              doc="The planner's choice for the action running now, or None.")
    asking = property(lambda self: None if (m := self.executor.asking) is None or m.ask is None else m.ask.candidates,
                      doc="The candidates the robot asks the person to choose among (session.asking), or None.")
    thinking = property(lambda self: self.executor.planning.thinking, doc="A planner decision is pending.")
    expected_next_state = property(
        lambda self: self.executor.planning.expected_next_state,
        doc="The planner state the running action is expected to end in, if it was prepared for a prefetch.")
    rejected_replies = property(lambda self: self.executor.planning.rejected_replies,
                                doc="Planner replies rejected so far (unparsable or not a valid action).")
    unreachable_actions = property(
        lambda self: tuple(self.executor.dictionary.unreachable),
        doc="The scene's actions the arm cannot reach from rest, so never offered to the planner.")
    pushes = property(lambda self: tuple(self.harness.pushes) if self.harness is not None else (),
                      doc="The simulated person's pushes so far (none on a real arm).")
    watch = property(lambda self: self.executor.watch,
                     doc="The executor's watch for a person (:class:`~nudgebot.session.correction.CorrectionWatch`).")
    legs = property(lambda self: self.executor.legs,
                    doc="The running action's route (:class:`~nudgebot.task.route.Legs`).")

    @property
    def tracked(self) -> DSAction:
        """The DS the arm tracks now: the running action's, the belief's estimate during an
        interaction, or a hold at the pose where the last action ended."""
        return self.executor.tracked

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
                             unreachable=[a.text for a in self.executor.dictionary.unreachable])
        try:
            while self._steps < end_step and not self.stop_requested:
                self._advance(end_step, report_every if progress is not None else 0)
                if self._sent:  # a period's command is out and its slower work done: its step comes first
                    continue
                if progress is not None and self._steps % report_every == 0:
                    progress(self)
                if until_idle and self.idle:
                    break
            if self._sent:
                self._step_sent()
        finally:
            self.wall_time_s += time.perf_counter() - start_wall

    @property
    def idle(self) -> bool:
        """No action running, no question to the person, and the planner has given up (nothing left to do)."""
        return self.executor.running is None and self.asking is None and self.executor.planning.idle

    def attractor(self, action: SemanticAction) -> DSAction | None:
        """The DS of ``action`` in the current scene state, or None if it is not valid now."""
        dictionary = self.executor.dictionary
        return dictionary.to_ds(action) if action in dictionary else None

    def close(self) -> None:
        self.events.emit("session_ended", self.time_s, wall_time_s=round(self.wall_time_s, 3))
        self.executor.planning.close()
        self.belief.close()
        self.robot.disconnect()

    # -- the periods ----------------------------------------------------------------------------------------
    def _advance(self, end_step: int, report_every: int) -> None:
        """One period through :meth:`_tick`, or the quiet periods up to the next slower work as one compiled
        call (nudgebot.session.quiet_periods), the next period's command with them when it can be; then that
        period's slower work, its step left to the next call (``_sent``)."""
        sent, periods = self._sent, self._periods
        step = self._steps + sent  # the first period not begun
        call = None if self.harness is None or not self.compiled_periods else run_quiet(
            step, end_step, report_every, periods, periods.belief, self.dt, self.harness, self.executor,
            self.controller, self.robot, sent, self.config.feedforward)
        if call is None:  # the pending step, else the next period through Python
            (self._step_sent if sent else self._tick)()
            return
        self._steps, self._sent = step + call.steps, call.slower is not None
        if self._sent:
            self._slower(self._steps, self._steps * self.dt, *call.slower)
        elif call.tick:  # a push ends in the next period: Python's
            self._tick()

    def _step_sent(self) -> None:
        self.harness.step()
        self._steps += 1
        self._sent = False

    # -- the 1 kHz tick ------------------------------------------------------------------------------------
    def _tick(self) -> None:
        """One control period through Python (the compiled control kernel: nudgebot.session.controller); the
        belief, the hand, the executor's supervision and the trace at their rates (:meth:`_slower`)."""
        step, robot, executor, harness = self._steps, self.robot, self.executor, self.harness
        t = step * self.dt
        if executor.running is None:
            executor.plan(t)
        # the robot's buffers (a real arm waits here for its next state): read before the physics step
        state = robot.read_unchecked()
        ramp = self._ramp_at(t)
        command, desired, confidence, g_trans, g_rot = self._command(  # co-carry's compliance, else 1
            executor.tracked, state.ee_position, state.ee_quat, state.ee_twist, ramp, executor.watch.touching,
            executor.carry.gain)
        wrench = ZERO_WRENCH if harness is None else harness.wrench(t, self.dt, state, desired)
        # the command goes out first: a real arm's cycle ends there. The belief update and the checks act on
        # this tick's state and take effect from the next command on
        robot.send_wrench_unchecked(command)
        self._slower(step, t, state, ramp, desired, confidence, g_trans, g_rot, wrench)
        if harness is not None:
            harness.step()
        self._steps += 1

    def _slower(self, step: int, t: float, state, ramp: float, desired, confidence, g_trans: float, g_rot: float,
                wrench: np.ndarray, inertia: np.ndarray | None = None) -> None:
        """Period ``step``'s work at the slower rates (:data:`RATES`), its command sent: ``state`` the robot's,
        ``ramp`` the start ramp, the controller's desired twist (6,), confidence and gains, ``wrench`` (6,) what
        others applied (the harness's); ``inertia``: Λ (6, 6) at this state if already computed."""
        harness, executor, (hand_every, belief_every, record_every) = self.harness, self.executor, self._periods
        if harness is not None and step % hand_every == 0:
            self._update_hand(t)
        if step % belief_every == 0:
            self._update_belief(state, ramp, inertia)
            for name, t_push, fields in (harness.push_events() if harness is not None else ()):
                self.events.emit(name, t_push, **fields)  # a push began before the watch can see it: first
            executor.supervise(t, belief_every * self.dt, confidence.value, self.monitor.mean_error[0], state)
        if step % record_every == 0:
            force = wrench[:3] if harness is not None else self.external_force()
            self._record(t, state, state.ee_twist, desired, confidence, (g_trans, g_rot), force)

    def _update_belief(self, state, ramp: float, inertia: np.ndarray | None = None) -> None:
        """Only while the person's hand is on the arm does the belief replenish (r = 1 − c) with its noise
        raised; only during an interaction does the arm track its estimate, else the executing action's own
        DS (docs/design.md: the arm's own lag is not a person)."""
        watch = self.executor.watch
        person, guiding = watch.person_present, watch.person_guiding
        c = self._belief_c = self.monitor.confidence.value if guiding else 1.0
        # a worker answers with the previous update's estimate (None right after a reset). A robot's state is
        # valid by construction (the simulator raises once MuJoCo diverges; a driver reports unit
        # quaternions), and c and the ramp are in [0, 1]: no second check at 100 Hz. Once the person has let
        # go the arm moves on the estimate itself: its motion is no evidence, and an arm slowed by friction
        # would pull the belief toward a nearer attractor, so the estimate is held
        estimate = (None if person and not guiding else
                    self.belief.update_validated(state.ee_position, state.ee_quat, state.ee_twist, c, ramp))
        if estimate is not None:
            self._estimate_last = estimate
            if person:
                self.executor.tracked = estimate.action
        if self.config.feedforward:  # Λ(q) held over a belief period: it changes slowly with q
            self.controller.inertia = self.robot.task_inertia() if inertia is None else inertia

    # -- the person's hand, records --------------------------------------------------------------------------
    def _update_hand(self, t: float) -> None:
        hand = self.harness.hand(t, self._periods.hand * self.dt, lambda name: self.world.positions[name])
        if hand is not None and self.hand_intent.update(*hand, self.world.positions):
            self.events.emit("human_intent", t, approaching=self.hand_intent.approaching)
            self.executor.prefetch_next()  # the next prompt names what the person approaches

    def _record(self, t, state, twist, desired, confidence, gains, force) -> None:
        """twist, desired: (6,) each, world (measured, commanded); gains: (g_trans, g_rot) effective
        damping; force (3,) N world."""
        self.trace.add((t, math.dist(twist[:3], desired[:3]), math.dist(twist[3:], desired[3:]), confidence.value,
                        confidence.trans, confidence.rot, float(gains[0]), float(gains[1]), 1.0 - self._belief_c,
                        math.hypot(*force.tolist()), *state.ee_position.tolist()), self.object_mass())

    def object_mass(self) -> dict[str, float]:
        """Posterior mass per object of the last belief update while an action runs, else {}."""
        est, dictionary = self._estimate_last, self.executor.dictionary
        if est is None or self.executor.running is None or len(est.mass) != len(dictionary):
            return {}
        return dictionary.mass_per_object(est.mass)

    def external_force(self) -> np.ndarray:
        """(3,) N world: the force others apply at the end effector, as the arm estimates it (zeros if it cannot)."""
        estimate = self.robot.external_wrench_estimate()
        return np.zeros(3) if estimate is None else estimate[:3]
