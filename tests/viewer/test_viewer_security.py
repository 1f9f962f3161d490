"""Only the viewer's own page commands the robot: real HTTP requests to a running viewer.

The refused requests are the ones a web page elsewhere can make the operator's browser send (a
"simple" cross-origin POST, a DNS-rebinding name), and near misses of the page's own.
"""

from __future__ import annotations

import json
import threading
from contextlib import contextmanager
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Iterator

import pytest
from viewer_browser import chromium
from viewer_http import page_headers, page_token, request, send
from viewer_wait import event_types, wait_for

from nudgebot import cli
from nudgebot.viewer.guard import MAX_BODY, TOKEN_HEADER
from nudgebot.viewer.runner import SimRunner
from nudgebot.viewer.server import ViewerServer

DRAG = json.dumps({"target": [0.3, 0.3, 0.3]}).encode()


def without(headers: dict[str, str], name: str) -> dict[str, str]:
    return {k: v for k, v in headers.items() if k != name}


def other_token(token: str) -> str:
    """``token`` with its last character changed: as close to it as a wrong token gets."""
    return token[:-1] + ("B" if token.endswith("A") else "A")


def assert_untouched(runner: SimRunner) -> None:
    """No drag, no switch, and the session pushed by nothing, in a state published after the requests."""
    assert runner.drag.target() is None
    version, _ = runner.wait_state(0, 5.0)
    for _ in range(3):   # the sim thread applies a drag before its next chunk: a few states later it shows
        version, state = runner.wait_state(version, 5.0)
        snapshot = state["snapshot"]
        assert snapshot["drag"] is None
        assert snapshot["human_force"] == [0.0, 0.0, 0.0]
        assert state["viewer"]["backend"] == "scripted" and state["viewer"]["switching"] is None
    types = event_types(runner)
    assert not {"drag_started", "backend_switched", "viewer_error"} & set(types), types


def test_requests_not_from_the_page_are_refused_and_the_arm_is_untouched(viewer):
    runner, server = viewer
    wait_for(lambda: "action_started" in event_types(runner), what="the first action")
    own = page_headers(server)
    port = server.port
    refused = {
        # the two requests: a no-cors fetch from another site, and the same through a rebinding name
        "cross-origin text/plain": ("/drag", {"Origin": "http://evil.example", "Content-Type": "text/plain"}),
        "rebinding Host": ("/backend", {"Origin": "http://evil.example", "Host": f"evil.example:{port}",
                                        "Content-Type": "text/plain"}),
        # the page's own headers, but one thing wrong
        "wrong Host": ("/drag", {**own, "Host": f"evil.example:{port}"}),
        "wrong port in Host": ("/drag", {**own, "Host": f"127.0.0.1:{port + 1}"}),
        "cross-origin": ("/drag", {**own, "Origin": "http://evil.example"}),
        "cross-origin Referer": ("/drag", {**without(own, "Origin"), "Referer": "http://evil.example/page.html"}),
        "no Origin or Referer": ("/drag", without(own, "Origin")),
        "text/plain": ("/drag", {**own, "Content-Type": "text/plain"}),
        "form": ("/drag", {**own, "Content-Type": "application/x-www-form-urlencoded"}),
        "no token": ("/drag", without(own, TOKEN_HEADER)),
        "wrong token": ("/drag", {**own, TOKEN_HEADER: other_token(own[TOKEN_HEADER])}),
        "no token, /backend": ("/backend", without(own, TOKEN_HEADER)),
        "no token, unknown path": ("/nowhere", without(own, TOKEN_HEADER)),
    }
    for what, (path, headers) in refused.items():
        body = json.dumps({"backend": "openai"}).encode() if path == "/backend" else DRAG
        status, response_headers, reply = send(server, "POST", path, headers, body)
        assert status == 403, (what, status, reply)
        assert response_headers["Content-Type"] == "application/json"
        error = json.loads(reply)["error"]
        assert error and own[TOKEN_HEADER] not in error, what
    assert_untouched(runner)
    # the same drag from the page is taken: the checks above saw a viewer that would have moved
    status, _, _ = send(server, "POST", "/drag", own, DRAG)
    assert status == 200 and runner.drag.target() is not None
    assert send(server, "POST", "/release", own, b"{}")[0] == 200


def test_reads_check_the_host_too(viewer):
    _, server = viewer
    for path in ("/", "/index.html", "/app.js", "/style.css", "/events", "/state"):
        status, headers, reply = send(server, "GET", path, {"Host": f"rebound.evil.example:{server.port}"})
        assert status == 403, (path, status)
        assert "rebound.evil.example" in json.loads(reply)["error"]
        assert headers["Content-Type"] == "application/json"
    status, headers, reply = send(server, "GET", "/", {"Host": f"localhost:{server.port}"})
    assert status == 200 and b'name="nudgebot-token"' in reply
    assert headers["X-Frame-Options"] == "DENY" and "frame-ancestors 'none'" in headers["Content-Security-Policy"]
    assert send(server, "GET", "/events", {"Host": f"127.0.0.1:{server.port}"})[0] == 200


