"""A planner backend for any OpenAI-compatible chat server.

OpenAI itself, vLLM, Ollama and llama.cpp's servers all speak the chat
completions API; they differ in how (and whether) they constrain the reply.
``structured`` picks the way:

- ``"json_schema"``: OpenAI's structured outputs, a strict JSON schema whose
  ``action`` is an enum of the valid replies (OpenAI, vLLM, Ollama, llama.cpp's
  C++ server);
- ``"json_object"``: ``{"type": "json_object", "schema": ...}``, the form
  llama-cpp-python's server turns into a grammar;
- ``"none"``: plain text, parsed by the planner;
- ``"auto"``: try those in that order, falling back when the server rejects
  the request format (HTTP 400 / 422), and keep the first that worked.

A JSON reply is turned back into the reply form ``reasoning\\n# Verb ; item &``.
The API key is read from an environment variable and never appears in a
message, in ``meta`` or in a log line written here.
"""

from __future__ import annotations

import json
import os
import re
import time
from typing import Any
from urllib.parse import urlsplit, urlunsplit

from nudgebot.errors import NudgebotError
from nudgebot.planner.backends.base import Backend, BackendReply, PlannerRequest
from nudgebot.planner.backends.options import (
    check_api_key_env,
    check_base_url,
    check_count,
    check_model,
    check_number,
    check_timeout_s,
)

STRUCTURED_MODES = ("auto", "json_schema", "json_object", "none")
_AUTO_ORDER = ("json_schema", "json_object", "none")
# Statuses by which servers say "I do not understand this response_format".
_UNSUPPORTED_STATUSES = (400, 404, 415, 422, 501)
_PLACEHOLDER_KEY = "not-needed"   # local servers ignore the key but the client wants one
_SUBSTRING_REDACTION = 16         # characters: a secret this long is redacted even inside a word
_DEFAULT_URL = "https://api.openai.com/v1"
_JSON_HINT = ('\n\nAnswer with a JSON object {"reasoning": "<one or two sentences>", '
              '"action": "<exactly one of the available actions, in the form # Verb ; item &>"}.')


