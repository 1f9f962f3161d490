"""One sweep case as a headless closed-loop episode, and the row that says what happened.

The episode is the case's layout with the scripted planner asking for the planned action alone and the
simulated person pushing (toward the intended action) or bumping (along the case's direction); it ends
once that action, or the correction that replaced it, is over (the planner has no replies left), or
after ``EPISODE_S`` sim seconds. The belief filter runs in the control loop: a sweep's parallelism is
its workers.

Outcomes of a push: ``corrected`` (corrected to the intended action, which completed, the hand within
``FINAL_ERROR_M`` of its attractor at the end), ``wrong_target`` (corrected to another action),
``missed`` (no correction), ``incomplete`` (corrected to the intended action, which did not complete).
Of a bump: ``ok`` (no correction, the planned action completed), ``false_correction``, ``incomplete``.
A case that raised is an ``error`` row with the message.
"""

from __future__ import annotations

import math
import time
import traceback

import numpy as np

from nudgebot.experiments.dense import run_mapping
from nudgebot.experiments.sweep.cases import Case, case_by_id, parse_case_id
from nudgebot.sim.human import HumanConfig
from nudgebot.task.actions import SemanticAction

EPISODE_S = 25.0          # sim s: the planned motion, a correction and the corrected motion fit well within
FINAL_ERROR_M = 0.05      # a corrected action counts if the hand ends this close to its attractor
MASS_COMMIT = 0.5         # the belief has "found" the intended object once its posterior mass exceeds this


def case_row(case: Case) -> dict:
    """What a row says of the case itself (an error row too)."""
    xy = np.array([p[:2] for _, _, p in case.objects])  # (n, 2) m base frame
    gaps = np.linalg.norm(xy[:, None] - xy[None], axis=2) + np.eye(len(xy)) * 1e9  # (n, n) m
    return {
        "case": case.case_id, "kind": case.kind, "seed": case.sweep_seed,
        "layout": {"objects": len(case.objects), "min_gap_m": round(float(gaps.min()), 4),
                   "table_z_m": case.objects[0][2][2], "planned": case.planned,
                   "planned_attractor": list(case.planned_attractor), "intended": case.intended,
                   "intended_attractor": None if case.intended_attractor is None else list(case.intended_attractor)},
        "force_n": case.force_n, "onset_s": case.onset_s, "duration_s": case.duration_s,
    }


def error_row(seed: int, case_text: str, message: str) -> dict:
    """The row of a case that did not run to the end: its id, kind and the message."""
    kind = case_text.split("-", 1)[0]
    return {"case": case_text, "kind": kind, "seed": seed, "outcome": "error", "error": message}


def scenario_mapping(case: Case) -> dict:
    """The case as a scenario mapping (docs/scenarios.md): its objects, one scripted reply, one push rule."""
    planned = case.planned
    action = SemanticAction.parse_text(planned)
    rule: dict = {"when": planned, "force_n": case.force_n, "after_s": case.onset_s}
    if case.kind == "push":
        rule["to"] = SemanticAction.parse_text(case.intended).item
    else:
        rule |= {"duration_s": case.duration_s, "direction": list(case.direction)}
    return {"objects": [{"name": n, "category": c, "position": list(p)} for n, c, p in case.objects],
            "run": {"seed": case.session_seed},
            "planner": {"backend": "scripted", "replies": [action.reply]},
            "human": {"push": [rule]}}


def _unit(vector: np.ndarray) -> np.ndarray:
    return vector / max(float(np.linalg.norm(vector)), 1e-9)


