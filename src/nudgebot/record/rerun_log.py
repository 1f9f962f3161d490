"""A session recorded for Rerun (``.rrd``): the arm, the belief, the scalars and the events over sim time.

The sources are what the session already keeps or says: its event log (every event, as a text log at
its time), its trace (confidence, damping, resample rate, force and the end-effector position at the
trace's rate, ``SessionConfig.record_hz``, a decimation of the 1 kHz loop), and a sample of its state
each time the driver's progress callback runs (~20 Hz): the joint angles posed through the arm's own
MuJoCo model, the end-effector pose, the belief's particles and estimate, the objects, the person's force.

Entities (world frame, m): ``world/arm/<body>`` (static geoms under a moving transform), ``world/ee``,
``world/belief/particles``, ``world/belief/estimate``, ``world/objects``, ``world/force``,
``world/ee_path/<n>`` (each session's hand path); ``scalars/*``, ``mass/<object>``; ``events``. Timeline ``sim_time`` (s).

Rerun is an optional extra (``pip install -e ".[rerun]"``); without it :func:`open_recording` raises
NudgebotError with the one line to fix it.
"""

from __future__ import annotations

import importlib
import threading
from pathlib import Path
from typing import Any, Callable

import numpy as np

from nudgebot.errors import NudgebotError
from nudgebot.record.arm_model import ArmModel, Geom

TIMELINE = "sim_time"
SCALARS = {"confidence": "confidence", "gain_trans": "damping_ns_m", "resample_rate": "resample_rate",
           "force_n": "force_n"}          # trace column -> entity under scalars/
_CATEGORY_RGB = {"A": (217, 140, 51), "B": (89, 115, 191), "C": (77, 191, 77)}
_FORCE_M_PER_N = 0.01                    # the force arrow: 1 cm per N, as in the viewer
_WARNINGS = {"planner_error", "reply_rejected", "action_failed", "action_stalled", "viewer_error"}
_NOTICES = {"correction_detected", "correction_started", "push_started", "drag_started"}


def rerun_module():
    """The ``rerun`` package, or NudgebotError saying how to install it."""
    try:
        return importlib.import_module("rerun")
    except ImportError:
        raise NudgebotError("--record needs Rerun, an optional extra: pip install -e \".[rerun]\" "
                            "(or pip install rerun-sdk)") from None


def _rgba(rgba: tuple[float, ...]) -> list[int]:
    return [int(round(255 * min(max(c, 0.0), 1.0))) for c in rgba]


def _xyzw(wxyz) -> list[float]:
    return [float(wxyz[1]), float(wxyz[2]), float(wxyz[3]), float(wxyz[0])]


