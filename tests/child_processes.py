"""Child processes the tests start (servers, simulators): they die with the test process."""

from __future__ import annotations

import sys


def die_with_parent() -> None:
    """In the child before exec: SIGKILL when the parent dies (Linux prctl PR_SET_PDEATHSIG)."""
    import ctypes
    import signal

    ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # 1 = PR_SET_PDEATHSIG


PREEXEC = die_with_parent if sys.platform.startswith("linux") else None
