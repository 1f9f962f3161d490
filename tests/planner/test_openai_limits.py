"""OpenAIBackend's limits against a real local HTTP peer: ``timeout_s`` bounds the whole decision,
retries and follow-ups included, and the key never reaches a message while the prose around it stays."""

from __future__ import annotations

import time

import pytest

from http_peer import Peer, completion
from nudgebot.errors import NudgebotError
from nudgebot.planner.backends.base import PlannerRequest
from nudgebot.planner.backends.openai_backend import OpenAIBackend, redact

CHOICES = ("# Place ; on the stove &", "# Place ; on the counter &")
REQUEST = PlannerRequest(system="Pick one action.", messages=({"role": "user", "content": "Where?"},),
                         choices=CHOICES)
FAILED = {"error": {"message": "internal error: expected a model"}}


@pytest.fixture
def key_env(monkeypatch):
    def set_key(value: str | None) -> str:
        if value is None:
            monkeypatch.delenv("NUDGEBOT_TEST_LIMITS_KEY", raising=False)
        else:
            monkeypatch.setenv("NUDGEBOT_TEST_LIMITS_KEY", value)
        return "NUDGEBOT_TEST_LIMITS_KEY"
    return set_key


def timed(call) -> tuple[float, BaseException | None]:
    start = time.monotonic()
    try:
        call()
    except NudgebotError as error:
        return time.monotonic() - start, error
    return time.monotonic() - start, None


def test_a_server_that_never_answers_takes_timeout_s_not_a_multiple(key_env):
    with Peer([(200, completion("# Place ; on the stove &"), 30.0)]) as peer:
        backend = OpenAIBackend(model="m", base_url=peer.url, api_key_env=key_env(None), timeout_s=1.0,
                                max_retries=2, structured="none")
        elapsed, error = timed(lambda: backend.complete(REQUEST))
        backend.close()
    assert "did not answer within 1 s" in str(error)
    assert 0.9 <= elapsed < 1.9, elapsed  # the client's own retries used to make it 3 s and more
    assert peer.requests == 1


def test_retries_on_500_stay_within_timeout_s(key_env):
    with Peer([(500, FAILED, 0.0)]) as peer:
        backend = OpenAIBackend(model="m", base_url=peer.url, api_key_env=key_env(None), timeout_s=2.0,
                                max_retries=10, structured="none")
        elapsed, error = timed(lambda: backend.complete(REQUEST))
        backend.close()
    assert "answered HTTP 500" in str(error) and elapsed < 2.5, (elapsed, error)
    assert 2 <= peer.requests <= 3  # asked again after 0.5 s and 1 s; no time is left for a wait of 2 s


def test_a_follow_up_of_a_rejected_reply_shares_the_decision_deadline(key_env):
    with Peer([(200, completion("# Juggle ; pot &"), 0.0), (200, completion("# Place ; on the stove &"), 30.0)]) as peer:
        backend = OpenAIBackend(model="m", base_url=peer.url, api_key_env=key_env(None), timeout_s=2.0,
                                max_retries=0, structured="none")
        first = backend.complete(REQUEST)
        time.sleep(1.5)
        follow_up = REQUEST._replace(messages=REQUEST.messages + (
            {"role": "assistant", "content": first.text}, {"role": "user", "content": "Not valid; choose again."}))
        elapsed, error = timed(lambda: backend.complete(follow_up))
        assert "did not answer within 2 s" in str(error) and elapsed < 1.2, (elapsed, error)
        elapsed, error = timed(lambda: backend.complete(REQUEST))  # a new decision gets its own time
        backend.close()
    assert "did not answer" in str(error) and elapsed >= 1.9, elapsed


@pytest.mark.parametrize("text, secret, shown", [
    ("expected", "x", "expected"),
    ("the key x was rejected", "x", "the key *** was rejected"),
    ("x", "x", "***"),
    ("key=x.", "x", "key=***."),
    ("x-request-id: 7; ex-x", "x", "x-request-id: 7; ex-x"),
    ("Incorrect API key provided: abc123. expected abc1234", "abc123", "Incorrect API key provided: ***. expected abc1234"),
    ("token sk-0123456789abcdefXYZ inside:Bearersk-0123456789abcdefXYZ!", "sk-0123456789abcdefXYZ",
     "token *** inside:Bearer***!"),
    ("nothing to hide", "", "nothing to hide"),
])
def test_redaction_takes_the_key_out_and_leaves_the_prose(text, secret, shown):
    assert redact(text, secret) == shown


def test_a_one_letter_key_is_never_printed_and_expected_stays_expected(key_env):
    body = {"error": {"message": "expected a model; your key x is not valid"}}
    with Peer([(500, body, 0.0)]) as peer:
        backend = OpenAIBackend(model="m", base_url=peer.url, api_key_env=key_env("x"), timeout_s=2.0,
                                max_retries=0, structured="none")
        with pytest.raises(NudgebotError) as info:
            backend.complete(REQUEST)
        backend.close()
    message = str(info.value)
    assert "expected a model" in message and "your key *** is not valid" in message and " x " not in message


@pytest.mark.parametrize("status, body, match", [
    (200, b"<html>not json</html>", "answered something that is not a chat completion"),
    (200, {"unexpected": True}, r"answered without a reply \(no choices\)"),
    (401, {"error": {"message": "bad key"}}, r"rejected the API key \(HTTP 401\)"),
])
def test_garbage_and_refusals_are_one_nudgebot_error(key_env, status, body, match):
    with Peer([(status, body, 0.0)]) as peer:
        backend = OpenAIBackend(model="m", base_url=peer.url, api_key_env=key_env(None), timeout_s=2.0,
                                max_retries=0, structured="none")
        with pytest.raises(NudgebotError, match=match) as info:
            backend.complete(REQUEST)
        backend.close()
    assert "\n" not in str(info.value)
