"""The viewer's HTTP server (stdlib only), on 127.0.0.1 unless told otherwise.

Endpoints:

- ``GET /``: the page (``static/index.html``, ``app.js``, ``scene3d.js``, ``style.css``, and three.js in
  ``static/vendor/``; no CDN, works offline);
- ``GET /model``: the arm's geometry from its MuJoCo model (:mod:`nudgebot.record.arm_model`): its
  bodies, their geoms in body frames, and meshes; the stream's snapshots carry the bodies' poses;
- ``GET /state``: Server-Sent Events, ~20 Hz: ``{"state": {"snapshot", "viewer"}, "events": [...]}``
  with the events new since the last message; the SSE ``id`` is the last event's
  ``seq``, so a reconnecting browser (``Last-Event-ID``) gets no duplicates;
- ``GET /events?since=SEQ``: the buffered events as JSON (scripts, tests);
- ``POST /drag`` ``{"target": [x, y, z]}`` (m, world): the mouse pulls the end effector
  toward it (see :mod:`nudgebot.viewer.drag`); ``POST /release``: no more force;
- ``POST /backend`` ``{"backend": "local" | "openai" | "scripted"}``: rebuild the session with it.

Every request is checked first (:mod:`nudgebot.viewer.guard`): a ``Host`` that does not name
this server, or a POST that is not from the viewer's own page with the run's token, gets 403 and
changes nothing. The page carries the token in ``<meta name="nudgebot-token">``.

Errors are JSON ``{"error": message}`` with status 400 (bad request), 403 (refused), 404 or 405.
"""

from __future__ import annotations

import errno
import importlib.resources
import json
import threading
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any
from urllib.parse import parse_qs, urlsplit

from nudgebot.ds import A_POS_DEFAULT
from nudgebot.errors import NudgebotError
from nudgebot.viewer.drag import parse_target
from nudgebot.viewer.guard import LOOPBACK, MAX_BODY, Guard, body_length, listen_address, parse_json_object
from nudgebot.viewer.runner import SimRunner

HOST = LOOPBACK
_JS = "text/javascript; charset=utf-8"
_STATIC = {"/": ("index.html", "text/html; charset=utf-8"),
           "/index.html": ("index.html", "text/html; charset=utf-8"),
           "/app.js": ("app.js", _JS),
           "/scene3d.js": ("scene3d.js", _JS),
           "/style.css": ("style.css", "text/css; charset=utf-8"),
           "/vendor/three.module.min.js": ("vendor/three.module.min.js", _JS),
           "/vendor/three.core.min.js": ("vendor/three.core.min.js", _JS),
           "/vendor/OrbitControls.js": ("vendor/OrbitControls.js", _JS)}
_TOKEN_SLOT = b"{{NUDGEBOT_TOKEN}}"   # in index.html, replaced by the run's token when the page is served
# On every response: no other site may frame the page (a framed page would send the token for a
# click it tricked out of the operator), and no file is sniffed into another type.
_SECURITY_HEADERS = (("X-Content-Type-Options", "nosniff"), ("X-Frame-Options", "DENY"),
                     ("Content-Security-Policy", "frame-ancestors 'none'"))
_REPLAY_EVENTS = 500           # events a newly connected page gets from the past
_KEEPALIVE_S = 1.0             # an SSE message at least this often, so a closed tab is noticed


def _static(name: str) -> bytes:
    folder = importlib.resources.files("nudgebot.viewer") / "static"
    for part in name.split("/"):
        folder = folder / part
    return folder.read_bytes()


class _Server(ThreadingHTTPServer):
    daemon_threads = True      # open SSE streams must not keep the process alive
    block_on_close = False
    runner: SimRunner
    stopping: threading.Event
    guard: Guard
    page: bytes                # index.html with the token in it
    model: bytes | None        # the arm's geometry as JSON, made on the first request
    model_lock: threading.Lock