def test_an_oversize_or_malformed_body_is_a_400_and_nothing_happens(viewer):
    runner, server = viewer
    wait_for(lambda: "action_started" in event_types(runner), what="the first action")
    own = page_headers(server)
    padded = json.dumps({"target": [0.3, 0.3, 0.3], "pad": "x" * MAX_BODY}).encode()
    bad = {
        "over the limit": padded,
        "not JSON": b'{"target": [0.3, 0.3, 0.3]',
        "not UTF-8": b'{"target": "\xff"}',
        "not an object": b"[0.3, 0.3, 0.3]",
        "nested too deep": b"[" * (MAX_BODY // 2),
    }
    for what, body in bad.items():
        status, _, reply = send(server, "POST", "/drag", own, body)
        assert status == 400, (what, status, reply)
        assert json.loads(reply)["error"], what
    # a Content-Length over the limit is refused before any of the body is read
    status, _, reply = send(server, "POST", "/drag", {**own, "Content-Length": str(10 * MAX_BODY)})
    assert status == 400 and "too large" in json.loads(reply)["error"]
    status, _, reply = send(server, "POST", "/drag", {**own, "Content-Length": "-5"}, b"")
    assert status == 400 and "Content-Length" in json.loads(reply)["error"]
    assert_untouched(runner)


def test_no_preflight_or_other_method_is_answered(idle_viewer):
    _, server = idle_viewer
    preflight = {"Origin": "http://evil.example", "Access-Control-Request-Method": "POST",
                 "Access-Control-Request-Headers": f"content-type,{TOKEN_HEADER.lower()}"}
    for method in ("OPTIONS", "PUT", "DELETE", "PATCH"):
        status, headers, reply = send(server, method, "/drag", preflight)
        assert status == 405, method
        assert "Access-Control-Allow-Origin" not in headers
        assert method in json.loads(reply)["error"]


def test_each_server_has_its_own_token_in_no_url(carry_pot):
    runner = SimRunner(carry_pot)
    first, second = ViewerServer(runner, port=0), ViewerServer(runner, port=0)
    first.start()
    second.start()
    try:
        token = page_token(first)
        assert token != page_token(second)
        assert token not in first.url
        headers = {**page_headers(second), TOKEN_HEADER: token}   # a page of the other run
        status, _, reply = send(second, "POST", "/drag", headers, DRAG)
        assert status == 403 and "wrong" in json.loads(reply)["error"]
        assert runner.drag.target() is None
    finally:
        first.close()
        second.close()


def test_another_loopback_address_checks_the_host_against_it(carry_pot):
    runner = SimRunner(carry_pot)    # never started: the drag target is set by the request alone
    server = ViewerServer(runner, port=0, host="127.0.0.2")
    server.start()
    try:
        assert server.url == f"http://127.0.0.2:{server.port}/"
        assert send(server, "GET", "/", {"Host": f"127.0.0.1:{server.port}"})[0] == 403
        own = page_headers(server)
        assert own["Origin"] == f"http://127.0.0.2:{server.port}"
        assert send(server, "POST", "/drag", {**own, "Origin": f"http://127.0.0.1:{server.port}"}, DRAG)[0] == 403
        assert runner.drag.target() is None
        assert request(server, "/drag", {"target": [0.3, 0.3, 0.3]}) == (200, {"ok": True})
        assert runner.drag.target() is not None
    finally:
        server.close()


@pytest.mark.parametrize("host", ["0.0.0.0", "::1"])
def test_a_host_that_cannot_be_checked_is_a_one_line_error(monkeypatch, capsys, host):
    if "nudgebot.commands.view" not in cli.COMMAND_MODULES:   # until the lead registers the command
        monkeypatch.setattr(cli, "COMMAND_MODULES", cli.COMMAND_MODULES + ("nudgebot.commands.view",))
    code = cli.main(["view", "--host", host, "--port", "0", "--no-browser"])
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith(f"nudgebot: error: --host {host!r}: ") and err.count("\n") == 1


def test_the_cli_serves_on_the_given_host_and_warns_off_loopback(monkeypatch, capsys, carry_pot_file):
    from nudgebot.commands import view as view_cli

    if "nudgebot.commands.view" not in cli.COMMAND_MODULES:
        monkeypatch.setattr(cli, "COMMAND_MODULES", cli.COMMAND_MODULES + ("nudgebot.commands.view",))

    def ctrl_c(self) -> None:   # stands for the operator's Ctrl-C once serving has begun
        raise KeyboardInterrupt

    monkeypatch.setattr(ViewerServer, "serve_forever", ctrl_c)
    args = ["view", str(carry_pot_file), "--host", "127.0.0.2", "--port", "0", "--no-browser"]
    assert cli.main(args) == 0
    out, err = capsys.readouterr()
    assert "at http://127.0.0.2:" in out and "warning" not in err   # loopback: nothing to warn about
    # this machine has no other interface a test may bind: the address counts as one here
    monkeypatch.setattr(view_cli, "exposure_warning", lambda address: f"listening on {address}, not on loopback")
    assert cli.main(args) == 0
    out, err = capsys.readouterr()
    assert err.startswith("nudgebot view: warning: listening on 127.0.0.2, not on loopback\n")
    assert "at http://127.0.0.2:" in out


# -- in a real browser: another site's page, and a DNS-rebinding name --------------------------------------------
REBOUND = "rebound.test"     # Chromium resolves it to 127.0.0.1, as a rebinding DNS server would
ATTACKS = """
const [viewer, done] = [arguments[0], arguments[arguments.length - 1]];
const drag = JSON.stringify({target: [0.3, 0.3, 0.3]});
const answered = (r) => "answered " + (r.type === "opaque" ? "opaque" : r.status);
const failed = (e) => "failed " + e.name;
Promise.all([
  // "simple" requests: no preflight, the reply unreadable, but sent all the same
  fetch(viewer + "drag", {method: "POST", mode: "no-cors", headers: {"Content-Type": "text/plain"}, body: drag}),
  fetch(viewer + "backend", {method: "POST", mode: "no-cors", headers: {"Content-Type": "text/plain"},
                             body: JSON.stringify({backend: "openai"})}),
  // JSON with a guessed token: a preflight first, which the viewer does not answer
  fetch(viewer + "drag", {method: "POST", headers: {"Content-Type": "application/json", "X-Nudgebot-Token": "guess"},
                          body: drag}),
  // reading the page, for its token
  fetch(viewer).then((r) => r.text()),
].map((p) => p.then(answered, failed))).then(done);
"""
SAME_ORIGIN_POST = """
const done = arguments[arguments.length - 1];
const drag = JSON.stringify({target: [0.3, 0.3, 0.3]});
fetch("/drag", {method: "POST", headers: {"Content-Type": "application/json"}, body: drag})
  .then((r) => r.json().then((body) => done([r.status, body.error])), (e) => done(["failed", e.name]));
"""


@contextmanager
def other_site() -> Iterator[str]:
    """An unrelated web page on 127.0.0.2 (another origin), as the operator might have open in another tab."""
    class Page(BaseHTTPRequestHandler):
        def do_GET(self) -> None:  # noqa: N802
            body = b"<!doctype html><title>another site</title><p>nothing to see"
            self.send_response(200)
            self.send_header("Content-Type", "text/html")
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, format, *args) -> None:  # noqa: A002
            pass

    httpd = ThreadingHTTPServer(("127.0.0.2", 0), Page)
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.2:{httpd.server_address[1]}/"
    finally:
        httpd.shutdown()
        httpd.server_close()
        thread.join(timeout=5.0)