class OpenAIBackend(Backend):
    """Chat completions through the official ``openai`` client.

    Args:
        model: model name the server knows (``gpt-4o``; for llama.cpp any string).
        base_url: server root such as ``http://127.0.0.1:8080/v1``; None = OpenAI.
        api_key_env: environment variable holding the key. When it is unset and
            ``base_url`` is given, a placeholder key is sent (local servers need none).
        timeout_s: the whole time one decision may take, s: every request of a ``complete`` call (retries,
            format fallbacks, the follow-up for a cut reply) and of the planner's follow-ups after a
            rejected reply share it.
        max_retries: retries on a lost connection and on 408/409/429/5xx, within ``timeout_s``.
        structured: one of ``STRUCTURED_MODES`` (see the module docstring).
        temperature: sampling temperature; 0 for repeatable decisions.
        max_tokens: reply length bound (small local models can ramble). A JSON reply cut off
            in its reasoning is followed by one request for the action alone.
    """

    name = "openai"

    def __init__(self, model: str = "gpt-4o", base_url: str | None = None,
                 api_key_env: str = "OPENAI_API_KEY", timeout_s: float = 30.0,
                 max_retries: int = 2, structured: str = "auto",
                 temperature: float = 0.0, max_tokens: int = 200) -> None:
        where = "openai backend"
        if not isinstance(structured, str) or structured not in STRUCTURED_MODES:
            raise NudgebotError(f"{where}: structured expected one of {', '.join(STRUCTURED_MODES)}, "
                                f"got {structured!r}")
        check_model(model, f"{where}: model")
        if base_url is not None:
            check_base_url(base_url, f"{where}: base_url")
        check_api_key_env(api_key_env, f"{where}: api_key_env")
        timeout_s = check_timeout_s(timeout_s, f"{where}: timeout_s")
        max_retries = check_count(max_retries, f"{where}: max_retries", 0)
        max_tokens = check_count(max_tokens, f"{where}: max_tokens", 1)
        temperature = check_number(temperature, f"{where}: temperature", 0.0, 2.0)
        try:
            import openai
        except ImportError as error:
            raise NudgebotError("the OpenAI backend needs the 'openai' package: "
                                "pip install openai") from error
        self._openai = openai
        key = os.environ.get(api_key_env, "")
        if not key:
            if base_url is None:
                raise NudgebotError(f"no API key: set {api_key_env} or pass --base-url "
                                    "for a local OpenAI-compatible server")
            key = _PLACEHOLDER_KEY
        self._secret = key
        self.model = model
        self.base_url = base_url
        self.url = self._redact(_without_credentials(base_url or _DEFAULT_URL))   # safe to print
        self.structured = structured
        self.temperature = float(temperature)
        self.max_tokens = int(max_tokens)
        self.timeout_s = float(timeout_s)
        self.max_retries = int(max_retries)
        self._working_mode: str | None = None if structured == "auto" else structured
        self.replies = 0       # answers received: a connection error after one means the server went away
        # (messages sent, reply text, deadline) of the last request: a follow-up shares its deadline
        self._last: tuple[tuple, str, float] | None = None
        # the client's own retries would multiply the timeout: ours stop at the decision's deadline
        self._client = openai.OpenAI(base_url=base_url, api_key=key, timeout=self.timeout_s, max_retries=0)

    # -- Backend -----------------------------------------------------------

    def complete(self, request: PlannerRequest) -> BackendReply:
        if self._client is None:
            raise NudgebotError("this OpenAI backend is closed; create a new one")
        start = time.perf_counter()
        deadline = self._deadline(request)
        modes = (self._working_mode,) if self._working_mode else _AUTO_ORDER
        if not request.choices:          # nothing to restrict the reply to
            modes = ("none",)
        tried: list[str] = []
        for mode in modes:
            try:
                response = self._call(request, mode, deadline)
            except self._openai.APIStatusError as error:
                if (self.structured == "auto" and self._working_mode is None
                        and _rejects_format(error) and mode != "none"):
                    tried.append(f"{mode}: HTTP {error.status_code}")
                    continue
                raise self._status_error(error) from None
            if request.choices and self.structured == "auto":
                self._working_mode = mode           # remember what the server accepts
            self.replies += 1
            cut = None
            if mode != "none" and _finish_reason(response) == "length" \
                    and not _json_to_reply(_content(response))[1]:
                # max_tokens ended the reasoning before the action: ask for the action alone
                cut = _content(response)
                try:
                    response = self._call(request, mode, deadline, action_only=True)
                except self._openai.APIStatusError as error:
                    raise self._status_error(error) from None
                self.replies += 1
            reply = self._reply(response, mode, tried, time.perf_counter() - start, cut)
            self._last = (tuple(request.messages), reply.text, deadline)
            return reply
        raise NudgebotError(f"the planner server at {self.url} accepted no request format "
                            f"({'; '.join(tried)})")

    def close(self) -> None:
        if self._client is not None:
            self._client.close()
            self._client = None

    # -- helpers -----------------------------------------------------------

    def _deadline(self, request: PlannerRequest) -> float:
        """When the decision ``request`` belongs to must be over (time.monotonic() s): ``timeout_s``
        from now, or the previous request's deadline when this one follows it up (the planner's retry
        after a rejected reply: the same chat, that reply, and one more user message)."""
        last = self._last
        messages = tuple(request.messages)
        if (last is not None and len(messages) >= 2 and messages[:-2] == last[0]
                and messages[-2] == {"role": "assistant", "content": last[1]}):
            return last[2]
        return time.monotonic() + self.timeout_s

    def _call(self, request: PlannerRequest, mode: str, deadline: float, action_only: bool = False) -> Any:
        """One request, retried on a lost connection, 429 or 5xx (up to ``max_retries`` times) while
        ``deadline`` allows; transport and server failures become NudgebotError, HTTP statuses pass
        through."""
        for attempt in range(self.max_retries + 1):
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise self._timeout_error()
            try:
                response = self._create(request, mode, action_only, remaining)
                if not isinstance(getattr(response, "choices", None), list) or not response.choices:
                    raise NudgebotError(f"the planner server at {self.url} answered without a reply "
                                        "(no choices): expected a chat completion")
                return response
            except ValueError as error:  # a body that is no chat completion (not JSON, not its fields)
                raise NudgebotError(f"the planner server at {self.url} answered something that is not a chat "
                                    f"completion: {self._redact(_describe(error))}") from None
            except self._openai.APIStatusError as error:
                if not (_retryable(error) and self._backoff(attempt, deadline)):
                    raise
            except self._openai.APITimeoutError:
                raise self._timeout_error() from None
            except self._openai.APIConnectionError as error:
                if not self._backoff(attempt, deadline):
                    raise self._connection_error(error) from None
            except self._openai.OpenAIError as error:
                raise NudgebotError(f"the planner server at {self.url} failed: "
                                    f"{self._redact(_describe(error))}") from None
        raise AssertionError("unreachable: the last attempt raises or returns")

    def _backoff(self, attempt: int, deadline: float) -> bool:
        """Wait before retry ``attempt + 1`` and return True, or return False if there is none left or
        the wait would leave no time for it."""
        wait = min(0.5 * 2 ** attempt, 4.0)
        if attempt >= self.max_retries or time.monotonic() + wait >= deadline:
            return False
        time.sleep(wait)
        return True

    def _create(self, request: PlannerRequest, mode: str, action_only: bool, timeout_s: float) -> Any:
        system = request.system + (_JSON_HINT if mode != "none" else "")
        kwargs: dict[str, Any] = {
            "model": self.model,
            "messages": [{"role": "system", "content": system}, *map(dict, request.messages)],
            "temperature": self.temperature,
        }
        # OpenAI's newer models reject max_tokens; local servers only know max_tokens.
        # the action alone must fit whatever bound cut the reasoning: a token is at least one character
        tokens = max(self.max_tokens, 32 + max(map(len, request.choices))) if action_only else self.max_tokens
        kwargs["max_tokens" if self.base_url else "max_completion_tokens"] = tokens
        schema = action_schema(request.choices, reasoning=not action_only)
        if mode == "json_schema":
            kwargs["response_format"] = {"type": "json_schema", "json_schema": {
                "name": "semantic_action", "strict": True, "schema": schema}}
        elif mode == "json_object":
            kwargs["response_format"] = {"type": "json_object", "schema": schema}
        return self._client.chat.completions.create(**kwargs, timeout=timeout_s)

    def _reply(self, response: Any, mode: str, tried: list[str], latency_s: float,
               cut: str | None) -> BackendReply:
        choice = response.choices[0] if response.choices else None
        content = _content(response)
        text, parsed = (_json_to_reply(content) if mode != "none" else (content, False))
        if cut is not None and parsed:
            reasoning = _partial_reasoning(cut)
            text = f"{reasoning}\n{text}" if reasoning else text
        usage = getattr(response, "usage", None)
        meta: dict[str, Any] = {
            "model": getattr(response, "model", None) or self.model,
            "server": self.url,
            "structured": mode,
            "json_parsed": parsed,
            "finish_reason": getattr(choice, "finish_reason", None),
            "prompt_tokens": getattr(usage, "prompt_tokens", None),
            "completion_tokens": getattr(usage, "completion_tokens", None),
        }
        if cut is not None:
            meta["reasoning_cut_at_max_tokens"] = True
        if tried:
            meta["fallbacks"] = tried
        return BackendReply(text=text, latency_s=latency_s, meta=meta)

    def _timeout_error(self) -> NudgebotError:
        return NudgebotError(f"the planner server at {self.url} did not answer within "
                             f"{self.timeout_s:g} s (pass a longer timeout for a slow server)")

    def _connection_error(self, error: Any) -> NudgebotError:
        cause = self._redact(_describe(error))
        if self.replies:
            return NudgebotError(f"the planner server at {self.url} went away after {self.replies} "
                                 f"answer(s) (it may have crashed or been stopped): {cause}")
        return NudgebotError(f"cannot reach the planner server at {self.url}: {cause}")

    def _status_error(self, error: Any) -> NudgebotError:
        status = error.status_code
        if status in (401, 403):
            return NudgebotError(f"the planner server at {self.url} rejected the API key "
                                 f"(HTTP {status}); check the key's environment variable")
        return NudgebotError(f"the planner server at {self.url} answered HTTP {status}: "
                             f"{self._redact(_describe(error))}")

    def _redact(self, text: str) -> str:
        return redact(text, self._secret if self._secret != _PLACEHOLDER_KEY else "")

    def __repr__(self) -> str:   # no key here either
        return (f"OpenAIBackend(model={self.model!r}, url={self.url!r}, "
                f"structured={self.structured!r})")