class _Handler(BaseHTTPRequestHandler):
    server: _Server
    server_version = "nudgebot-view"

    def log_message(self, format: str, *args: Any) -> None:  # noqa: A002 - the base class's name
        pass  # a drag is tens of requests a second: keep the terminal for errors

    # -- helpers ------------------------------------------------------------------------------------------
    def _start(self, status: int, content_type: str) -> None:
        self.send_response(status)
        self.send_header("Content-Type", content_type)
        self.send_header("Cache-Control", "no-store")
        for name, value in _SECURITY_HEADERS:
            self.send_header(name, value)

    def _send(self, status: int, body: bytes, content_type: str) -> None:
        self._start(status, content_type)
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)

    def _json(self, value: Any, status: int = HTTPStatus.OK) -> None:
        self._send(status, json.dumps(value).encode(), "application/json")

    def _error(self, status: int, message: str) -> None:
        self._json({"error": message}, status)

    def _read_body(self) -> bytes:
        """The body, read whole; NudgebotError, the body left unread, if its length is unusable or over the limit."""
        length = body_length(self.headers, MAX_BODY)
        return self.rfile.read(length) if length else b""

    def _not_allowed(self) -> None:
        self._error(HTTPStatus.METHOD_NOT_ALLOWED, f"method {self.command} not allowed; expected GET or POST")

    # an answered preflight could let another site's page send JSON: none is answered
    do_OPTIONS = do_PUT = do_PATCH = do_DELETE = _not_allowed  # noqa: N815 - http.server's naming

    # -- GET ------------------------------------------------------------------------------------------------
    def do_GET(self) -> None:  # noqa: N802 - http.server's naming
        refusal = self.server.guard.refuse_read(self.headers)
        if refusal is not None:
            return self._error(HTTPStatus.FORBIDDEN, refusal)
        url = urlsplit(self.path)
        if url.path in _STATIC:
            name, content_type = _STATIC[url.path]
            return self._send(HTTPStatus.OK, self.server.page if name == "index.html" else _static(name),
                              content_type)
        if url.path in ("/state", "/events", "/model"):   # the run's data: not for other sites' pages
            refusal = self.server.guard.refuse_data(self.headers)
            if refusal is not None:
                return self._error(HTTPStatus.FORBIDDEN, refusal)
        if url.path == "/state":
            return self._stream(url.query)
        if url.path == "/model":
            return self._send(HTTPStatus.OK, self._model(), "application/json")
        if url.path == "/events":
            try:
                since = int(parse_qs(url.query).get("since", ["0"])[0])
            except ValueError:
                return self._error(HTTPStatus.BAD_REQUEST, "since: expected an integer event number")
            return self._json(self.server.runner.events_since(since))
        self._error(HTTPStatus.NOT_FOUND, f"no such page {url.path!r}; try /")

    def _model(self) -> bytes:
        with self.server.model_lock:
            if self.server.model is None:
                model = {**self.server.runner.arm_model().description(), "ds_gain_pos": -A_POS_DEFAULT}
                self.server.model = json.dumps(model, separators=(",", ":")).encode()
            return self.server.model

    def _stream(self, query: str) -> None:
        runner = self.server.runner
        try:
            last = int(self.headers.get("Last-Event-ID") or parse_qs(query).get("since", ["-1"])[0])
        except ValueError:
            last = -1
        if last > runner.last_seq:  # the page remembers a previous server process: start from scratch
            last = -1
        self._start(HTTPStatus.OK, "text/event-stream")
        self.end_headers()
        version, first = 0, last < 0
        try:
            self.wfile.write(b"retry: 1000\n\n")
            while not self.server.stopping.is_set() and not runner.stopped:
                version, state = runner.wait_state(version, _KEEPALIVE_S)
                events = runner.events_since(last, limit=_REPLAY_EVENTS if first else None)
                first = False
                if events:
                    last = events[-1]["seq"]
                message = json.dumps({"state": state, "events": events}, separators=(",", ":"))
                self.wfile.write(f"id: {max(last, 0)}\ndata: {message}\n\n".encode())
                self.wfile.flush()
        except (BrokenPipeError, ConnectionResetError, TimeoutError):
            pass  # the page was closed

    # -- POST -----------------------------------------------------------------------------------------------
    def do_POST(self) -> None:  # noqa: N802
        runner = self.server.runner
        path = urlsplit(self.path).path
        refusal = self.server.guard.refuse_write(self.headers)   # before the path: every POST is checked
        try:
            raw = self._read_body()   # read even when refused: a socket closed unread resets the reply
        except NudgebotError as error:
            return self._error(HTTPStatus.FORBIDDEN if refusal else HTTPStatus.BAD_REQUEST, refusal or str(error))
        if refusal is not None:
            return self._error(HTTPStatus.FORBIDDEN, refusal)
        try:
            body = parse_json_object(raw)
            if path == "/drag":
                runner.drag.set(parse_target(body.get("target")))
            elif path == "/release":
                runner.drag.set(None)
            elif path == "/backend":
                runner.switch_backend(body.get("backend"))
            else:
                return self._error(HTTPStatus.NOT_FOUND, f"no such endpoint {path!r}; "
                                   "expected /drag, /release or /backend")
        except NudgebotError as error:
            return self._error(HTTPStatus.BAD_REQUEST, str(error))
        self._json({"ok": True})


class ViewerServer:
    """Binds ``host:port`` at construction (0 = any free port); ``serve_forever`` / ``start`` serve.

    ``host`` is an IPv4 address or a name of one (not a wildcard); each server makes its own token.
    """

    def __init__(self, runner: SimRunner, port: int = 8765, host: str = HOST) -> None:
        if not 0 <= port <= 65535:
            raise NudgebotError(f"port: expected 0…65535, got {port}")
        address = listen_address(host)
        try:
            self._httpd = _Server((address, port), _Handler)
        except OSError as error:
            if error.errno == errno.EADDRINUSE:
                raise NudgebotError(f"port {port} is already in use on {host}; pass --port N") from None
            raise NudgebotError(f"cannot listen on {host}:{port}: {error.strerror or error}") from None
        self._httpd.runner = runner
        self._httpd.stopping = threading.Event()
        self._httpd.guard = guard = Guard.for_address(address, self.port)
        self._httpd.page = _static("index.html").replace(_TOKEN_SLOT, guard.token.encode())
        self._httpd.model, self._httpd.model_lock = None, threading.Lock()
        self._thread: threading.Thread | None = None

    @property
    def address(self) -> str:
        """The IPv4 address listened on."""
        return str(self._httpd.server_address[0])

    @property
    def port(self) -> int:
        return int(self._httpd.server_address[1])

    @property
    def url(self) -> str:
        return f"http://{self._httpd.server_address[0]}:{self.port}/"

    def serve_forever(self) -> None:
        """Serve until :meth:`close` (from another thread) or Ctrl-C."""
        self._httpd.serve_forever(poll_interval=0.2)

    def start(self) -> None:
        """Serve from a background thread (tests, embedding)."""
        self._thread = threading.Thread(target=self.serve_forever, name="viewer-http", daemon=True)
        self._thread.start()

    def close(self) -> None:
        self._httpd.stopping.set()
        if self._thread is not None:
            self._httpd.shutdown()
            self._thread.join(timeout=5.0)
        self._httpd.server_close()
