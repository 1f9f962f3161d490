"""The viewer's request checks, as pure functions of the headers (the HTTP side is in test_viewer_security.py)."""

from __future__ import annotations

import pytest

from nudgebot.errors import NudgebotError
from nudgebot.viewer.guard import (
    MAX_BODY,
    TOKEN_HEADER,
    Guard,
    allowed_hosts,
    body_length,
    exposure_warning,
    host_allowed,
    is_json,
    listen_address,
    origin_allowed,
    parse_json_object,
    token_matches,
)

HOSTS = allowed_hosts("127.0.0.1", 8765)
TOKEN = "s3cret-token_value"


def page_post(**changes: str | None) -> dict:
    """The headers of a POST from the viewer's own page, with ``changes`` (None removes a header)."""
    headers = {"Host": "127.0.0.1:8765", "Origin": "http://127.0.0.1:8765", "Content-Type": "application/json",
               TOKEN_HEADER: TOKEN}
    for name, value in changes.items():
        name = name.replace("_", "-")
        if value is None:
            headers.pop(name, None)
        else:
            headers[name] = value
    return headers


def test_the_hosts_are_the_bound_address_and_localhost_with_the_port():
    assert HOSTS == {"127.0.0.1:8765", "localhost:8765"}
    assert allowed_hosts("127.0.0.1", 80) == {"127.0.0.1:80", "localhost:80", "127.0.0.1", "localhost"}
    assert host_allowed("LOCALHOST:8765", HOSTS)
    for host in ("evil.example:8765", "127.0.0.1:8766", "127.0.0.1", "localhost", "127.0.0.1:8765.evil.example",
                 "", None):
        assert not host_allowed(host, HOSTS), host


def test_the_origin_must_be_the_viewers_own_and_the_referer_only_stands_in_for_a_missing_one():
    assert origin_allowed("http://127.0.0.1:8765", None, HOSTS)
    assert origin_allowed("http://localhost:8765", None, HOSTS)
    assert origin_allowed(None, "http://127.0.0.1:8765/index.html?x=1", HOSTS)
    for origin in ("http://evil.example", "http://evil.example:8765", "https://127.0.0.1:8765", "null",
                   "http://127.0.0.1:8766", "http://127.0.0.1:8765.evil.example", ""):
        assert not origin_allowed(origin, None, HOSTS), origin
        # a foreign Origin is not rescued by a Referer that looks right
        assert not origin_allowed(origin, "http://127.0.0.1:8765/", HOSTS), origin
    for referer in ("http://evil.example/page", "http://user@127.0.0.1:8765/", "file:///home/me/x.html", ""):
        assert not origin_allowed(None, referer, HOSTS), referer
    assert not origin_allowed(None, None, HOSTS)


def test_only_application_json_is_json():
    assert is_json("application/json")
    assert is_json("Application/JSON; charset=utf-8")
    for value in ("text/plain", "text/plain; application/json", "application/x-www-form-urlencoded",
                  "multipart/form-data", "application/json-seq", "application/jsonx", "", None):
        assert not is_json(value), value


def test_the_token_must_match_exactly():
    assert token_matches(TOKEN, TOKEN)
    for presented in (None, "", TOKEN[:-1], TOKEN + "x", TOKEN.upper(), "é" + TOKEN):
        assert not token_matches(presented, TOKEN), presented


def test_a_post_from_the_page_passes_and_each_missing_check_refuses_it():
    guard = Guard(HOSTS, TOKEN)
    assert guard.refuse_write(page_post()) is None
    assert guard.refuse_write(page_post(Host="localhost:8765", Origin="http://localhost:8765")) is None
    assert guard.refuse_write(page_post(Origin=None, Referer="http://127.0.0.1:8765/")) is None
    refusals = {
        "Host": page_post(Host="evil.example:8765"),
        "no Host": page_post(Host=None),
        "Origin": page_post(Origin="http://evil.example"),
        "no Origin or Referer": page_post(Origin=None),
        "Content-Type": page_post(Content_Type="text/plain"),
        f"no {TOKEN_HEADER}": page_post(**{TOKEN_HEADER: None}),
        f"wrong {TOKEN_HEADER}": page_post(**{TOKEN_HEADER: "guess"}),
    }
    for expected, headers in refusals.items():
        refusal = guard.refuse_write(headers)
        assert refusal is not None and expected in refusal, (expected, refusal)
        assert TOKEN not in refusal


