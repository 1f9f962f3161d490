"""The planner: valid actions only, bounded retries, hold on failure, memory modes, history cap."""

from __future__ import annotations

import json

import pytest

from nudgebot.errors import NudgebotError
from nudgebot.planner.backends import BACKEND_NAMES, create
from nudgebot.planner.backends.base import Backend, BackendReply, PlannerRequest
from nudgebot.planner.backends.scripted import ScriptedBackend
from nudgebot.planner.history import History
from nudgebot.planner.planner import Planner, PlannerConfig
from nudgebot.planner.prompts import PlannerState
from nudgebot.task.actions import SemanticAction
from nudgebot.task.scene import kitchen

SCENE = kitchen().with_holdings(robot="cooking pot")
STATE = PlannerState.from_scene(SCENE)
STOVE = SemanticAction.parse_text("place 'on the stove'")
COUNTER = SemanticAction.parse_text("place 'on the counter'")


class UnreachableBackend(Backend):
    """Stands in for the network, not for a nudgebot part: every call fails like a dead server."""

    name = "unreachable"

    def __init__(self, error: Exception) -> None:
        self.error = error
        self.calls = 0

    def complete(self, request: PlannerRequest) -> BackendReply:
        self.calls += 1
        raise self.error


class OddBackend(Backend):
    """A misbehaving third-party backend: returns a non-text reply and secrets in meta."""

    name = "odd"

    def __init__(self, text, meta) -> None:
        self.text, self.meta = text, meta

    def complete(self, request: PlannerRequest) -> BackendReply:
        return BackendReply(self.text, 0.0, self.meta)


def planner(replies, **kwargs) -> tuple[Planner, ScriptedBackend]:
    backend = ScriptedBackend(replies)
    return Planner(backend, scene=SCENE, **kwargs), backend


def test_valid_reply_is_taken_first_time():
    p, backend = planner(["Reasoning: heat the pot.\n# Place ; on the stove &"])
    decision = p.decide(STATE)
    assert decision.action == STOVE and decision.error is None and decision.source == "llm"
    assert len(decision.attempts) == 1 and decision.attempts[0][1] == "ok"
    request = backend.requests[0]
    assert request.choices == tuple(a.reply for a in STATE.valid_actions)
    assert request.messages[-1] == {"role": "user", "content": decision.prompt}
    assert "'cooking pot'" in request.system and "ChefBot" in request.system


def test_rejected_reply_is_retried_with_what_was_wrong():
    p, backend = planner(["# Place ; on the fridge &", "# Place ; on the stove &"])
    decision = p.decide(STATE)
    assert decision.action == STOVE
    assert [reason.startswith("ok") for _, reason in decision.attempts] == [False, True]
    retry = backend.requests[1].messages[-1]
    assert retry["role"] == "user"
    assert "no available action on 'on the fridge'" in retry["content"]
    assert "place 'on the stove'" in retry["content"]
    assert [m["role"] for m in p.messages] == ["user", "assistant", "user", "assistant"]


def test_gives_up_after_max_retries_and_holds():
    p, backend = planner(["nonsense"] * 5, max_retries=2)
    decision = p.decide(STATE)
    assert decision.action is None
    assert "no valid action after 3 attempt(s)" in decision.error and "holding" in decision.error
    assert len(backend.requests) == 3 and backend.remaining == 2


def test_zero_retries_means_one_call():
    p, backend = planner(["nonsense", "# Place ; on the stove &"], max_retries=0)
    assert p.decide(STATE).action is None
    assert len(backend.requests) == 1


@pytest.mark.parametrize("error", [ConnectionError("connection refused"), NudgebotError("model file missing"),
                                   RuntimeError("boom"), TimeoutError("timed out")])
def test_backend_exception_is_an_error_decision(error):
    backend = UnreachableBackend(error)
    p = Planner(backend, scene=SCENE)
    decision = p.decide(STATE)
    assert decision.action is None and backend.calls == 1
    assert type(error).__name__ in decision.error and str(error) in decision.error
    assert p.messages == ()  # no unanswered user message left in the chat


def test_backend_exception_during_retry_keeps_chat_alternating():
    p, backend = planner(["nonsense"])  # the retry finds the script exhausted
    decision = p.decide(STATE)
    assert decision.action is None and "no replies left" in decision.error
    assert decision.error == "the script finished: its one reply used, no replies left before a valid reply; holding"
    assert [m["role"] for m in p.messages] == ["user", "assistant"]


def test_a_finished_script_is_not_asked_and_says_it_finished():
    p, backend = planner(["# Place ; on the stove &"])
    assert p.decide(STATE).action == STOVE
    decision = p.decide(STATE)
    assert decision.action is None and len(backend.requests) == 1  # not asked again
    assert decision.error == "the script finished: its one reply used, no replies left; holding"
    assert "failed" not in decision.error
    assert [m["role"] for m in p.messages] == ["user", "assistant"]  # no unanswered prompt in the chat


