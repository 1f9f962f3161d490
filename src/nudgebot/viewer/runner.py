"""The viewer's simulation thread: one :class:`~nudgebot.session.session.Session` run in real time.

The sim thread advances the session in small chunks (10 ms of sim time),
paced to the wall clock, applies the mouse drag as a force before each chunk,
and publishes a snapshot ~20 times a second. HTTP threads only read published
data or set the drag target, so a slow LLM call (it runs in the session's own
planner thread) or a slow browser never blocks the sim, and the sim never
blocks a request.

Every event of every session goes into one buffer with a global sequence
number ``seq`` and the ``session`` id it belongs to, so a browser can resume
where it left off. Events the viewer adds itself (a drag, a backend switch)
carry ``"source": "viewer"``.
"""

from __future__ import annotations

import sys
import threading
import time
import traceback
import uuid
from typing import Any, Callable

from nudgebot.errors import NudgebotError
from nudgebot.planner.backends import BACKEND_NAMES
from nudgebot.record.arm_model import ArmModel, iiwa_model
from nudgebot.record.rerun_log import Recording
from nudgebot.scenario import Scenario
from nudgebot.session.events import EventLog
from nudgebot.session.session import Session
from nudgebot.session.snapshot import session_snapshot
from nudgebot.sim.build import build_session
from nudgebot.viewer.drag import DragConfig, DragState, drag_force

# Wall seconds the sim may fall behind before it stops trying to catch up (no burst of fast-forward).
MAX_LAG_S = 0.25