def page_text(driver) -> str:
    """The shown document's text, read in one script (a navigation cannot come between finding and reading)."""
    return driver.execute_script("return document.body ? document.body.innerText : '';")


@pytest.mark.slow
def test_other_pages_in_the_browser_cannot_command_the_viewer(viewer):
    runner, server = viewer
    wait_for(lambda: "action_started" in event_types(runner), what="the first action")
    with other_site() as elsewhere, chromium(f"--host-resolver-rules=MAP {REBOUND} 127.0.0.1") as driver:
        driver.set_script_timeout(20)
        driver.get(elsewhere)
        outcomes = driver.execute_async_script(ATTACKS, server.url)
        # the simple requests reached the viewer (their replies are opaque); the rest were stopped in the browser
        assert outcomes == ["answered opaque", "answered opaque", "failed TypeError", "failed TypeError"]

        # a form on that page posts across origins and shows the viewer's reply: the refusal
        driver.execute_script("""
            const form = Object.assign(document.createElement("form"),
                                       {method: "POST", action: arguments[0] + "drag", enctype: "text/plain"});
            form.appendChild(Object.assign(document.createElement("input"), {name: '{"target": [0.3, 0.3, 0.3]}'}));
            document.body.appendChild(form);
            form.submit();""", server.url)
        wait_for(lambda: "not the viewer's own page" in page_text(driver),
                 what="the viewer's refusal of the form, shown in the browser")

        # DNS rebinding: the viewer under another name is refused, the page itself (and its token) too
        driver.get(f"http://{REBOUND}:{server.port}/")
        assert "is not this viewer's address" in page_text(driver)
        status, error = driver.execute_async_script(SAME_ORIGIN_POST)
        assert status == 403 and REBOUND in error
    assert_untouched(runner)