def action_schema(choices: tuple[str, ...], reasoning: bool = True) -> dict[str, Any]:
    """JSON schema of ``{"reasoning": str, "action": one of choices}``, reasoning first
    (or of ``{"action": ...}`` alone with ``reasoning=False``).

    Only flat constructs: grammar-based servers (llama.cpp) expand a string's
    ``maxLength`` into that many nested optional characters and refuse deep
    grammars, so the reasoning is bounded by ``max_tokens`` instead. The enum of
    valid actions is one flat alternation however long the list.
    """
    properties: dict[str, Any] = {"reasoning": {"type": "string"}} if reasoning else {}
    properties["action"] = {"type": "string", "enum": list(dict.fromkeys(choices))}
    return {"type": "object", "properties": properties, "required": list(properties),
            "additionalProperties": False}


def _content(response: Any) -> str:
    choice = response.choices[0] if response.choices else None
    return (choice.message.content if choice is not None else None) or ""


def _finish_reason(response: Any) -> str | None:
    choice = response.choices[0] if response.choices else None
    return getattr(choice, "finish_reason", None)


def _partial_reasoning(cut: str) -> str:
    """The reasoning text of a JSON reply cut off inside its reasoning string ("" if none is there)."""
    match = re.search(r'"reasoning"\s*:\s*"((?:[^"\\]|\\.)*)', cut)
    if match is None:
        return ""
    try:
        text = json.loads(f'"{match.group(1).rstrip(chr(92))}"')
    except ValueError:
        text = match.group(1)
    return " ".join(text.split())