def test_non_text_reply_is_rejected_not_raised():
    p = Planner(OddBackend(None, {}), scene=SCENE, max_retries=1)
    decision = p.decide(STATE)
    assert decision.action is None
    assert "expected text" in decision.attempts[0][1]


def test_no_valid_actions_holds_without_asking():
    p, backend = planner([])
    decision = p.decide(PlannerState(robot_holding="cooking pot"))
    assert decision.action is None and "no valid actions" in decision.error
    assert backend.requests == []


def _remember(p: Planner) -> None:
    p.record_correction(STATE, COUNTER, STOVE)


def test_memory_off_is_the_paper():
    p, backend = planner(["# Place ; on the counter &"], memory_mode="off")
    _remember(p)
    decision = p.decide(STATE)
    assert decision.action == COUNTER and "Last time" not in decision.prompt
    assert backend.requests[0].hinted is False


def test_memory_hint_adds_the_sentence_and_asks_the_backend():
    p, backend = planner(["# Place ; on the stove &"], memory_mode="hint")
    _remember(p)
    decision = p.decide(STATE)
    assert decision.source == "llm" and decision.action == STOVE
    assert decision.prompt.endswith("the human corrected the robot to: place 'on the stove'. "
                                    "Choose that action: # Place ; on the stove &")
    assert backend.requests[0].messages[-1]["content"] == decision.prompt
    assert backend.requests[0].hinted is True   # the backend may rank a stated correction differently


def test_memory_override_chooses_without_the_backend(tmp_path):
    history = History(tmp_path / "h.jsonl")
    p, backend = planner([], memory_mode="override", history=history)
    _remember(p)
    decision = p.decide(STATE)
    assert decision.action == STOVE and decision.source == "memory" and decision.error is None
    assert backend.requests == []
    assert p.messages[-1]["content"].startswith("# Place ; on the stove &")
    records = [json.loads(line) for line in (tmp_path / "h.jsonl").read_text().splitlines()]
    assert records[-1]["type"] == "interaction" and records[-1]["source"] == "memory"
    # A different situation is not overridden.
    other = PlannerState.from_scene(SCENE.with_holdings(human="cutting board"))
    # (it goes to the backend, whose empty script has finished: no action, and nothing asked of it)
    decision = p.decide(other)
    assert decision.source == "llm" and decision.action is None
    assert decision.error.startswith("the script finished") and backend.requests == []


def test_override_falls_back_to_the_backend_when_the_remembered_action_is_not_valid():
    p, backend = planner(["# Move ; beans &"], memory_mode="override")
    _remember(p)
    restricted = PlannerState(robot_holding="cooking pot", valid_actions=(SemanticAction.parse_text("move 'beans'"),))
    decision = p.decide(restricted)
    assert decision.source == "llm" and decision.action.item == "beans"


def test_failed_remembered_action_is_forgotten():
    p, backend = planner(["# Place ; on the counter &"], memory_mode="override")
    _remember(p)
    p.record_outcome(STATE, STOVE, "failed")
    assert p.decide(STATE).source == "llm"


def test_history_cap_drops_oldest_whole_interactions_in_one_step():
    replies = ["bad", "# Place ; on the stove &"] + ["# Place ; on the counter &"] * 9
    p, backend = planner(replies, config=PlannerConfig(max_interactions=5))
    sizes, first_request = [], []
    for _ in range(10):
        first_request.append(len(backend.requests))
        p.decide(STATE)
        sizes.append(len(p.chat))
    # at most 4 past interactions; past that, down to 2 at once
    assert sizes == [1, 2, 3, 4, 2, 3, 4, 2, 3, 4]
    assert all(interaction[0]["role"] == "user" for interaction in p.chat)
    requests = [r.messages for r in backend.requests]
    assert all(len(r) <= 2 * 4 + 1 + 2 for r in requests)       # a retry adds two messages
    assert [m["role"] for m in requests[-1]] == ["user", "assistant"] * 3 + ["user"]
    # between trims every request extends the previous one (prefix reuse stays possible)
    after_trim = {first_request[i + 1] for i in range(1, len(sizes) - 1) if sizes[i] < sizes[i - 1]}
    assert after_trim == {first_request[5], first_request[8]}
    for k in range(1, len(requests)):
        if k not in after_trim:
            assert requests[k][:len(requests[k - 1])] == requests[k - 1]
    # The first interaction (with its retry) is gone entirely.
    assert all("bad" != m["content"] for m in p.messages)


def test_chat_is_append_only_between_decisions():
    p, backend = planner(["# Place ; on the stove &"] * 3)
    p.decide(STATE)
    first = backend.requests[0].messages
    p.decide(STATE)
    assert backend.requests[1].messages[:len(first)] == first  # the prefix an embedded model can reuse


def test_decision_is_durable_before_decide_returns(tmp_path):
    path = tmp_path / "session.jsonl"
    p, _ = planner(["# Place ; on the stove &"], history=History(path))
    decision = p.decide(STATE)
    records = [json.loads(line) for line in path.read_text().splitlines()]
    assert [r["type"] for r in records] == ["session", "interaction"]
    assert records[1]["action"] == decision.action.text and records[1]["prompt"] == decision.prompt
    assert records[1]["attempts"] == [[decision.reply, "ok"]]


