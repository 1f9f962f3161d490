"""Planner-backend benchmark: decision latency and accuracy on paper-style prompts.

A session queries the planner each time the robot reaches an attractor; the
chat grows by one user prompt and one reply per query. What matters is the
first query (the whole system prompt is evaluated) and, above all, the later
ones (only the appended turn is new, when the backend reuses its prefix).

Every query here has a right answer stated in the prompt ("Last time in this
same situation the human corrected the robot to: place 'on the stove'. Choose
that action."), so the same run also gives the backend's accuracy. The prompts
are built with plain strings in the paper's style, independent of the
planner's own prompt module.
"""

from __future__ import annotations

import statistics
import time
from typing import Any, NamedTuple

from nudgebot.errors import NudgebotError
from nudgebot.planner.backend import Backend, PlannerRequest

SYSTEM_PROMPT = """\
Role: You are a robotic assistant named ChefBot, tasked with aiding a human in the kitchen environment.
Objective: Your mission is to facilitate kitchen tasks effectively, focusing on optimal interaction with items and the environment.
Item Categories:
- Category A (Items with Mount): These are items the robot can pick up, typically containers. (Examples: 'gallon of water', 'cooking pot', 'cutting board')
- Category B (Environment Items): Places where items can be set down when held. (Examples: 'on the stove', 'in the sink', 'on the counter')
- Category C (Items without Mount): Food items that can only be manipulated when placed atop a Category A item. (Examples: 'lettuce', 'chicken breast', 'beans')
Abilities:
- Pick: Executable only when the robot is empty-handed and over a Category A item, combining Move and Pick actions.
- Move: Allows navigation over any item.
- Place: Places items in hand at a Category B location. Placement should be generic, not specific.
- Tilt/Untilt: Enables tilting objects held over a Category A item and subsequently reverting them to their original state.
Operation Instructions:
- Feedback Learning: Absorb lessons from human corrections and action feedback to refine actions independently of direct interventions.
- Action Execution: Always begin actions with '#', separate commands and items with ';', and conclude with '&'.
- Response Requirement: Every action response must include a reasoning step, clarifying the robot's decision-making process.
Example Command: # Pick ; cooking pot &
Special Notes:
- One Command at a time.
- Human corrections: Human will directly correct you to the right place. If last time human corrected you on the stove, next time when the same state happens, considering the command "go to the stove".
- Interaction history and feedback on action results are provided. Use this information to improve performance.
- Human Priority: Always prioritize assisting the human collaboratively and efficiently."""

CATEGORY_A = ("cooking pot", "gallon of water", "cutting board", "mixing bowl")
CATEGORY_B = ("on the stove", "in the sink", "on the counter")
CATEGORY_C = ("beans", "lettuce")


class Query(NamedTuple):
    prompt: str                 # the user message
    choices: tuple[str, ...]    # valid replies, "# Verb ; item &"
    expected: str               # the reply the prompt asks for


def valid_actions(robot_holding: str | None) -> list[tuple[str, str]]:
    """(verb, item) pairs the paper's rules allow; ~15 in every state."""
    actions: list[tuple[str, str]] = []
    if robot_holding is None:
        actions += [("pick", item) for item in CATEGORY_A]
    else:
        actions += [("place", place) for place in CATEGORY_B]
        actions += [(verb, item) for verb in ("tilt", "untilt")
                    for item in CATEGORY_A if item != robot_holding]
    actions += [("move", item) for item in (*CATEGORY_A, *CATEGORY_B, *CATEGORY_C)
                if item != robot_holding]
    return actions


def reply_form(verb: str, item: str) -> str:
    return f"# {verb.capitalize()} ; {item} &"


def make_queries(n: int) -> list[Query]:
    """``n`` paper-style prompts of one session, each with a stated right answer.

    Deterministic: the robot alternates between empty-handed and holding one
    container; the stated answer walks through the valid actions.
    """
    queries = []
    held: str | None = None
    for k in range(n):
        actions = valid_actions(held)
        verb, item = actions[(7 * k + 3) % len(actions)]
        listed = ", ".join(f"{v} '{i}'" for v, i in actions)
        if k == 0:
            previous = "This is the first step."
        elif k % 3 == 2:
            previous = ("In the previous step, the human corrected the robot's action by pushing "
                        f"it to: '{CATEGORY_B[k % 3]}'.")
        else:
            previous = "In the previous step, the human did not correct the robot's action."
        prompt = (f"{previous} The robot is holding '{held or 'Nothing'}'. "
                  f"The human is holding 'Nothing'. The robot is approaching 'Nothing'. "
                  f"The human is approaching '{CATEGORY_C[k % 2]}'. "
                  f"Last time in this same situation the human corrected the robot to: "
                  f"{verb} '{item}'. Choose that action. "
                  f"The available actions are: {listed}.")
        queries.append(Query(prompt, tuple(reply_form(v, i) for v, i in actions),
                             reply_form(verb, item)))
        held = CATEGORY_A[k % len(CATEGORY_A)] if held is None else None
    return queries