class SimRunner:
    """Owns the live session; ``start`` builds it (errors raise), ``stop`` ends it.

    Args:
        scenario: what to run.
        backend: planner backend name (None = the scenario's).
        memory: correction memory mode (None = the scenario's).
        seed: RNG seed (None = the scenario's).
        chunk_s: sim seconds per step of the loop; the drag force is updated between chunks.
        snapshot_hz: how often the state is published to viewers.
        max_particles: particles per snapshot (subsampled).
        max_events: events kept for viewers that (re)connect.
        build: the session factory (tests may wrap :func:`build_session`).
        recording: a Rerun recording to log every session to (its events, its state as published, its
            trace when it ends), closed by :meth:`stop`.
    """

    def __init__(self, scenario: Scenario, backend: str | None = None, memory: str | None = None,
                 seed: int | None = None, drag: DragConfig = DragConfig(), chunk_s: float = 0.01,
                 snapshot_hz: float = 20.0, max_particles: int = 200, max_events: int = 5000,
                 build: Callable[..., Session] = build_session, recording: Recording | None = None) -> None:
        backend = backend or scenario.planner.backend
        if backend not in BACKEND_NAMES:
            raise NudgebotError(f"unknown planner backend {backend!r}; expected one of: {', '.join(BACKEND_NAMES)}")
        self.scenario = scenario
        self.memory = memory
        self.seed = seed
        self.drag = DragState(drag)
        self.chunk_s = chunk_s
        self.snapshot_every_s = 1.0 / snapshot_hz
        self.max_particles = max_particles
        self.max_events = max_events
        self._build_session = build
        self._backend = backend
        self._session: Session | None = None
        self._session_id = 0                        # the live session's id (events are tagged with it)
        self._built = 0                             # sessions built so far (ids are 1, 2, …)
        self._session_lock = threading.Lock()       # held by the sim thread while it steps the session
        self._published = threading.Condition()     # guards events, state; notified on each publish
        self._events: list[dict] = []
        self._seq = 0
        self._state: dict[str, Any] | None = None
        self._version = 0
        self._switching: str | None = None
        self._error: str | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.instance = uuid.uuid4().hex[:12]       # a page seeing another value talks to a restarted server
        self.recording = recording
        self._recorded: dict[int, float] = {}          # session id -> its start on the recording's timeline
        self._arm: ArmModel | None = None
        self._arm_lock = threading.Lock()

    # -- lifecycle ---------------------------------------------------------------------------------------
    def start(self) -> None:
        """Build the first session (a bad backend raises NudgebotError here) and start the sim thread."""
        self._session, self._session_id = self._new_session(self._backend)
        self._thread = threading.Thread(target=self._loop, name="viewer-sim", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        with self._published:
            self._published.notify_all()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        with self._session_lock:
            session, self._session = self._session, None
        if session is not None:
            session.close()
            self._record_trace(session, self._session_id)
        if self.recording is not None:
            self.recording.close()

    def _record_trace(self, session: Session, session_id: int) -> None:
        if self.recording is not None:
            self.recording.add_trace(session.trace, self._recorded.get(session_id, 0.0))

    @property
    def stopped(self) -> bool:
        return self._stop.is_set()

    # -- what HTTP threads call ------------------------------------------------------------------------------
    def switch_backend(self, name: str) -> None:
        """Rebuild the session with backend ``name`` in the background; the old one runs until it is ready."""
        if name not in BACKEND_NAMES:
            raise NudgebotError(f"unknown planner backend {name!r}; expected one of: {', '.join(BACKEND_NAMES)}")
        with self._published:
            if self._switching is not None:
                raise NudgebotError(f"already switching to the {self._switching} backend; wait for it")
            self._switching = name
        threading.Thread(target=self._switch, args=(name,), name="viewer-switch", daemon=True).start()

    def arm_model(self) -> ArmModel:
        """The shown arm's model (built once): the simulated iiwa."""
        with self._arm_lock:
            if self._arm is None:
                self._arm = self._make_arm_model()
            return self._arm

    def _make_arm_model(self) -> ArmModel:
        return iiwa_model()

    def wait_state(self, after_version: int, timeout_s: float) -> tuple[int, dict[str, Any] | None]:
        """The next published state after ``after_version`` (or the current one on timeout)."""
        with self._published:
            self._published.wait_for(lambda: self._version > after_version or self._stop.is_set(), timeout_s)
            return self._version, self._state

    @property
    def last_seq(self) -> int:
        """The sequence number of the newest event (0 before any)."""
        with self._published:
            return self._seq

    def events_since(self, seq: int, limit: int | None = None) -> list[dict]:
        """Buffered events with a sequence number above ``seq``, oldest first (the last ``limit``)."""
        with self._published:
            if not self._events:
                return []
            start = max(0, seq - self._events[0]["seq"] + 1)
            events = self._events[start:]
        return events[-limit:] if limit is not None else events

    # -- sessions ---------------------------------------------------------------------------------------------
    def _new_session(self, backend: str) -> tuple[Session, int]:
        with self._published:
            self._built += 1
            session_id = self._built
        events = EventLog(None)
        events.listeners.append(lambda event: self._add_event(event, session_id))
        if self.recording is not None:
            events.listeners.append(self.recording.begin_session())
            self._recorded[session_id] = self.recording.offset_s
        session = self._build_session(self.scenario, events, seed=self.seed, backend_name=backend,
                                      memory_mode=self.memory)
        return session, session_id

    def _switch(self, name: str) -> None:
        try:
            session, session_id = self._new_session(name)
        except Exception as error:  # noqa: BLE001 - any failure is shown on the page; the old session runs on
            message = str(error) if isinstance(error, NudgebotError) else f"{type(error).__name__}: {error}"
            with self._published:  # first: a state published after the error's event shows the switch over
                self._switching = None
            self._note("viewer_error", message=f"could not switch to the {name} backend: {message}")
            return
        self.drag.set(None)
        with self._session_lock:
            if self._stop.is_set():   # stopped while the new session was being built
                with self._published:
                    self._switching = None
                session.close()
                return
            old, self._session = self._session, session
            with self._published:
                old_id = self._session_id
                self._session_id, self._backend, self._switching = session_id, name, None
            self._note("backend_switched", t=0.0, backend=name)
        if old is not None:
            old.close()
            self._record_trace(old, old_id)

    def _add_event(self, event: dict, session_id: int) -> None:
        with self._published:
            self._seq += 1
            self._events.append({**event, "seq": self._seq, "session": session_id})
            if len(self._events) > self.max_events:
                del self._events[: len(self._events) - self.max_events]

    def _note(self, type_: str, t: float | None = None, **fields: Any) -> None:
        """An event of the viewer itself (not of the session's log)."""
        if t is None:
            session = self._session
            t = session.time_s if session is not None else 0.0
        with self._published:
            session_id = self._session_id
        self._add_event({"type": type_, "t": round(t, 4), "source": "viewer", **fields}, session_id)

    # -- the sim thread -----------------------------------------------------------------------------------------
    def _loop(self) -> None:
        current, sim0, wall0 = None, 0.0, 0.0
        dragging = False
        next_publish = 0.0
        try:
            while not self._stop.is_set():
                with self._session_lock:
                    session = self._session
                    if session is None:
                        break
                    if session is not current:  # a new session: restart the pacing from here
                        current, sim0, wall0, dragging = session, session.time_s, time.monotonic(), False
                    target = self.drag.target()
                    if (target is not None) != dragging:
                        dragging = target is not None
                        self._note("drag_started" if dragging else "drag_ended")
                    if target is None:
                        session.harness.user_force = None
                    else:
                        state = session.robot.read()
                        session.harness.user_force = drag_force(target, state.ee_position, state.ee_twist[:3],
                                                        self.drag.config)
                    session.run(self.chunk_s)
                    now = time.monotonic()
                    if now >= next_publish:
                        self._publish(session, target)
                        next_publish = now + self.snapshot_every_s
                    ahead = (session.time_s - sim0) - (time.monotonic() - wall0)
                if ahead > 0.0:
                    self._stop.wait(ahead)
                elif ahead < -MAX_LAG_S:  # the machine is slower than real time: run as fast as it can
                    sim0, wall0 = current.time_s, time.monotonic()
        except Exception as error:  # noqa: BLE001 - a crash of the sim is shown on the page, not lost in a thread
            traceback.print_exc(file=sys.stderr)
            self._error = f"the simulation stopped: {type(error).__name__}: {error}"
            self._note("viewer_error", message=self._error)
            with self._published:
                self._version += 1
                if self._state is not None:
                    self._state = {**self._state, "viewer": self._viewer_info()}
                self._published.notify_all()

    def _publish(self, session: Session, target) -> None:
        snapshot = session_snapshot(session, self.max_particles)
        snapshot["bodies"] = self.arm_model().body_poses(session.robot.read().q).round(4).tolist()
        if self.recording is not None:
            self.recording.sample(session)
        force = session.harness.user_force if session.harness is not None else None  # None on a real arm
        snapshot["drag"] = None if target is None else {
            "target": target.round(4).tolist(),
            "force": [round(float(v), 2) for v in force] if force is not None else [0.0, 0.0, 0.0]}
        with self._published:
            self._state = {"snapshot": snapshot, "viewer": self._viewer_info()}
            self._version += 1
            self._published.notify_all()

    def _viewer_info(self) -> dict[str, Any]:
        """Session metadata for the page (call with ``_published`` held)."""
        cfg = self.drag.config
        return {"instance": self.instance, "session": self._session_id, "scenario": self.scenario.name, "backend": self._backend,
                "backends": list(BACKEND_NAMES), "memory": self.memory or self.scenario.planner.memory,
                "switching": self._switching, "error": self._error, "last_seq": self._seq,
                "drag": {"stiffness_n_m": cfg.stiffness_n_m, "damping_ns_m": cfg.damping_ns_m,
                         "max_force_n": cfg.max_force_n}}
