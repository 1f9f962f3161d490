"""A sweep's progress on stderr: cases done of the total, rate, time left."""

from __future__ import annotations

import sys
import time


def _duration(seconds: float) -> str:
    seconds = int(round(seconds))
    if seconds >= 3600:
        return f"{seconds // 3600}h{seconds % 3600 // 60:02d}m"
    return f"{seconds // 60}m{seconds % 60:02d}s"


class SweepProgress:
    """Call :meth:`case_done` per finished case. On a terminal one self-overwriting line; elsewhere a
    line at most every ``every_s`` seconds (and the last one), so logs stay short."""

    def __init__(self, total: int, stream=None, every_s: float = 10.0) -> None:
        self.total = total
        self.stream = sys.stderr if stream is None else stream  # looked up now: tests replace sys.stderr
        self.every_s = every_s
        self.tty = hasattr(stream, "isatty") and stream.isatty()
        self.done = 0
        self.errors = 0
        self._start = time.perf_counter()
        self._last = -float("inf")

    def line(self) -> str:
        elapsed = time.perf_counter() - self._start
        rate = self.done / elapsed * 60.0 if elapsed > 0 else 0.0  # cases / min
        left = "?" if self.done == 0 else _duration((self.total - self.done) / (self.done / elapsed))
        errors = f", {self.errors} error(s)" if self.errors else ""
        return f"sweep: {self.done}/{self.total} cases, {rate:.1f}/min, ETA {left}{errors}"

    def case_done(self, row: dict) -> None:
        self.done += 1
        self.errors += row.get("outcome") == "error"
        now = time.perf_counter()
        if self.tty:
            self.stream.write("\r" + self.line() + "   ")
        elif now - self._last >= self.every_s or self.done == self.total:
            self.stream.write(self.line() + "\n")
            self._last = now
        self.stream.flush()

    def close(self) -> None:
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()
