"""The belief filter in a child process, one belief period behind the control loop.

The paper splits the loop the same way: the controller runs on the robot's side at
its own rate and receives the DS estimate from the belief whenever it is ready. Here
:meth:`BeliefWorker.update` hands the observation to a child process that owns a
:class:`~nudgebot.belief.filter.BeliefFilter` and returns the estimate of the *previous*
update, which the child computed while the control loop went on (on a second
core). The control loop then spends a message's round trip per belief period on the
filter instead of the whole update (docs/performance.md); the estimate it tracks is
one belief period (10 ms at 100 Hz) older than with an in-process filter.

Everything stays deterministic: the child processes messages in order and the main
process waits for each result it needs, so a run gives the same numbers however the
two processes are scheduled, and the filter's numbers equal an in-process filter's
with the same generator, one update later (a test checks this bit for bit).

Observations are validated here, before they leave the process; the child's filter
state changes only through valid messages. ``set_candidates`` and ``reset_to`` wait
for the child's answer (they happen once per action), and discard the update then
in flight: it was computed for the old action.
"""

from __future__ import annotations

import gc
import os
import pickle
import select
import struct
import subprocess
import sys
import time
import weakref

import numpy as np

from nudgebot.belief.estimate import BeliefEstimate
from nudgebot.belief.filter import BeliefConfig, BeliefFilter, validate_observation
from nudgebot.belief.warm import warm_up
from nudgebot.ds import DSAction, DSActionSet
from nudgebot.errors import NudgebotError

# Messages start with a tag byte: parent -> child an update (then the sample flag, 6 pad bytes and
# 15 float64) or a pickled command (pickle's own first byte, 0x80); child -> parent an estimate or a
# failed update (then 7 pad bytes, so the float64 that follow are aligned) or a pickled answer.
_UPDATE = b"U"
_ESTIMATE = b"R" + bytes(7)
_FAILED = b"E" + bytes(7)
_REQUEST = struct.Struct("<cB6x15d")  # tag, want particles, pad; p (3), q (4), twist (6), c, velocity scale
_LENGTH = struct.Struct("<I")  # the length prefix of every message
_HEAD = struct.Struct("<17d")  # an estimate's head: p (3), q (4), gains (6), ess, rate, replenished, K
_SPIN_S = 0.0002  # the child polls this long after each answer before it sleeps (docs/performance.md)
_START_TIMEOUT_S = 60.0
_ANSWER_TIMEOUT_S = 30.0
_SAMPLE_PARTICLES = 200  # particle positions sent back for viewers, at most


def _pack_estimate(estimate: BeliefEstimate, sample: np.ndarray | None) -> bytes:
    """[action: p (3), q (4), gains (6); ess; rate; replenished; K; mass (K); M; sample (M, 3)] float64."""
    action, mass = estimate.action, estimate.mass
    sample = np.empty((0, 3)) if sample is None else sample
    head = np.concatenate((action.position, action.orientation, action.gains,
                           (estimate.ess, estimate.resample_rate, estimate.replenished, len(mass))))
    return b"".join((_ESTIMATE, head.tobytes(), mass.tobytes(), np.float64(len(sample)).tobytes(),
                     sample.tobytes()))


def _unpack_estimate(data: bytes) -> tuple[BeliefEstimate, np.ndarray | None]:
    values = np.frombuffer(data, dtype=np.float64, offset=len(_ESTIMATE))  # read-only: frozen views below
    head = _HEAD.unpack_from(data, len(_ESTIMATE))  # the same as floats: the counts
    k = int(head[16])
    m = int(values[17 + k])
    action = DSAction._trusted(values[0:3], values[3:7], values[7:13], values[0:13])
    estimate = BeliefEstimate.computed(action, head[13], head[14], int(head[15]), values[17:17 + k])
    sample = values[18 + k:18 + k + 3 * m].reshape(m, 3) if m else None
    return estimate, sample


def _serve(conn) -> None:
    """The child: a BeliefFilter driven by the main process's messages until it says stop or goes away."""
    try:
        _answer_messages(conn)
    except (EOFError, OSError):  # the main process closed its end (after stop, or by exiting): done
        return


def _answer_messages(conn) -> None:
    # the filter makes no reference cycles; a collector pass (milliseconds) would stall an answer
    gc.disable()
    config, rng = pickle.loads(conn.recv_bytes())
    belief = BeliefFilter(config, rng)
    warm_up(config)  # the compiled update loaded now, not during the first answer a loop waits for
    while True:
        # busy while updates come in fast (a session running faster than real time), asleep when
        # they stop (a session paced to the wall clock, paused, or done)
        conn.wait_readable(_SPIN_S)
        data = conn.recv_bytes()
        if data[:1] == _UPDATE:
            _, want_sample, *values = _REQUEST.unpack(data)
            orientation = np.array(values[3:7]) if config.observe_rotation else None
            twist = np.array(values[7:13] if config.observe_rotation else values[7:10])
            try:  # valid when sent: checked in the main process, or the session's own simulator state
                estimate = belief.update_validated(np.array(values[0:3]), orientation, twist, values[13], values[14])
            except NudgebotError as exc:
                conn.send_bytes(_FAILED + str(exc).encode())
                continue
            sample = belief.particle_sample(_SAMPLE_PARTICLES) if want_sample else None
            conn.send_bytes(_pack_estimate(estimate, sample))
            continue
        command, argument = pickle.loads(data)
        try:
            if command == "candidates":
                belief.set_candidates(argument)
                answer = None
            elif command == "reset":
                belief.reset_to(argument)
                answer = belief.particle_sample(_SAMPLE_PARTICLES)
            elif command == "cpu":
                answer = time.process_time()
            elif command == "stop":
                conn.send_bytes(pickle.dumps(("ok", None)))
                return
            else:
                raise NudgebotError(f"belief worker: unknown command {command!r}")
            conn.send_bytes(pickle.dumps(("ok", answer)))
        except NudgebotError as exc:
            conn.send_bytes(pickle.dumps(("error", str(exc))))


