"""What every session built from a scenario shares: its configuration and its planner."""

from __future__ import annotations

from nudgebot.belief.filter import BeliefConfig
from nudgebot.planner.planner import Planner
from nudgebot.scenario import Scenario
from nudgebot.session.config import SessionConfig


def scenario_config(scenario: Scenario) -> SessionConfig:
    """The scenario's belief rate, particle count and asking, the rest defaults."""
    return SessionConfig(belief_hz=scenario.run.belief_hz, belief=BeliefConfig(particles=scenario.run.particles),
                         ask=scenario.planner.ask)


def scenario_planner(scenario: Scenario, backend_name: str | None = None, memory_mode: str | None = None,
                     history=None, repeat_last: bool = False, backend=None, model_in_child: bool = False) -> Planner:
    """The scenario's planner: ``backend`` as given, else ``backend_name`` (default: the scenario's) made
    with the scenario's options (a scripted backend with its replies); ``memory_mode`` likewise.
    ``model_in_child``: the embedded model runs in a child process of its own, at a lower priority (a real
    arm's set-up: nudgebot.planner.backends.child)."""
    from nudgebot.planner.backends import create

    if backend is None:
        name = backend_name or scenario.planner.backend
        options = dict(scenario.planner.options)
        if name == "scripted":
            options = {"replies": list(scenario.planner.replies), "repeat_last": repeat_last}
        if name == "local" and model_in_child:
            from nudgebot.planner.backends.child import ChildBackend

            backend = ChildBackend(name, options)
        else:
            backend = create(name, **options)
    return Planner(backend, history=history, memory_mode=memory_mode or scenario.planner.memory,
                   scene=scenario.scene)