def test_a_read_checks_the_host_only():
    guard = Guard(HOSTS, TOKEN)
    assert guard.refuse_read({"Host": "127.0.0.1:8765"}) is None
    assert guard.refuse_read({"Host": "localhost:8765", "Origin": "http://evil.example"}) is None
    refusal = guard.refuse_read({"Host": "rebound.evil.example:8765"})
    assert refusal is not None and "'rebound.evil.example:8765'" in refusal and "127.0.0.1:8765" in refusal
    assert guard.refuse_read({}) is not None


def test_each_guard_has_its_own_unguessable_token_kept_out_of_its_repr():
    first, second = Guard.for_address("127.0.0.1", 8765), Guard.for_address("127.0.0.1", 8765)
    assert first.token != second.token and len(first.token) >= 40
    assert first.token not in repr(first)


def test_the_body_length_is_bounded_and_must_be_a_number():
    assert body_length({}) == 0
    assert body_length({"Content-Length": "12"}) == 12
    assert body_length({"Content-Length": str(MAX_BODY)}) == MAX_BODY
    with pytest.raises(NudgebotError, match="too large"):
        body_length({"Content-Length": str(MAX_BODY + 1)})
    for value in ("-1", "12abc", "1e3", "0x10", "²"):
        with pytest.raises(NudgebotError, match="Content-Length"):
            body_length({"Content-Length": value})
    with pytest.raises(NudgebotError, match="Transfer-Encoding"):
        body_length({"Transfer-Encoding": "chunked"})


def test_the_body_must_be_a_json_object():
    assert parse_json_object(b"") == {}
    assert parse_json_object(b'{"target": [0.1, 0.2, 0.3]}') == {"target": [0.1, 0.2, 0.3]}
    for raw in (b"{", b"target=1", b"\xff\xfe", b"[" * MAX_BODY):
        with pytest.raises(NudgebotError, match="expected JSON"):
            parse_json_object(raw)
    with pytest.raises(NudgebotError, match="JSON object"):
        parse_json_object(b"[1, 2]")


def test_the_listen_address_is_one_ipv4_interface_never_a_wildcard():
    assert listen_address("127.0.0.1") == "127.0.0.1"
    assert listen_address("127.0.0.2") == "127.0.0.2"
    assert listen_address("localhost").startswith("127.")
    for wildcard in ("0.0.0.0", "0"):
        with pytest.raises(NudgebotError, match="wildcard"):
            listen_address(wildcard)
    for bad in ("::1", "no such host .invalid", ""):
        with pytest.raises(NudgebotError, match="--host"):
            listen_address(bad)


def test_only_an_address_off_loopback_is_warned_about():
    assert exposure_warning("127.0.0.1") is None
    assert exposure_warning("127.0.0.2") is None
    warning = exposure_warning("192.168.1.20")
    assert warning is not None and "192.168.1.20" in warning and "move the robot" in warning


@pytest.mark.parametrize("headers, refused", [
    ({"Host": "127.0.0.1:8765"}, False),                                                    # a script, curl
    ({"Host": "localhost:8765", "Sec-Fetch-Site": "same-origin"}, False),                   # the page's EventSource
    ({"Host": "127.0.0.1:8765", "Sec-Fetch-Site": "none"}, False),                          # typed into the address bar
    ({"Host": "127.0.0.1:8765", "Origin": "http://127.0.0.1:8765", "Sec-Fetch-Site": "same-origin"}, False),
    ({"Host": "127.0.0.1:8765", "Origin": "http://evil.example"}, True),                   # another site's EventSource
    ({"Host": "127.0.0.1:8765", "Origin": "null"}, True),
    ({"Host": "127.0.0.1:8765", "Sec-Fetch-Site": "cross-site"}, True),                     # a no-cors fetch, a <script>
    ({"Host": "127.0.0.1:8765", "Sec-Fetch-Site": "same-site"}, True),                      # another port of this machine
    ({"Host": "rebound.test:8765", "Sec-Fetch-Site": "same-origin"}, True),                 # DNS rebinding
])
def test_the_runs_data_is_read_only_by_the_viewers_own_page(headers, refused):
    guard = Guard.for_address("127.0.0.1", 8765, TOKEN)
    reason = guard.refuse_data(headers)
    assert (reason is not None) == refused, reason
    if refused:
        assert TOKEN not in reason
