"""Closed-loop benchmark: 1 kHz control, belief at 100 Hz, the built-in push scenario, headless."""

from __future__ import annotations

import time

from nudgebot.events import EventLog
from nudgebot.scenario import load_builtin_scenario


def bench_sim(sim_seconds: float = 10.0, particles: int = 300, belief_hz: float = 100.0, seed: int = 0) -> dict:
    """Run the push-to-stove scenario for ``sim_seconds`` and time it."""
    from nudgebot.session import SessionConfig
    from nudgebot.session_build import build_session

    scenario = load_builtin_scenario("push_to_stove")
    config = SessionConfig(belief_hz=belief_hz, particles=particles)
    session = build_session(scenario, EventLog(None), config=config, seed=seed, repeat_last=True)
    start, start_cpu = time.perf_counter(), time.process_time()
    session.run(sim_seconds)
    wall, cpu = time.perf_counter() - start, time.process_time() - start_cpu
    session.close()
    # cpu_real_time_factor: sim time per CPU second of this process, steadier than the wall-clock
    # figure on a shared machine
    return {"sim_time_s": round(session.time_s, 3), "wall_time_s": round(wall, 3),
            "real_time_factor": round(session.time_s / wall, 2), "cpu_time_s": round(cpu, 3),
            "cpu_real_time_factor": round(session.time_s / cpu, 2), "control_hz": round(1.0 / session.dt),
            "belief_hz": belief_hz, "particles": particles,
            "corrections": len(session.corrections), "actions_completed": len(session.actions)}
