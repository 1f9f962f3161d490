"""Planner benchmark: decision latency and accuracy of a backend in a growing session.

A session queries the planner each time the robot reaches an attractor; the
chat grows by one user prompt and one reply per query. What matters is the
first query (the whole system prompt is evaluated) and, above all, the later
ones (only the appended turn is new, when the backend reuses its prefix).

The queries walk through the built-in kitchen the way a session does (what
the robot holds follows the chosen actions; the human approaches varying
items). Before each query the correction memory is given a correction for
that situation and the planner runs with ``memory="hint"``, so every query has
a right answer stated in its prompt and the same run gives the accuracy.
Everything goes through the real :class:`Planner`, prompts and parser.
"""

from __future__ import annotations

import statistics
import sys
import time
from dataclasses import replace
from typing import Any, Callable, NamedTuple

from nudgebot.errors import NudgebotError
from nudgebot.planner.backends.base import Backend, BackendReply, PlannerRequest
from nudgebot.planner.planner import Planner
from nudgebot.planner.prompts import PlannerState
from nudgebot.task.actions import SemanticAction, holding_after
from nudgebot.task.scene import Scene, kitchen


class Query(NamedTuple):
    state: PlannerState
    expected: SemanticAction        # the action the hint asks for
    corrected_from: SemanticAction  # what the remembered correction replaced


def make_queries(n: int, scene: Scene | None = None) -> list[Query]:
    """``n`` queries of one session in ``scene`` (default: the kitchen); deterministic."""
    scene = kitchen() if scene is None else scene
    foods = [o.name for o in scene.of_category("C")]
    queries: list[Query] = []
    held: str | None = None
    previous: SemanticAction | None = None
    for k in range(n):
        fields: dict[str, Any] = {"human_approaching": foods[k % len(foods)] if k % 4 else None}
        if previous is not None:
            fields.update(last_action=previous, last_outcome="succeeded")
        state = PlannerState.from_scene(scene.with_holdings(robot=held), **fields)
        actions = state.valid_actions
        expected = actions[(7 * k + 3) % len(actions)]
        queries.append(Query(state, expected, actions[(7 * k + 4) % len(actions)]))
        previous = expected
        held = holding_after(expected, held)
    return queries


class _Metered(Backend):
    """Passes calls through and keeps the last reply's meta (token counts)."""

    def __init__(self, inner: Backend) -> None:
        self.inner, self.name, self.meta = inner, getattr(inner, "name", "backend"), {}

    def complete(self, request: PlannerRequest) -> BackendReply:
        reply = self.inner.complete(request)
        self.meta = dict(reply.meta)
        return reply

    def prefetch(self, request: PlannerRequest) -> None:
        self.inner.prefetch(request)

    def close(self) -> None:
        self.inner.close()


def run_session(backend: Backend, queries: list[Query], scene: Scene | None = None,
                progress: Callable[[int, int], None] | None = None, action_s: float = 0.0,
                approach_seen_s: float | None = None) -> list[dict[str, Any]]:
    """Ask ``backend`` through a planner once per query, growing the chat; one record per query.

    ``action_s`` > 0: between two queries the robot executes the chosen action for that long
    (wall time) and the planner prefetches the next prompt meanwhile, predicted as a session
    predicts it: the action succeeds and the person still approaches what they approached. In
    these queries the person's approach changes three times in four; a session prefetches again
    when its hand-intent filter sees such a change, which here happens ``approach_seen_s`` into
    the action (None: half-way; ≥ ``action_s``: only at the query, the worst case).
    """
    metered = _Metered(backend)
    planner = Planner(metered, memory_mode="hint", scene=kitchen() if scene is None else scene)
    records = []
    planner.memory.remember(queries[0].state, queries[0].corrected_from, queries[0].expected)
    for k, query in enumerate(queries):
        if progress is not None:
            progress(k + 1, len(queries))
        metered.meta = {}
        decision = planner.decide(query.state)
        records.append({"latency_s": round(decision.latency_s, 4),
                        "action": None if decision.action is None else decision.action.text,
                        "expected": query.expected.text, "correct": decision.action == query.expected,
                        "attempts": len(decision.attempts), "error": decision.error,
                        "choices": len(query.state.valid_actions),
                        "prompt_tokens": metered.meta.get("prompt_tokens"),
                        "prompt_new_tokens": metered.meta.get("prompt_new_tokens")})
        if decision.action is not None:
            planner.record_outcome(query.state, decision.action, "succeeded")
        if k + 1 < len(queries):
            upcoming = queries[k + 1]
            # a correction in the upcoming situation is in memory before the robot gets there
            planner.memory.remember(upcoming.state, upcoming.corrected_from, upcoming.expected)
            if action_s > 0.0:
                seen_s = _seen_s(action_s, approach_seen_s)
                planner.prefetch(replace(upcoming.state, human_approaching=query.state.human_approaching))
                time.sleep(seen_s)
                if seen_s < action_s and upcoming.state.human_approaching != query.state.human_approaching:
                    planner.prefetch(upcoming.state)  # the new approach is seen: prefetch again
                time.sleep(action_s - seen_s)
    return records