def chosen_action(text: str, choices: tuple[str, ...]) -> str | None:
    """The last valid reply in ``text`` (the reasoning may come first), or None."""
    found = [(text.rfind(choice), choice) for choice in choices if choice in text]
    return max(found)[1] if found else None


def run_session(backend: Backend, queries: list[Query],
                system: str = SYSTEM_PROMPT) -> list[dict[str, Any]]:
    """Query ``backend`` once per prompt, growing the chat; one record per query."""
    messages: list[dict] = []
    records = []
    for query in queries:
        messages.append({"role": "user", "content": query.prompt})
        start = time.perf_counter()
        reply = backend.complete(PlannerRequest(system, tuple(messages), query.choices))
        wall = time.perf_counter() - start
        action = chosen_action(reply.text, query.choices)
        records.append({"latency_s": round(wall, 4), "action": action,
                        "expected": query.expected, "correct": action == query.expected,
                        "text": reply.text, "prompt_tokens": reply.meta.get("prompt_tokens"),
                        "new_tokens": reply.meta.get("new_tokens")})
        # the history holds what the robot did, in reply form
        messages.append({"role": "assistant", "content": action or reply.text})
    return records


def make_backend(name: str, options: dict[str, Any]) -> Backend:
    """The named backend, through the planner's factory when it is there."""
    try:
        from nudgebot.planner.backends import create
    except ImportError:
        create = None
    if create is not None:
        return create(name, **options)
    if name == "local":
        from nudgebot.planner.backends.local import LocalBackend
        return LocalBackend(**options)
    if name == "openai":
        from nudgebot.planner.backends.openai_backend import OpenAIBackend
        return OpenAIBackend(**options)
    raise NudgebotError(f"unknown backend {name!r}; expected 'local' or 'openai'")


def bench_planner(backend_name: str = "local", queries: int = 5, method: str | None = None,
                  options: dict[str, Any] | None = None,
                  backend: Backend | None = None) -> dict[str, Any]:
    """Latency of the first and of later (appended) queries, and accuracy.

    Args:
        backend_name: ``"local"`` or ``"openai"`` (ignored when ``backend`` is given).
        queries: queries in the session (>= 2 for an appended-query latency).
        method: the local backend's ``"score"`` or ``"grammar"``; None = its default.
        options: further backend keyword options (e.g. ``base_url`` for openai).
        backend: an existing backend to measure instead (not closed here).

    Returns:
        A JSON-ready dict: ``first_query_s``, ``appended_median_s``,
        ``appended_max_s``, ``accuracy``, ``queries`` (per-query records).
    """
    if int(queries) != queries or queries < 1:
        raise NudgebotError(f"queries must be an integer >= 1; got {queries!r}")
    opts = dict(options or {})
    if method is not None:
        if backend_name != "local" and backend is None:
            raise NudgebotError("--method applies to the local backend only")
        opts["method"] = method
    start = time.perf_counter()
    owned = backend is None
    planner = make_backend(backend_name, opts) if owned else backend
    load_s = time.perf_counter() - start
    try:
        records = run_session(planner, make_queries(int(queries)))
    finally:
        if owned:
            planner.close()
    later = [r["latency_s"] for r in records[1:]]
    return {
        "backend": backend_name if owned else getattr(planner, "name", "backend"),
        "method": getattr(planner, "method", method),
        "load_s": round(load_s, 3),
        "queries_run": len(records),
        "choices_per_query": round(statistics.mean(len(q.choices)
                                                   for q in make_queries(len(records))), 1),
        "first_query_s": records[0]["latency_s"],
        "first_prompt_tokens": records[0]["prompt_tokens"],
        "appended_median_s": round(statistics.median(later), 4) if later else None,
        "appended_max_s": round(max(later), 4) if later else None,
        "accuracy": round(sum(r["correct"] for r in records) / len(records), 3),
        "queries": records,
    }
