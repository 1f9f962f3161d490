"""A run's progress as one self-overwriting line on a terminal."""

from __future__ import annotations

import sys


class ProgressLine:
    """One self-overwriting status line on a terminal; silent elsewhere."""

    def __init__(self, stream=sys.stderr) -> None:
        self.stream = stream
        self.enabled = hasattr(stream, "isatty") and stream.isatty()

    def __call__(self, session) -> None:
        if not self.enabled:
            return
        c = session.monitor.confidence.value
        running = session.running_action
        asking = getattr(session, "asking", None)
        action = (running.text if running else
                  "asking: " + " | ".join(a.text for a in asking) if asking else
                  ("thinking…" if session.thinking else "idle"))
        self.stream.write(f"\r  t {session.time_s:6.1f} s   c {c:4.2f}   {action:<34.34}   "
                          f"corrections {len(session.corrections)}  ")
        self.stream.flush()

    def done(self) -> None:
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()