def _json_to_reply(content: str) -> tuple[str, bool]:
    """``{"reasoning": r, "action": a}`` → ``"r\\na"``; anything else is returned as is."""
    try:
        data = json.loads(content)
    except ValueError:
        return content, False
    if not isinstance(data, dict) or not isinstance(data.get("action"), str):
        return content, False
    reasoning = data.get("reasoning")
    reasoning = " ".join(reasoning.split()) if isinstance(reasoning, str) else ""
    action = data["action"].strip()
    return (f"{reasoning}\n{action}" if reasoning else action), True


def _describe(error: BaseException) -> str:
    """The error and its cause in one line (the client wraps httpx errors)."""
    parts = [str(error) or type(error).__name__]
    cause = error.__cause__
    if cause is not None and str(cause) and str(cause) not in parts[0]:
        parts.append(str(cause))
    return " ".join(" — ".join(parts).split())


def redact(text: str, secret: str) -> str:
    """``text`` with ``secret`` replaced by ``***`` wherever it stands as a token of its own (not inside
    a longer word: with the key ``x``, "expected" stays as it is), and, for a secret of
    ``_SUBSTRING_REDACTION`` characters or more, which no prose contains by chance, wherever it occurs."""
    if not secret:
        return text
    if len(secret) >= _SUBSTRING_REDACTION:
        return text.replace(secret, "***")
    return re.sub(rf"(?<![\w-]){re.escape(secret)}(?![\w-])", "***", text)


def _retryable(error: Any) -> bool:
    """A status worth asking again (the server was busy or failed), unless it rejects the request format."""
    status = getattr(error, "status_code", None)
    return (status in (408, 409, 429) or (isinstance(status, int) and status >= 500)) and not _rejects_format(error)


def _rejects_format(error: Any) -> bool:
    """Whether a server's error says it does not take this ``response_format``.

    Servers answer 400/422 and the like; llama-cpp-python's server answers 500 with a
    validation message naming the field.
    """
    status = getattr(error, "status_code", None)
    return status in _UNSUPPORTED_STATUSES or (status == 500 and "response_format" in str(error))


def _without_credentials(url: str) -> str:
    """Drop ``user:password@`` from a URL so it can be shown."""
    parts = urlsplit(url)
    if parts.username is None and parts.password is None:
        return url
    host = parts.hostname or ""
    if parts.port is not None:
        host = f"{host}:{parts.port}"
    return urlunsplit((parts.scheme, host, parts.path, parts.query, parts.fragment))
