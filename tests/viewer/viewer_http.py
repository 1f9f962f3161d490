"""HTTP to a running viewer, as its page does it or with whatever headers a test chooses."""

from __future__ import annotations

import http.client
import json
import re
import urllib.error
import urllib.request

from nudgebot.viewer.guard import TOKEN_HEADER
from nudgebot.viewer.server import ViewerServer

_TOKEN_META = re.compile(r'<meta name="nudgebot-token" content="([^"]*)">')


def page_token(server: ViewerServer) -> str:
    """The token in the page the viewer serves (where the browser gets it)."""
    with urllib.request.urlopen(server.url, timeout=5) as page:
        match = _TOKEN_META.search(page.read().decode())
    assert match is not None and match.group(1), "the page carries no token"
    return match.group(1)


def page_headers(server: ViewerServer) -> dict[str, str]:
    """The headers of a POST from the viewer's own page."""
    return {"Origin": server.url.rstrip("/"), "Content-Type": "application/json", TOKEN_HEADER: page_token(server)}


def request(server: ViewerServer, path: str, body: dict | None = None) -> tuple[int, dict | list]:
    """GET ``path``, or POST ``body`` to it as the viewer's page does; (status, JSON reply)."""
    data = None if body is None else json.dumps(body).encode()
    headers = {} if body is None else page_headers(server)
    req = urllib.request.Request(server.url.rstrip("/") + path, data=data, method="GET" if body is None else "POST",
                                 headers=headers)
    try:
        with urllib.request.urlopen(req, timeout=5) as response:
            return response.status, json.loads(response.read())
    except urllib.error.HTTPError as error:
        return error.code, json.loads(error.read())


def send(server: ViewerServer, method: str, path: str, headers: dict[str, str],
         body: bytes | None = None) -> tuple[int, http.client.HTTPMessage, bytes]:
    """One request with exactly ``headers`` (``Host`` too, if given; ``Content-Length`` added for a body
    unless given): (status, response headers, response body)."""
    connection = http.client.HTTPConnection(server.address, server.port, timeout=10)
    try:
        connection.putrequest(method, path, skip_host="Host" in headers, skip_accept_encoding=True)
        for name, value in headers.items():
            connection.putheader(name, value)
        if body is not None and "Content-Length" not in headers:
            connection.putheader("Content-Length", str(len(body)))
        connection.endheaders(body)
        response = connection.getresponse()
        return response.status, response.headers, response.read()
    finally:
        connection.close()
