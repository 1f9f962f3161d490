"""The viewer attached to a real arm: the session runs on the arm's clock in a control thread of its
own (:func:`nudgebot.real.run.run_on_arm`), and a second thread publishes snapshots to the page.

Unlike the simulation there is nothing to pace and no drag: the person pushes the arm itself, so the
page's drag endpoints are refused, and so is a backend switch (it would need a new session on an arm
under torque control). Python's thread switch interval is shortened while the arm runs, so the
publisher (or a planner thread) never holds the interpreter for a whole control period.
"""

from __future__ import annotations

import sys
import threading
from typing import Sequence

from nudgebot.errors import NudgebotError
from nudgebot.real.build import build_real_session, check_objects_reachable
from nudgebot.real.run import run_on_arm
from nudgebot.record.arm_model import ArmModel, arm_model_for
from nudgebot.robot.base import Robot
from nudgebot.scenario import Scenario
from nudgebot.session.build import scenario_planner
from nudgebot.viewer.drag import DragState
from nudgebot.viewer.runner import SimRunner

SWITCH_INTERVAL_S = 2e-4  # s: well under the arm's 1 ms period
FOREVER_S = 1e9  # s: until stopped


class _NoDrag(DragState):
    """The page's mouse cannot push a real arm."""

    def set(self, target: Sequence[float] | None) -> None:
        if target is not None:
            raise NudgebotError("this view shows a real arm: push the arm itself, not the mouse")

    def target(self) -> None:
        return None


class ArmRunner(SimRunner):
    """Owns the live session on ``robot`` (not yet connected); ``start`` connects and runs it, ``stop``
    ends torque control and closes it."""

    def __init__(self, scenario: Scenario, robot: Robot, reachable=None, why_unreachable=None, arm_name: str = "arm",
                 backend: str | None = None, memory: str | None = None, seed: int | None = None,
                 snapshot_hz: float = 20.0, max_particles: int = 200) -> None:
        if why_unreachable is not None:
            check_objects_reachable(scenario, why_unreachable, arm_name)
        super().__init__(scenario, backend=backend, memory=memory, seed=seed, snapshot_hz=snapshot_hz,
                         max_particles=max_particles, build=self._build_on_arm)
        self.drag = _NoDrag(self.drag.config)
        self.robot = robot
        self._reachable = reachable
        self._publisher: threading.Thread | None = None
        self._switch_interval = sys.getswitchinterval()
        self.ended_because = ""

    def _build_on_arm(self, scenario, events, seed=None, backend_name=None, memory_mode=None):
        # before the arm waits on us; an embedded model in a process of its own, off the control loop's
        planner = scenario_planner(scenario, backend_name, memory_mode, model_in_child=True)
        return build_real_session(scenario, self.robot, events, planner, reachable=self._reachable, seed=seed)

    def start(self) -> None:
        self.arm_model()      # the FR3's meshes compiled now, not in the publisher's first state
        self.robot.connect()  # a refused connection: NudgebotError here, before anything runs
        try:
            super().start()  # builds the session and starts the control thread (_loop)
        except BaseException:
            self.robot.disconnect()
            raise
        self._publisher = threading.Thread(target=self._publish_loop, name="viewer-publish", daemon=True)
        self._publisher.start()

    def stop(self) -> None:
        session = self._session
        if session is not None:
            session.stop_requested = True  # the control thread leaves after a complete cycle
        super().stop()  # joins the control thread, closes the session (torque control ends, motion finished)
        if self._publisher is not None:
            self._publisher.join(timeout=5.0)

    def _make_arm_model(self) -> ArmModel:
        return arm_model_for(self.robot)

    def switch_backend(self, name: str) -> None:
        raise NudgebotError("the planner of a session on a real arm is fixed: restart nudgebot view with --backend")

    def _loop(self) -> None:
        """The control thread: the whole session on the arm's clock, until stopped."""
        session = self._session
        sys.setswitchinterval(SWITCH_INTERVAL_S)
        try:
            self.ended_because, error = run_on_arm(session, duration_s=FOREVER_S, until_idle=False)
        finally:
            sys.setswitchinterval(self._switch_interval)
        if error is not None:
            self._error = f"the arm stopped: {error}"
            self._note("viewer_error", message=self._error)
        self._stop.set()

    def _publish_loop(self) -> None:
        while not self._stop.wait(self.snapshot_every_s):
            session = self._session
            if session is not None:
                self._publish(session, None)
        with self._published:
            self._version += 1
            if self._state is not None:
                self._state = {**self._state, "viewer": self._viewer_info()}
            self._published.notify_all()
