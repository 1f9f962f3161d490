"""A :class:`nudgebot.session.session.Session` wired from a scenario: planner backend, memory mode, seed."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from nudgebot.belief.filter import BeliefConfig
from nudgebot.planner.planner import Planner
from nudgebot.session.config import SessionConfig
from nudgebot.session.events import EventLog
from nudgebot.session.session import Session
from nudgebot.sim.human import SimulatedHuman
from nudgebot.task.scenario import Scenario

__all__ = ["build_session"]


def build_session(scenario: Scenario, events: EventLog, config: SessionConfig | None = None, seed: int | None = None,
                  backend_name: str | None = None, memory_mode: str | None = None, history=None,
                  repeat_last: bool = False, backend=None, planner: Planner | None = None,
                  human: SimulatedHuman | None = None) -> Session:
    """A session wired from a scenario: its planner backend (or ``backend_name``), memory mode and seed."""
    from nudgebot.planner.backends import create

    run = scenario.run
    if config is None:
        config = SessionConfig(belief_hz=run.belief_hz, particles=run.particles,
                               belief=BeliefConfig(particles=run.particles))
    elif config.belief.particles != config.particles:
        config = replace(config, belief=replace(config.belief, particles=config.particles))
    if planner is None:
        if backend is None:
            name = backend_name or scenario.planner.backend
            options = dict(scenario.planner.options)
            if name == "scripted":
                options = {"replies": list(scenario.planner.replies), "repeat_last": repeat_last}
            backend = create(name, **options)
        planner = Planner(backend, history=history, memory_mode=memory_mode or scenario.planner.memory,
                          scene=scenario.scene)
    rng = np.random.default_rng(run.seed if seed is None else seed)
    return Session(scenario, planner, events, config, rng, human)
