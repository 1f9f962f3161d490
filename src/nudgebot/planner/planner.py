"""The LLM planner: one semantic action per query, always one of the valid actions.

Each query appends the user prompt to an append-only chat (an embedded model
reuses the cached prefix), asks the backend with the valid replies as
``choices``, and parses the reply strictly. A rejected reply gets a short
follow-up saying what was wrong; after ``max_retries`` follow-ups the planner
gives up with ``action=None`` and ``error`` set — the session then holds the
robot. A backend that raises (unreachable server, missing model, anything)
gives the same: an error decision, never an exception. A backend that has
finished (``Backend.finished``: a script whose replies are all used) is not
asked; the decision's error is its sentence ("the script finished: …").

Correction memory modes:

- ``off``: the paper — corrections reach the model only through the history;
- ``hint``: a remembered correction for this situation adds an explicit sentence
  to the prompt (the retrieval the paper names as future work);
- ``override``: a remembered correction is chosen directly, without the backend
  (``source="memory"``); it is still written to the chat and the history.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from typing import Any, NamedTuple

from nudgebot.errors import NudgebotError
from nudgebot.planner.backends.base import Backend, PlannerRequest
from nudgebot.planner.history import History, scrub
from nudgebot.planner.memory import Correction, CorrectionMemory, Situation
from nudgebot.planner.parsing import parse_reply
from nudgebot.planner.prompts import OUTCOMES, PlannerState, hint_sentence, retry_message, system_prompt, user_prompt
from nudgebot.task.actions import SemanticAction
from nudgebot.task.scene import Scene

MEMORY_MODES = ("off", "hint", "override")


@dataclass(frozen=True)
class PlannerConfig:
    """Scene-independent planner settings.

    max_interactions: chat history cap in whole interactions (the current one included).
        Past it the oldest interactions are dropped whole, down to half the cap in one
        step: a window sliding by one per query would change the start of every prompt
        and defeat an embedded model's prefix reuse.
    """

    max_interactions: int = 30

    def __post_init__(self) -> None:
        if not isinstance(self.max_interactions, int) or isinstance(self.max_interactions, bool) \
                or self.max_interactions < 1:
            raise NudgebotError(f"PlannerConfig.max_interactions: expected an integer >= 1, "
                                f"got {self.max_interactions!r}")


class Decision(NamedTuple):
    """One planner query's result.

    action: a member of the state's valid actions, or None (hold; see ``error``).
    reply: the last reply text ("" when the backend gave none).
    prompt: the user prompt sent (hint included).
    attempts: (reply, parse reason) for every backend call, in order.
    latency_s: wall time of the whole query, retries included.
    error: why there is no action, or None.
    source: "llm" or "memory" (override mode).
    hinted: the prompt carried a correction-memory hint (hint mode).
    scores: the backend's ranking score per valid reply (``# Verb ; item &``), higher is better, when
        the backend reports them (the embedded model's ``meta["scores"]``); None otherwise.
    """

    action: SemanticAction | None
    reply: str
    prompt: str
    attempts: list[tuple[str, str]]
    latency_s: float
    error: str | None
    source: str
    hinted: bool = False
    scores: dict[str, float] | None = None


def _scores(meta: Any) -> dict[str, float] | None:
    """The backend meta's ``scores`` (reply -> number), or None if it has none of that shape."""
    scores = meta.get("scores") if isinstance(meta, dict) else None
    if not isinstance(scores, dict) or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in scores.values()):
        return None
    return {str(k): float(v) for k, v in scores.items()}


def _json_safe(value: Any) -> Any:
    """Backend meta as plain JSON (odd types become strings) so logging it cannot fail."""
    try:
        return json.loads(json.dumps(value, default=str))
    except (TypeError, ValueError):
        return {"unserialisable": type(value).__name__}