def test_secrets_never_reach_the_history(tmp_path):
    path = tmp_path / "session.jsonl"
    secret = "sk-abcdefghijklmnopqrstuvwxyz123456"
    p = Planner(OddBackend("# Place ; on the stove &", {"api_key": secret, "headers": {"Authorization": "Bearer x"},
                                                        "note": f"key {secret}", "prompt_tokens": 12}),
                scene=SCENE, history=History(path))
    p.decide(STATE)
    failing = Planner(UnreachableBackend(ConnectionError(f"401 for key {secret}")), scene=SCENE,
                      history=History(path))
    error = failing.decide(STATE).error
    assert "401 for key [redacted]" in error and secret not in error
    text = path.read_text()
    assert secret not in text and "Bearer x" not in text
    assert '"prompt_tokens": 12' in text


def test_resume_continues_chat_and_memory(tmp_path):
    path = tmp_path / "session.jsonl"
    p, _ = planner(["# Place ; on the counter &"], history=History(path))
    p.decide(STATE)
    p.record_correction(STATE, COUNTER, STOVE)
    p.history.close()
    resumed = History.resume(path)
    q, backend = planner([], memory_mode="override", history=resumed)
    assert q.messages == p.messages
    assert q.decide(STATE).action == STOVE
    records = [json.loads(line) for line in path.read_text().splitlines()]
    assert [r["index"] for r in records if r["type"] == "interaction"] == [0, 1]


@pytest.mark.parametrize("kwargs, match", [
    ({"memory_mode": "always"}, "off, hint, override"),
    ({"max_retries": -1}, "max_retries"),
    ({"config": "big"}, "PlannerConfig"),
])
def test_planner_validation(kwargs, match):
    with pytest.raises(NudgebotError, match=match):
        Planner(ScriptedBackend([]), scene=SCENE, **kwargs)


def test_config_validation():
    with pytest.raises(NudgebotError, match="max_interactions"):
        PlannerConfig(max_interactions=0)


def test_record_validation():
    p, _ = planner([])
    with pytest.raises(NudgebotError, match="succeeded, failed"):
        p.record_outcome(STATE, STOVE, "meh")
    with pytest.raises(NudgebotError, match="corrected to itself"):
        p.record_correction(STATE, STOVE, STOVE)


# ------------------------------------------------------------------ backends by name

def test_create_scripted_and_unknown_names():
    backend = create("scripted", replies=["# Place ; on the stove &"])
    assert isinstance(backend, ScriptedBackend)
    assert BACKEND_NAMES == ("local", "openai", "scripted")
    with pytest.raises(NudgebotError, match="expected one of: local, openai, scripted"):
        create("gpt")
    with pytest.raises(NudgebotError, match="its options are: replies, repeat_last"):
        create("scripted", replys=[])


def test_scripted_backend_order_exhaustion_and_repeat():
    backend = ScriptedBackend(["a", "b"])
    request = PlannerRequest("s", ({"role": "user", "content": "u"},), ())
    assert backend.finished is None
    assert [backend.complete(request).text for _ in range(2)] == ["a", "b"]
    assert backend.finished == "the script finished: all 2 replies used, no replies left"
    with pytest.raises(NudgebotError, match="no replies left"):
        backend.complete(request)
    repeating = ScriptedBackend(["a", "b"], repeat_last=True)
    assert [repeating.complete(request).text for _ in range(4)] == ["a", "b", "b", "b"]
    assert repeating.finished is None
    assert ScriptedBackend([]).finished == "the script finished: it is empty, no replies left"
    with pytest.raises(NudgebotError, match="at least one reply"):
        ScriptedBackend([], repeat_last=True)
    with pytest.raises(NudgebotError, match="list of strings"):
        ScriptedBackend("abc")
    with pytest.raises(NudgebotError, match=r"replies\[1\]"):
        ScriptedBackend(["a", 3])


def test_a_decision_reads_out_the_backends_scores_and_whether_the_prompt_had_a_hint():
    scores = {"# Place ; on the stove &": -1.5, "# Place ; on the counter &": -0.5, "odd": "not a number"}
    p = Planner(OddBackend("# Place ; on the counter &", {"scores": scores}), scene=SCENE, memory_mode="hint")
    decision = p.decide(STATE)
    assert decision.hinted is False and decision.scores is None   # one score is not a number: none read out
    p = Planner(OddBackend("# Place ; on the counter &", {"scores": {k: v for k, v in scores.items() if k != "odd"}}),
                scene=SCENE, memory_mode="hint")
    assert p.decide(STATE).scores == {"# Place ; on the stove &": -1.5, "# Place ; on the counter &": -0.5}
    _remember(p)
    assert p.decide(STATE).hinted is True
    scripted, _ = planner(["# Place ; on the stove &"])
    decision = scripted.decide(STATE)
    assert decision.scores is None and decision.hinted is False
