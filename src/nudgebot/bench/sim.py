"""Closed-loop benchmark: 1 kHz control, belief at 100 Hz, the built-in push scenario, headless."""

from __future__ import annotations

import time

from nudgebot.scenario import load_builtin_scenario
from nudgebot.session.events import EventLog


def bench_sim(sim_seconds: float = 10.0, particles: int = 300, belief_hz: float = 100.0, seed: int = 0,
              belief_worker: bool = True) -> dict:
    """Run the push-to-stove scenario for ``sim_seconds`` and time it (the belief in a worker process
    unless ``belief_worker`` is False)."""
    from nudgebot.belief.filter import BeliefConfig
    from nudgebot.session.config import SessionConfig
    from nudgebot.sim.build import build_session

    scenario = load_builtin_scenario("push_to_stove")
    config = SessionConfig(belief_hz=belief_hz, belief=BeliefConfig(particles=particles), belief_worker=belief_worker)
    session = build_session(scenario, EventLog(None), config=config, seed=seed, repeat_last=True)
    worker_cpu_start = session.belief.cpu_time_s() if belief_worker else 0.0
    wait_start = session.belief.wait_s if belief_worker else 0.0
    start, start_cpu = time.perf_counter(), time.process_time()
    session.run(sim_seconds)
    wall, cpu = time.perf_counter() - start, time.process_time() - start_cpu
    worker_cpu = session.belief.cpu_time_s() - worker_cpu_start if belief_worker else 0.0
    waited = session.belief.wait_s - wait_start if belief_worker else 0.0
    session.close()
    # cpu_real_time_factor: sim time per CPU second of the control loop's process, steadier than the
    # wall-clock figure on a shared machine; belief_cpu_time_s: the worker process's CPU time beside it;
    # belief_wait_s: the wall time the loop spent waiting for the worker's answers
    return {"sim_time_s": round(session.time_s, 3), "wall_time_s": round(wall, 3),
            "real_time_factor": round(session.time_s / wall, 2), "cpu_time_s": round(cpu, 3),
            "cpu_real_time_factor": round(session.time_s / cpu, 2), "control_hz": round(1.0 / session.dt),
            "belief_hz": belief_hz, "particles": particles,
            "belief": "worker process" if belief_worker else "in the control loop",
            "belief_cpu_time_s": round(worker_cpu, 3), "belief_wait_s": round(waited, 3),
            "corrections": len(session.corrections), "actions_completed": len(session.actions)}
