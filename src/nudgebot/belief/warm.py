"""The compiled belief update loaded before a loop needs it.

numba compiles a kernel, or reads it from its cache, on its first call: 0.1–2 s (docs/performance.md). A
filter's first update inside a running loop would stall it that long (on a real arm, its 1 kHz loop
waits for the belief worker's answers), so a process that will update a filter warms the kernels up
first, on a throwaway filter whose random draws touch no one else's stream.
"""

from __future__ import annotations

import numpy as np

from nudgebot.belief.filter import BeliefConfig, BeliefFilter
from nudgebot.ds import DSAction, DSActionSet

__all__ = ["warm_up"]


def warm_up(config: BeliefConfig) -> None:
    """One update of a throwaway filter of ``config`` (its particles, its rotation setting)."""
    belief = BeliefFilter(config, np.random.default_rng(0))
    ds = DSAction(np.array([0.5, 0.0, 0.3]), np.array([0.0, 1.0, 0.0, 0.0]))
    belief.set_candidates(DSActionSet(ds.position[None], ds.orientation[None], np.array([ds.a_pos]),
                                      np.array([ds.a_rot])))
    belief.reset_to(ds)
    twist = np.array([0.01, 0.0, 0.0, 0.0, 0.0, 0.0])
    belief.update_validated(np.array([0.45, 0.0, 0.3]), ds.orientation.copy() if config.observe_rotation else None,
                            twist if config.observe_rotation else twist[:3].copy(), 0.5, 1.0)