def _seen_s(action_s: float, approach_seen_s: float | None) -> float:
    """When, into an action of ``action_s`` s, the person's next approach is seen: half-way by default."""
    return min(action_s, action_s / 2 if approach_seen_s is None else approach_seen_s)


def bench_planner(backend_name: str = "local", queries: int = 6, options: dict[str, Any] | None = None,
                  backend: Backend | None = None, quiet: bool = False, action_s: float = 0.0,
                  approach_seen_s: float | None = None) -> dict[str, Any]:
    """Latency of the first and of later (appended) queries, and accuracy.

    Args:
        backend_name: a planner backend name (ignored when ``backend`` is given).
        queries: queries in the session (>= 2 for an appended-query latency).
        options: backend keyword options (``method`` for local, ``base_url`` for openai, ...).
        backend: an existing backend to measure instead (not closed here).
        quiet: no progress on stderr.
        action_s: wall seconds the robot executes each action, with prefetching (0: queries back to back).
        approach_seen_s: when, into an action, the person's next approach is seen (see :func:`run_session`).

    Returns:
        A JSON-ready dict: ``load_s``, ``first_query_s``, ``appended_median_s``,
        ``appended_max_s``, ``accuracy``, ``queries`` (per-query records).
    """
    if isinstance(queries, bool) or not isinstance(queries, int) or queries < 1:
        raise NudgebotError(f"queries: expected an integer >= 1, got {queries!r}")
    for label, value in (("action_s", action_s), ("approach_seen_s", 0.0 if approach_seen_s is None else approach_seen_s)):
        if isinstance(value, bool) or not (isinstance(value, (int, float)) and 0.0 <= value <= 600.0):
            raise NudgebotError(f"{label}: expected 0 to 600 s, got {value!r}")
    from nudgebot.planner.backends import create

    def progress(k: int, total: int) -> None:
        if not quiet:
            print(f"\rquery {k}/{total} …", end="", file=sys.stderr, flush=True)

    start = time.perf_counter()
    owned = backend is None
    planner_backend = create(backend_name, **(options or {})) if owned else backend
    load_s = time.perf_counter() - start
    try:
        records = run_session(planner_backend, make_queries(queries), progress=progress, action_s=float(action_s),
                              approach_seen_s=approach_seen_s)
    finally:
        if not quiet:
            print(file=sys.stderr)
        if owned:
            planner_backend.close()
    later = [r["latency_s"] for r in records[1:]]
    return {
        "backend": backend_name if owned else getattr(planner_backend, "name", "backend"),
        "method": getattr(planner_backend, "method", None),
        "load_s": round(load_s, 3),
        "queries_run": len(records),
        "choices_per_query": round(statistics.mean(r["choices"] for r in records), 1),
        "first_query_s": records[0]["latency_s"],
        "first_prompt_tokens": records[0]["prompt_tokens"],
        "appended_median_s": round(statistics.median(later), 4) if later else None,
        "appended_max_s": round(max(later), 4) if later else None,
        "action_s": float(action_s),
        "approach_seen_s": _seen_s(action_s, approach_seen_s) if action_s else None,
        "accuracy": round(sum(r["correct"] for r in records) / len(records), 3),
        "queries": records,
    }
