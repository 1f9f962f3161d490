"""A session's current state as plain JSON-able data, for viewers and progress lines."""

from __future__ import annotations

from nudgebot.control.impedance import damping_gains
from nudgebot.session.session import Session


def session_snapshot(session: Session, max_particles: int = 200) -> dict:
    """Pose, confidence and gains, the running action, the belief (estimate, mass per object, up to
    ``max_particles`` particle positions), the objects and holdings, the person's force; SI units, world."""
    state = session.robot.read()
    c = session.monitor.confidence
    mass = session.object_mass()
    gains = c.trans * float(damping_gains(c.trans, c.rot, session.config.impedance)[0])  # c·D(c), N·s/m
    world = session.world
    links = session.robot.link_positions()  # (L, 3) m world, or None
    force = session.external_force()  # (3,) N world
    return {
        "t": round(session.time_s, 3),
        "ee_position": state.ee_position.round(4).tolist(), "ee_quat": state.ee_quat.round(4).tolist(),
        "link_positions": None if links is None else links.round(4).tolist(),
        "confidence": round(c.value, 3), "confidence_trans": round(c.trans, 3), "confidence_rot": round(c.rot, 3),
        "gain_trans": round(gains, 2), "resample_rate": round(1.0 - c.value, 3),
        "action": session.running_action.text if session.running_action else None,
        "planned": session.planned_action.text if session.planned_action else None,
        "thinking": session.thinking,
        "asking": None if session.asking is None else [a.text for a in session.asking],
        "correcting": session.watch.interaction is not None,
        "estimate": session.tracked.position.round(4).tolist(),
        "mass": {k: round(v, 3) for k, v in mass.items()},
        "particles": session.belief.particle_sample(max_particles).round(3).tolist(),
        "objects": {name: {"position": pos.round(4).tolist(), "category": session.scenario.scene[name].category}
                    for name, pos in world.positions.items()},
        "robot_holding": world.robot_holding, "human_holding": world.human_holding,
        "human_approaching": session.human_approaching,
        "human_force": force.round(2).tolist(),
        "corrections": len(session.corrections),
    }