class Recording:
    """One ``.rrd`` file being written; thread-safe. ``begin_session`` gives a session's EventLog
    listener, ``sample`` logs its state (a progress callback: :class:`Sampler`), ``add_trace`` its trace;
    ``close`` finishes the file."""

    def __init__(self, path: str | Path, arm: ArmModel, application_id: str = "nudgebot") -> None:
        rr = rerun_module()
        self.path = Path(path)
        if self.path.suffix != ".rrd":
            raise NudgebotError(f"--record {str(path)!r}: expected a file name ending in .rrd")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            raise NudgebotError(f"--record {self.path}: cannot create its folder: {error.strerror}") from None
        self._rr = rr
        self._arm = arm
        self._lock = threading.Lock()
        self._stream = rr.RecordingStream(application_id)
        try:
            self._stream.save(str(self.path))
        except Exception as error:  # noqa: BLE001 - rerun raises its own error types for an unwritable file
            raise NudgebotError(f"--record {self.path}: cannot write it: {error}") from None
        self._offset_s = 0.0     # sim time of the current session's 0 (a viewer's sessions follow each other)
        self._last_t = 0.0
        self._sessions = 0
        self._paths = 0          # one hand path per session's trace
        self._log_geometry()

    # -- the arm's shape, once ---------------------------------------------------------------------------
    def _log_geometry(self) -> None:
        rr, stream = self._rr, self._stream
        stream.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        for i, geom in enumerate(self._arm.geoms):
            path = f"world/arm/{self._arm.bodies[geom.body]}/geom{i}"
            stream.log(path, rr.Transform3D(translation=geom.pos, quaternion=rr.Quaternion(xyzw=_xyzw(geom.quat))),
                       static=True)
            shape = self._shape(geom)
            if shape is not None:
                stream.log(path, shape, static=True)

    def _shape(self, geom: Geom) -> Any:
        rr = self._rr
        color = [_rgba(geom.rgba)]
        a, b, c = geom.size
        if geom.type == "box":
            return rr.Boxes3D(half_sizes=[[a, b, c]], colors=color, fill_mode="solid")
        if geom.type == "plane":
            return rr.Boxes3D(half_sizes=[[a, b, 0.0005]], colors=[[235, 230, 222, 255]], fill_mode="solid")
        if geom.type in ("sphere", "ellipsoid"):
            half = [a, a, a] if geom.type == "sphere" else [a, b, c]
            return rr.Ellipsoids3D(half_sizes=[half], colors=color, fill_mode="solid")
        if geom.type == "capsule":   # Rerun's runs from its origin along +z; MuJoCo's is centred
            return rr.Capsules3D(lengths=[2 * b], radii=[a], translations=[[0.0, 0.0, -b]], colors=color)
        if geom.type == "cylinder":
            return rr.Cylinders3D(lengths=[2 * b], radii=[a], centers=[[0.0, 0.0, 0.0]], colors=color,
                                  fill_mode="solid")
        if geom.type == "mesh":
            vertices, faces = self._arm.mesh(geom.mesh)
            return rr.Mesh3D(vertex_positions=vertices, triangle_indices=faces, albedo_factor=color[0])
        return None

    # -- what the session says and does ----------------------------------------------------------------------
    def begin_session(self) -> Callable[[dict], None]:
        """The next session's clock starts where the last one's ended (a viewer's sessions follow each
        other on one timeline); returns its EventLog listener. Samples go to the latest session begun."""
        with self._lock:
            if self._sessions:
                self._offset_s = self._last_t
            self._sessions += 1
            offset = self._offset_s
        return lambda event: self._event(event, offset)

    def _at(self, t: float, offset_s: float) -> None:
        time_s = offset_s + float(t)
        self._last_t = max(self._last_t, time_s)
        self._stream.set_time(TIMELINE, duration=time_s)

    def _event(self, event: dict, offset_s: float) -> None:
        """The event as one text log line at its time."""
        kind = event.get("type", "?")
        fields = " ".join(f"{k}={v}" for k, v in event.items() if k not in ("type", "t", "seq", "session"))
        level = "WARN" if kind in _WARNINGS else "INFO" if kind in _NOTICES else "DEBUG"
        with self._lock:
            self._at(event.get("t", 0.0), offset_s)
            self._stream.log("events", self._rr.TextLog(f"{kind} {fields}".strip(), level=level))

    def sample(self, session) -> None:
        """The session's state now: the arm through its model, the hand, the belief, the objects, the force."""
        rr = self._rr
        state = session.robot.read()
        poses = self._arm.body_poses(state.q)
        particles = session.belief.particle_sample(200)
        force = session.external_force()
        positions = session.world.positions
        names = list(positions)
        categories = [session.scenario.scene[name].category for name in names]
        mass = session.object_mass()
        with self._lock:
            self._at(session.time_s, self._offset_s)
            log = self._stream.log
            for name, pose in zip(self._arm.bodies, poses):
                log(f"world/arm/{name}", rr.Transform3D(translation=pose[:3], quaternion=rr.Quaternion(xyzw=_xyzw(pose[3:]))))
            log("world/ee", rr.Transform3D(translation=state.ee_position, quaternion=rr.Quaternion(xyzw=_xyzw(state.ee_quat))))
            log("world/belief/particles", rr.Points3D(particles, radii=0.004, colors=[[128, 72, 230, 150]]))
            log("world/belief/estimate", rr.Points3D([session.tracked.position], radii=0.012, colors=[[122, 63, 224]]))
            log("world/objects", rr.Points3D([positions[n] for n in names], labels=names, radii=0.03,
                                             colors=[_CATEGORY_RGB.get(c, (128, 128, 128)) for c in categories]))
            log("world/force", rr.Arrows3D(origins=[state.ee_position], vectors=[_FORCE_M_PER_N * np.asarray(force)],
                                           colors=[[224, 36, 94]]))
            for name in names:
                log(f"mass/{rr.escape_entity_path_part(name)}", rr.Scalars(mass.get(name, 0.0)))

    def add_trace(self, trace, offset_s: float = 0.0) -> None:
        """A session's trace (its :class:`~nudgebot.session.trace.Trace`) as columns over sim time, from
        ``offset_s`` (:attr:`offset_s` when it was begun)."""
        if len(trace) == 0:
            return
        rr = self._rr
        with self._lock:
            times = offset_s + trace.column("t")
            index = rr.TimeColumn(TIMELINE, duration=times)
            for column, entity in SCALARS.items():
                self._stream.send_columns(f"scalars/{entity}", indexes=[index],
                                          columns=rr.Scalars.columns(scalars=trace.column(column)))
            ee = np.stack([trace.column("ee_x"), trace.column("ee_y"), trace.column("ee_z")], axis=1)
            for axis, values in zip("xyz", ee.T):
                self._stream.send_columns(f"scalars/ee_{axis}_m", indexes=[index],
                                          columns=rr.Scalars.columns(scalars=values))
            self._stream.log(f"world/ee_path/{self._paths}", rr.LineStrips3D([ee], colors=[[255, 90, 31]], radii=0.002),
                             static=True)
            self._paths += 1
            self._last_t = max(self._last_t, float(times[-1]))

    @property
    def offset_s(self) -> float:
        """Where the latest session begun starts on the recording's timeline (s)."""
        with self._lock:
            return self._offset_s

    def close(self) -> None:
        with self._lock:
            self._stream.flush()
            self._stream.disconnect()


class Sampler:
    """A progress callback that samples into ``recording`` every ``every_s`` of sim time and calls ``then``
    (e.g. the terminal's progress line) every ``then_every_s``."""

    def __init__(self, recording: Recording, then=None, every_s: float = 0.05, then_every_s: float = 0.5) -> None:
        self.recording, self.then = recording, then
        self.every_s, self.then_every_s = every_s, then_every_s
        self._next, self._next_then = 0.0, 0.0

    def __call__(self, session) -> None:
        t = session.time_s
        if t >= self._next:
            self.recording.sample(session)
            self._next = t + self.every_s - 1e-9
        if self.then is not None and t >= self._next_then:
            self.then(session)
            self._next_then = t + self.then_every_s - 1e-9

    def done(self) -> None:
        if self.then is not None:
            self.then.done()