def run_case(case: Case, duration_s: float = EPISODE_S, force_estimate: str = "observer") -> dict:
    """Run the case's episode; its row (see the module docstring). ``force_estimate``: the simulated
    arm's ("observer", a real arm's; "exact", the applied wrench)."""
    start = time.perf_counter()
    session = run_mapping(scenario_mapping(case), case.session_seed, duration_s, belief_worker=False,
                          human=HumanConfig(repushes=case.repushes), name=case.case_id, force_estimate=force_estimate)
    trace = session.trace
    t = trace.column("t")                                                                   # (T,) s
    ee = np.column_stack([trace.column(k) for k in ("ee_x", "ee_y", "ee_z")]).reshape(-1, 3)  # (T, 3) m world
    records = session.pushes  # the first push, then any pushes again
    record = records[0] if records else None
    t_push = None if record is None else record.t_start
    at_push = ee[int(np.searchsorted(t, t_push))] if t_push is not None and len(t) else None  # (3,) m world
    planned_at = np.array(case.planned_attractor)
    target_at = planned_at if case.kind == "bump" else np.array(case.intended_attractor)  # (3,) m world
    final_error = float(np.linalg.norm(ee[-1] - target_at)) if len(t) else math.inf
    direction = angle = None
    if at_push is not None:
        toward = np.array(case.direction) if case.kind == "bump" else _unit(target_at - at_push)
        heading = _unit(planned_at - at_push)  # the planned motion's direction at the onset (a linear DS)
        direction = [round(float(v), 4) for v in toward]
        angle = round(math.degrees(math.acos(float(np.clip(toward @ heading, -1.0, 1.0)))), 2)
    corrections = [[c["from"], c["to"]] for c in session.corrections]  # lists: a row is as JSON reads it back
    mass_latency = commit_latency = None
    if case.kind == "push" and t_push is not None:
        item = SemanticAction.parse_text(case.intended).item
        column = trace.mass[:, trace.objects.index(item)]                       # (T,) posterior mass
        found = np.flatnonzero((t >= t_push) & (column > MASS_COMMIT))
        mass_latency = None if len(found) == 0 else round(float(t[found[0]] - t_push), 3)
        hits = [c for c in session.corrections if c["to"] == case.intended]
        commit_latency = round(hits[0]["t_detected"] - t_push, 3) if hits else None  # from the first push
    outcome = _outcome(case, session.actions, corrections, final_error)
    return case_row(case) | {
        "outcome": outcome, "direction": direction, "angle_deg": angle,
        "mass_latency_s": mass_latency, "commit_latency_s": commit_latency,
        "final_error_m": round(final_error, 4),
        "peak_force_n": None if record is None else round(max(r.peak_force_n for r in records), 2),
        "impulse_ns": None if record is None else round(sum(r.impulse_ns for r in records), 3),
        "push_s": None if record is None or record.t_end is None else round(record.t_end - record.t_start, 3),
        "pushes": len(records), "repushes": case.repushes,
        "corrections": corrections, "actions": [[a["action"], a["outcome"]] for a in session.actions],
        "sim_time_s": round(session.time_s, 3), "episode_wall_s": round(time.perf_counter() - start, 3),
    }


def _outcome(case: Case, actions: list[dict], corrections: list[list[str]], final_error_m: float) -> str:
    done = [a for a in actions if a["outcome"] == "succeeded"]
    if case.kind == "bump":
        if corrections:
            return "false_correction"
        ok = any(a["action"] == case.planned for a in done) and final_error_m <= FINAL_ERROR_M
        return "ok" if ok else "incomplete"
    if not corrections:
        return "missed"
    if corrections[-1][1] != case.intended:
        return "wrong_target"
    executed = any(a["action"] == case.intended and a["corrected_from"] is not None for a in done)
    return "corrected" if executed and final_error_m <= FINAL_ERROR_M else "incomplete"


def run_case_id(seed: int, case_text: str, force_estimate: str = "observer") -> dict:
    """Generate the case with this id in the sweep with this seed and run it; an error row if anything
    raised (the message, and where: the innermost frame). ``case_wall_s``: the whole call, s."""
    start = time.perf_counter()
    try:
        parse_case_id(case_text)
        row = run_case(case_by_id(seed, case_text), force_estimate=force_estimate)
    except Exception as error:  # any failure of one case is that case's row, never the sweep's end
        row = error_row(seed, case_text, describe(error))
    row["case_wall_s"] = round(time.perf_counter() - start, 3)  # generation and episode, as the worker saw it
    return row


def run_case_id_exact(seed: int, case_text: str) -> dict:
    """:func:`run_case_id` with the simulated arm's exact applied wrench as its force estimate (the idealised
    check beside the default momentum observer)."""
    return run_case_id(seed, case_text, force_estimate="exact")


EPISODES = {"observer": run_case_id, "exact": run_case_id_exact}  # by force estimate; Ray takes functions only


def describe(error: BaseException) -> str:
    """One line: the exception's type and message, and the innermost frame it came from."""
    frames = traceback.extract_tb(error.__traceback__)
    where = f" (at {frames[-1].filename.rsplit('/', 1)[-1]}:{frames[-1].lineno})" if frames else ""
    text = " ".join(str(error).split()) or "no message"
    return f"{type(error).__name__}: {text}{where}"