def _shut_down(conn, process: subprocess.Popen) -> None:
    """Stop the child (politely, then not): the finaliser of a worker and its close()."""
    try:
        conn.send_bytes(pickle.dumps(("stop", None)))
        conn.recv_bytes(2.0)
    except (EOFError, OSError, TimeoutError):
        pass
    conn.close()
    try:
        process.wait(2.0)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait(2.0)


class _Channel:
    """Length-prefixed messages over two pipe descriptors: the parent holds the child's stdout (read)
    and stdin (write), the child its own stdin and stdout. Raw reads and writes: cheaper per message
    than multiprocessing's Connection (docs/performance.md), which the control loop pays every belief period."""

    def __init__(self, read_fd: int, write_fd: int) -> None:
        self._read_fd, self._write_fd = read_fd, write_fd
        os.set_blocking(read_fd, False)  # read what is there; select() only when nothing is
        self._buffer = b""
        self.waited_s = 0.0  # wall seconds spent blocked in recv_bytes for a message not yet there

    def send_bytes(self, data: bytes) -> None:
        message = memoryview(_LENGTH.pack(len(data)) + data)
        while message:  # a blocking pipe write completes in one call; loop in case a signal cut it short
            message = message[os.write(self._write_fd, message):]

    def recv_bytes(self, timeout_s: float | None = None) -> bytes:
        """The next message; EOFError when the other end has closed, TimeoutError after ``timeout_s``."""
        while True:
            buffer = self._buffer
            if len(buffer) >= _LENGTH.size:
                end = _LENGTH.size + _LENGTH.unpack_from(buffer)[0]
                if len(buffer) >= end:
                    self._buffer = buffer[end:]
                    return buffer[_LENGTH.size:end]
            try:
                chunk = os.read(self._read_fd, 1 << 16)
            except BlockingIOError:  # nothing yet: wait for it
                start = time.perf_counter()
                ready = select.select([self._read_fd], [], [], timeout_s)[0]
                self.waited_s += time.perf_counter() - start
                if not ready:
                    raise TimeoutError from None
                continue
            if not chunk:
                raise EOFError
            self._buffer = buffer + chunk

    def wait_readable(self, spin_s: float) -> None:
        """Poll for up to ``spin_s`` before a blocking read: a writer whose reader is polling does not
        have to wake a sleeping process, a cost per message (docs/performance.md)."""
        deadline = time.perf_counter() + spin_s
        while not select.select([self._read_fd], [], [], 0.0)[0] and time.perf_counter() < deadline:
            pass

    def close(self) -> None:
        for fd in (self._write_fd, self._read_fd):
            try:
                os.close(fd)
            except OSError:
                pass


