"""The FR3 control loop's timing counters: :class:`ControlTiming`, what ``FrankaRobot.timing`` reads out,
and :class:`ComputeHistogram`, the per-cycle compute (state in → command out) in 1 µs bins, from which
the quantiles come."""

from __future__ import annotations

from typing import NamedTuple

__all__ = ["ComputeHistogram", "ControlTiming"]

BIN_S = 1e-6  # the histogram's bin width, s
BINS = 5000  # bins of BIN_S from 0; a compute of 5 ms or longer falls in one more, the overflow bin


class ControlTiming(NamedTuple):
    """The control loop's timing since connect."""

    cycles: int  # commands sent
    slow_cycles: int  # cycles whose compute (state in → command out) exceeded the budget
    max_compute_s: float  # the longest compute, s
    total_compute_s: float  # the sum of all cycles' compute, s (÷ cycles: the mean)
    max_gap_s: float  # the longest wall-clock gap between two states, s
    missed_states: int  # states the arm sent between two that the loop read (its clock says so)
    errors: int  # libfranka exceptions met
    compute_p50_s: float = 0.0  # the compute's quantiles, s: the upper edge of the 1 µs bin each falls in
    compute_p99_s: float = 0.0
    compute_p999_s: float = 0.0  # p99.9
    loop_priority: int = 0  # the SCHED_FIFO priority the loop's thread ran at; 0: an ordinary thread


class ComputeHistogram:
    """Counts of the cycles' compute in bins of 1 µs (``counts``, BINS + 1 ints, the last the overflow);
    ``add`` is cheap enough for every cycle."""

    def __init__(self) -> None:
        self.counts = [0] * (BINS + 1)

    def add(self, compute_s: float) -> None:
        i = int(compute_s * 1e6)  # BIN_S = 1 µs
        self.counts[i if i < BINS else BINS] += 1

    def clear(self) -> None:
        self.counts[:] = [0] * (BINS + 1)

    def quantile(self, fraction: float) -> float:
        """The smallest bin edge, s, at or below which at least ``fraction`` (in (0, 1]) of the cycles'
        compute lies; 0.0 before any cycle; inf if that is in the overflow bin."""
        total = sum(self.counts)
        if total == 0:
            return 0.0
        need = fraction * total
        seen = 0
        for i, n in enumerate(self.counts):
            seen += n
            if seen >= need:
                return (i + 1) * BIN_S if i < BINS else float("inf")
        return float("inf")