class Planner:
    """Chooses the robot's next semantic action (see the module docstring).

    Args:
        backend: any :class:`Backend`; a public attribute, so a caller may swap it.
        config: scene-independent settings.
        history: where every interaction is made durable before ``decide`` returns;
            a resumed history also seeds the chat (and the memory, when ``memory`` is None).
        memory: correction memory; None = the history's, or a new one.
        memory_mode: one of ``MEMORY_MODES``.
        max_retries: follow-ups after a rejected reply (so at most ``max_retries + 1`` backend calls).
        scene: the scene whose objects the system prompt lists (see :meth:`set_scene`).
    """

    def __init__(self, backend: Backend, config: PlannerConfig = PlannerConfig(), history: History | None = None,
                 memory: CorrectionMemory | None = None, memory_mode: str = "off", max_retries: int = 2,
                 *, scene: Scene) -> None:
        if not isinstance(backend, Backend):
            raise NudgebotError(f"Planner: backend expected a Backend, got {type(backend).__name__}")
        if not isinstance(config, PlannerConfig):
            raise NudgebotError(f"Planner: config expected a PlannerConfig, got {type(config).__name__}")
        if memory_mode not in MEMORY_MODES:
            raise NudgebotError(f"Planner: memory_mode expected one of {', '.join(MEMORY_MODES)}, got {memory_mode!r}")
        if not isinstance(max_retries, int) or isinstance(max_retries, bool) or not 0 <= max_retries <= 10:
            raise NudgebotError(f"Planner: max_retries expected an integer 0–10, got {max_retries!r}")
        if history is not None and not isinstance(history, History):
            raise NudgebotError(f"Planner: history expected a History or None, got {type(history).__name__}")
        if memory is not None and not isinstance(memory, CorrectionMemory):
            raise NudgebotError(f"Planner: memory expected a CorrectionMemory or None, got {type(memory).__name__}")
        self.backend = backend
        self.config = config
        self.history = history
        self.memory = memory if memory is not None else (history.memory if history is not None else CorrectionMemory())
        self.memory_mode = memory_mode
        self.max_retries = max_retries
        # One tuple of messages per interaction, oldest first, at most config.max_interactions - 1.
        self._chat: list[tuple[dict, ...]] = list(history.chat) if history is not None else []
        self._trim()
        self._index = history.interaction_count if history is not None else 0
        self.system = ""
        self._scene_key: tuple | None = None
        self._step_state: PlannerState | None = None  # the state the step under way began in
        self.set_scene(scene)

    # ------------------------------------------------------------ chat

    @property
    def chat(self) -> tuple[tuple[dict, ...], ...]:
        """The kept interactions' messages, oldest first."""
        return tuple(self._chat)

    @property
    def messages(self) -> tuple[dict, ...]:
        """The kept chat as one message list (what the backend sees before the next prompt)."""
        return tuple(m for interaction in self._chat for m in interaction)

    def _trim(self) -> None:
        room = self.config.max_interactions - 1  # past interactions; the current one is added
        if len(self._chat) > room:
            del self._chat[:len(self._chat) - room // 2]

    def _request(self, current: list[dict], state: PlannerState, hinted: bool) -> PlannerRequest:
        messages = self.messages + tuple(current)
        return PlannerRequest(self.system, messages, tuple(a.reply for a in state.valid_actions), hinted)

    def _push(self, messages: list[dict]) -> None:
        if messages:
            self._chat.append(tuple(messages))
            self._trim()

    # ------------------------------------------------------------ scene

    def set_scene(self, scene: Scene) -> None:
        """Use ``scene``'s objects in the system prompt; a no-op unless names, categories or weights changed."""
        if not isinstance(scene, Scene):
            raise NudgebotError(f"Planner: scene expected a Scene, got {type(scene).__name__}")
        key = tuple((o.name, o.category, o.heavy) for o in scene.objects)
        if key == self._scene_key:
            return
        self._scene_key = key
        self.system = system_prompt(scene)
        self._log({"type": "session", "backend": getattr(self.backend, "name", "backend"),
                   "memory_mode": self.memory_mode, "max_retries": self.max_retries,
                   "max_interactions": self.config.max_interactions, "system": self.system})

    def _log(self, record: dict) -> None:
        if self.history is not None:
            self.history.append({**record, "time": time.time()})

    # ------------------------------------------------------------ decide

    def decide(self, state: PlannerState) -> Decision:
        """The next action for ``state``; never raises for a failing backend (see the module docstring)."""
        if not isinstance(state, PlannerState):
            raise NudgebotError(f"Planner.decide: expected a PlannerState, got {type(state).__name__}")
        start = time.perf_counter()
        remembered, hint, prompt = self._prompt(state)
        if remembered is not None and self.memory_mode == "override":
            return self._from_memory(state, prompt, remembered, start)

        messages: list[dict] = [{"role": "user", "content": prompt}]
        attempts: list[tuple[str, str]] = []
        action: SemanticAction | None = None
        error: str | None = None
        reply = ""
        meta: Any = {}
        finished = getattr(self.backend, "finished", None)
        if not state.valid_actions:
            error, messages = "no valid actions in this state; holding", []
        elif finished:  # a script that ran out: nothing failed, there is nothing more to ask
            error, messages = f"{finished}; holding", []
        calls = self.max_retries + 1 if error is None else 0
        for attempt in range(calls):
            try:
                answer = self.backend.complete(self._request(messages, state, hint is not None))
            except Exception as exc:  # any backend failure (network, model, bug) means hold, not crash
                finished = getattr(self.backend, "finished", None)  # a script that ran out during retries
                # scrub: a client's message may quote a key, and the error is shown and logged
                error = f"{finished} before a valid reply; holding" if finished else scrub(
                    f"backend {getattr(self.backend, 'name', 'backend')!r} failed: {type(exc).__name__}: {exc}")
                messages.pop()  # the unanswered user message: keep the chat alternating
                break
            reply = getattr(answer, "text", None)
            meta = _json_safe(getattr(answer, "meta", {}))
            if not isinstance(reply, str):
                reason = f"the backend returned {type(reply).__name__}, expected text"
                reply = ""
            else:
                result = parse_reply(reply, state.valid_actions)
                reason = result.reason
                action = result.action
            messages.append({"role": "assistant", "content": reply})
            attempts.append((reply, reason))
            if action is not None:
                break
            if attempt < self.max_retries:
                messages.append({"role": "user", "content": retry_message(reason, state)})
        if action is None and error is None:
            error = f"no valid action after {len(attempts)} attempt(s): {attempts[-1][1]}; holding"
        self._push(messages)
        return self._finish(state, prompt, messages, action, reply, attempts, error, "llm", meta, start,
                            hint is not None)

    @property
    def prefetches(self) -> bool:
        """Whether the backend does anything with :meth:`prefetch` (one that keeps the default no-op
        does not: a session then skips working out the states it would prefetch)."""
        return type(self.backend).prefetch is not Backend.prefetch

    def prefetch(self, state: PlannerState) -> None:
        """Let the backend start on the request ``decide(state)`` would send — e.g. for the state the
        running action is expected to end in, while the robot executes it. Never raises, changes no
        history; a no-op for backends without prefetch, for a remembered override, or no valid action."""
        if not isinstance(state, PlannerState) or not state.valid_actions:
            return
        remembered, hint, prompt = self._prompt(state)
        if remembered is not None and self.memory_mode == "override":
            return
        try:
            self.backend.prefetch(self._request([{"role": "user", "content": prompt}], state, hint is not None))
        except Exception:  # a hint for speed only: the decision itself reports any backend problem
            pass

    def _prompt(self, state: PlannerState) -> tuple[Correction | None, str | None, str]:
        """(the remembered correction for ``state`` or None, its hint sentence or None, the user prompt)."""
        remembered = self.memory.entry(state) if self.memory_mode != "off" else None
        hint = (hint_sentence(state, remembered.corrected_to, remembered.accepted)
                if remembered is not None and self.memory_mode == "hint" else None)
        return remembered, hint, user_prompt(state, hint)

    def _from_memory(self, state: PlannerState, prompt: str, remembered: Correction, start: float) -> Decision:
        action = remembered.corrected_to
        what = (f"the robot did {action.text} and the human let it run" if remembered.accepted
                else f"the human corrected the robot to {action.text}")
        reply = (f"{action.reply}\nReasoning: Last time in this same situation ({remembered.situation.text}) "
                 f"{what}, so the robot does that.")
        messages = [{"role": "user", "content": prompt}, {"role": "assistant", "content": reply}]
        self._push(messages)
        return self._finish(state, prompt, messages, action, reply, [], None, "memory", {}, start)

    def _finish(self, state: PlannerState, prompt: str, messages: list[dict], action: SemanticAction | None,
                reply: str, attempts: list[tuple[str, str]], error: str | None, source: str, meta: Any,
                start: float, hinted: bool = False) -> Decision:
        index = self._index
        self._index += 1
        record = {"type": "interaction", "index": index, "backend": getattr(self.backend, "name", "backend"),
                  "memory_mode": self.memory_mode, "source": source, "hinted": hinted, "state": state.to_dict(),
                  "prompt": prompt,
                  "messages": messages, "reply": reply, "action": None if action is None else action.text,
                  "attempts": [list(a) for a in attempts], "error": error, "meta": meta,
                  "latency_s": time.perf_counter() - start}
        try:
            self._log(record)  # durable before the robot can act on the action
        except NudgebotError as exc:
            action, error = None, f"{exc}; holding"
        return Decision(action, reply, prompt, attempts, time.perf_counter() - start, error, source, hinted,
                        _scores(meta))

    # ------------------------------------------------------------ feedback

    def record_outcome(self, state: PlannerState, action: SemanticAction, outcome: str,
                       accepted: bool = False) -> None:
        """Log how ``action`` (decided in ``state``) ended; a remembered action that failed there is forgotten.
        ``accepted``: it succeeded and the person let it run (no correction): remembered for the situation."""
        if not isinstance(action, SemanticAction):
            raise NudgebotError(f"record_outcome: action expected a SemanticAction, got {type(action).__name__}")
        if outcome not in OUTCOMES:
            raise NudgebotError(f"record_outcome: outcome expected one of {', '.join(OUTCOMES)}, got {outcome!r}")
        if not isinstance(accepted, bool) or (accepted and outcome != "succeeded"):
            raise NudgebotError(f"record_outcome: accepted expected true only with succeeded, got {accepted!r} "
                                f"with {outcome!r}")
        step_start = self._step_start(state)
        for decided_in in (state,) if step_start is None else (state, step_start):
            if outcome == "failed":
                self.memory.forget(decided_in, action)
            elif accepted:
                self.memory.accept(decided_in, action)
            self._log({"type": "outcome", "situation": Situation.of(decided_in).to_record(), "action": action.text,
                       "outcome": outcome, "accepted": accepted})

    def _step_start(self, state: PlannerState) -> PlannerState | None:
        """The state the step under way began in, if ``state`` follows failed tries of it (a failed action
        changes nothing in the world, so the step whose tries failed is still the one to do), else None.
        What ends such a step is remembered for its first state too, where the next episode meets it."""
        if state.last_outcome != "failed":
            self._step_state = state
            return None
        start = self._step_state
        return None if start is None or Situation.of(start) == Situation.of(state) else start

    def record_correction(self, state: PlannerState, corrected_from: SemanticAction | None,
                          corrected_to: SemanticAction) -> Correction:
        """Remember that in ``state`` the person corrected ``corrected_from`` to ``corrected_to``, and log it."""
        correction = self.memory.remember(state, corrected_from, corrected_to)
        self._log({"type": "correction", **correction.to_record(), "state": state.to_dict()})
        step_start = self._step_start(state)
        if step_start is not None and corrected_from != corrected_to:
            at_start = self.memory.remember(step_start, corrected_from, corrected_to)
            self._log({"type": "correction", **at_start.to_record(), "state": step_start.to_dict()})
        return correction

    def __repr__(self) -> str:
        return (f"Planner(backend={getattr(self.backend, 'name', 'backend')!r}, memory_mode={self.memory_mode!r}, "
                f"{len(self._chat)} interactions kept)")