class BeliefWorker:
    """A :class:`BeliefFilter` in a child process with a pipelined :meth:`update` (see the module doc).

    ``rng`` moves to the child: do not draw from it elsewhere (give the worker a spawned one).
    """

    def __init__(self, config: BeliefConfig, rng: np.random.Generator) -> None:
        if not isinstance(rng, np.random.Generator):
            raise NudgebotError("BeliefWorker: expected an explicit numpy.random.Generator")
        self.config = config
        # A fresh interpreter running this module: no fork beside the planner's, llama.cpp's and the
        # viewer's threads, and no re-import of the user's main script (multiprocessing's spawn would).
        try:
            self._process = subprocess.Popen([sys.executable, "-m", "nudgebot.belief.worker"],
                                             stdin=subprocess.PIPE, stdout=subprocess.PIPE, close_fds=True)
        except OSError as exc:
            raise NudgebotError(f"belief worker: cannot start a child process ({exc}); "
                                "SessionConfig(belief_worker=False) keeps the filter in the loop") from exc
        self._conn = _Channel(os.dup(self._process.stdout.fileno()), os.dup(self._process.stdin.fileno()))
        self._process.stdout.close()  # the channel holds its own descriptors
        self._process.stdin.close()
        self._close = weakref.finalize(self, _shut_down, self._conn, self._process)
        self._in_flight = False  # an update sent whose answer has not been read
        self._ready: BeliefEstimate | None = None  # an answer read but not yet returned by update()
        self._want_sample = True
        self._sample = np.empty((0, 3))  # (M, 3) m world: particle positions of the last answer
        self._last: BeliefEstimate | None = None
        try:
            self._send(pickle.dumps((config, rng)))
            self._call("cpu", None, timeout_s=_START_TIMEOUT_S)  # the child is up and answering
        except NudgebotError as exc:
            self.close()
            raise NudgebotError(f"{exc} at start (its error, if any, is on stderr); "
                                "SessionConfig(belief_worker=False) keeps the filter in the loop") from exc

    # -- the filter's interface ------------------------------------------------------------------------
    def set_candidates(self, candidates: DSActionSet) -> None:
        """As :meth:`BeliefFilter.set_candidates`; waits for the child. The update in flight is discarded."""
        self._call("candidates", candidates, discard_in_flight=True)

    def reset_to(self, action: DSAction) -> None:
        """As :meth:`BeliefFilter.reset_to`; the update in flight (for the old action) is discarded."""
        self._sample = self._call("reset", action, discard_in_flight=True)
        self._last = None

    def update(self, position: np.ndarray, orientation: np.ndarray | None, twist: np.ndarray,
               confidence: float, velocity_scale: float = 1.0) -> BeliefEstimate | None:
        """Send this observation (arguments as :meth:`BeliefFilter.update`) and return the estimate
        of the previous one, or None when there is none (the first update after a reset).

        Invalid input raises here, before anything is sent.
        """
        return self.update_validated(*validate_observation(self.config, position, orientation, twist, confidence,
                                                           velocity_scale))

    def update_validated(self, position: np.ndarray, orientation: np.ndarray | None, twist: np.ndarray,
                         c: float, scale: float) -> BeliefEstimate | None:
        """:meth:`update` for an observation known to be valid (:func:`validate_observation`'s form:
        float64 arrays, finite, a unit quaternion): the session's own robot state at the belief rate."""
        self._receive()
        previous, self._ready = self._ready, None
        if previous is not None:
            self._last = previous
        q = orientation.tolist() if orientation is not None else [1.0, 0.0, 0.0, 0.0]
        v = twist.tolist() + [0.0] * (6 - twist.shape[0])
        self._send(_REQUEST.pack(_UPDATE, self._want_sample, *position.tolist(), *q, *v, c, scale))
        self._in_flight = True
        self._want_sample = False
        return previous

    @property
    def last(self) -> BeliefEstimate | None:
        """The last estimate :meth:`update` returned (None right after a reset)."""
        return self._last

    def particle_sample(self, max_particles: int) -> np.ndarray:
        """(M, 3) m world positions of up to ``max_particles`` (≤ 200) particles, from the last answer;
        the next update brings a fresh sample."""
        self._want_sample = True
        step = max(1, -(-len(self._sample) // max(1, max_particles)))
        return self._sample[::step]

    @property
    def wait_s(self) -> float:
        """Wall seconds this process has spent waiting for the child's answers (for benchmarks: the
        part of a loop's wall time that the child's lateness, or its preemption by the host, cost)."""
        return self._conn.waited_s

    def cpu_time_s(self) -> float:
        """CPU seconds the child process has used (for benchmarks)."""
        return float(self._call("cpu", None))

    def close(self) -> None:
        """Stop the child process (also done when the worker is garbage-collected or at exit)."""
        self._close()

    @property
    def alive(self) -> bool:
        return self._process.poll() is None

    # -- messages --------------------------------------------------------------------------------------
    def _answer(self, timeout_s: float) -> bytes:
        try:
            return self._conn.recv_bytes(timeout_s)
        except TimeoutError:
            raise NudgebotError(f"belief worker: no answer from the child process within {timeout_s:g} s") from None
        except (EOFError, OSError) as exc:
            raise NudgebotError("belief worker: the child process has stopped") from exc

    def _receive(self) -> None:
        """Read the answer to the update in flight, if any, into ``_ready``."""
        if not self._in_flight:
            return
        self._in_flight = False
        data = self._answer(_ANSWER_TIMEOUT_S)
        if data[:len(_FAILED)] == _FAILED:
            raise NudgebotError(data[len(_FAILED):].decode())
        self._ready, sample = _unpack_estimate(data)
        if sample is not None:
            self._sample = sample

    def _send(self, data: bytes) -> None:
        try:
            self._conn.send_bytes(data)
        except (OSError, ValueError) as exc:
            raise NudgebotError(f"belief worker: cannot reach the child process ({exc})") from exc

    def _call(self, command: str, argument, timeout_s: float = _ANSWER_TIMEOUT_S, discard_in_flight: bool = False):
        """Send a command and wait for its answer; the update in flight is read first (kept for the
        next :meth:`update`, or dropped with ``discard_in_flight``)."""
        self._receive()
        if discard_in_flight:
            self._ready = None
        self._send(pickle.dumps((command, argument)))
        status, answer = pickle.loads(self._answer(timeout_s))
        if status == "error":
            raise NudgebotError(answer)
        return answer


if __name__ == "__main__":  # the child process
    channel = _Channel(os.dup(0), os.dup(1))
    sys.stdout = sys.stderr  # stray prints must not corrupt the answers on the real stdout
    _serve(channel)
