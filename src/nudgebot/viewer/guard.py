"""What the viewer trusts: which requests may read it, and which may command the robot.

Listening on 127.0.0.1 keeps other machines out, not other web pages: any page
open in the operator's browser can send a "simple" cross-origin request (a
form post, a ``no-cors`` fetch with a ``text/plain`` body) to it, and a
DNS-rebinding name can point at 127.0.0.1 so that the page counts as
same-origin. So:

- every request's ``Host`` must be the address the server listens on, or
  ``localhost``, with its port (a rebinding name is refused before anything is
  served, including the page that carries the token);
- every request that can change something (each ``POST``) must also come from
  the viewer's own page: an ``Origin`` (or, without one, ``Referer``) of the
  viewer itself; ``Content-Type: application/json``, which a page elsewhere can
  only send after a CORS preflight, and the viewer answers none; and the
  run's secret token in the ``X-Nudgebot-Token`` header. The page gets the
  token when it is served (a cross-origin page cannot read it) and sends it
  back; it is in no URL and never logged;
- every read of the run's data (``/state``, ``/events``, ``/model``) must not come from another site's
  page: an ``Origin`` present must be the viewer's, and a ``Sec-Fetch-Site`` present must say
  ``same-origin`` (or ``none``: typed into the address bar). A browser sends them on the stream an
  ``EventSource`` of another site opens, and on a ``no-cors`` fetch.

The checks are pure functions of the headers: the server sends 403 with the
reason they return and changes nothing.
"""

from __future__ import annotations

import hmac
import ipaddress
import json
import secrets
import socket
from dataclasses import dataclass, field
from typing import Protocol
from urllib.parse import urlsplit

from nudgebot.errors import NudgebotError

LOOPBACK = "127.0.0.1"
TOKEN_HEADER = "X-Nudgebot-Token"
MAX_BODY = 16 * 1024        # bytes; a drag is ~40
_OWN_SITES = frozenset({"same-origin", "none"})   # Sec-Fetch-Site of the page's own requests, or a typed URL
_SHOWN = 80                 # characters of a refused header value quoted back


class Headers(Protocol):
    def get(self, name: str, default: None = None) -> str | None: ...


def listen_address(host: str) -> str:
    """The IPv4 address ``host`` (an address or a name) stands for; a wildcard is refused.

    ``0.0.0.0`` would have to accept whatever name a browser used to reach the machine, and that is
    exactly what the Host check must refuse.
    """
    try:
        address = socket.getaddrinfo(host, None, socket.AF_INET, socket.SOCK_STREAM)[0][4][0]
    except (OSError, UnicodeError):
        raise NudgebotError(f"--host {host!r}: expected an IPv4 address of this machine, or a name of one") from None
    if ipaddress.ip_address(address).is_unspecified:
        raise NudgebotError(f"--host {host!r}: a wildcard address cannot be checked against the Host header; "
                            "pass the address of one interface (e.g. --host 192.168.1.20)")
    return address


def exposure_warning(address: str) -> str | None:
    """What to tell the operator when ``address`` is reachable from other machines (None on loopback)."""
    if ipaddress.ip_address(address).is_loopback:
        return None
    return (f"listening on {address}, not on loopback: anyone who can reach this address can open the page "
            "and move the robot (web pages elsewhere are still refused)")


def allowed_hosts(address: str, port: int) -> frozenset[str]:
    """The ``Host`` values that name this server: its address or ``localhost``, with its port."""
    names = {address, "localhost"}
    hosts = {f"{name}:{port}" for name in names}
    if port == 80:  # a browser leaves the default port out
        hosts |= names
    return frozenset(hosts)


def host_allowed(host: str | None, hosts: frozenset[str]) -> bool:
    return host is not None and host.strip().lower() in hosts


def origin_allowed(origin: str | None, referer: str | None, hosts: frozenset[str]) -> bool:
    """Whether the request came from a page of this server: its ``Origin``, or else its ``Referer``.

    An ``Origin`` that is present decides alone (``null``, from a sandboxed frame or a file, is refused);
    browsers send it on every POST, and ``Referer`` is only the fallback for those that do not.
    """
    if origin is not None:
        url = origin.strip().lower()
        return url.startswith("http://") and url[len("http://"):] in hosts
    if referer is not None:
        parts = urlsplit(referer.strip())
        return parts.scheme.lower() == "http" and parts.netloc.lower() in hosts
    return False


def is_json(content_type: str | None) -> bool:
    """``application/json``, parameters (``; charset=utf-8``) allowed; nothing else, not even as a second type."""
    return content_type is not None and content_type.split(";", 1)[0].strip().lower() == "application/json"


def token_matches(presented: str | None, token: str) -> bool:
    """Constant-time comparison, so the time a refusal takes says nothing about the token."""
    return presented is not None and hmac.compare_digest(presented.encode(), token.encode())


def body_length(headers: Headers, limit: int = MAX_BODY) -> int:
    """The body's size from ``Content-Length`` (0 without one); NudgebotError if unusable or over ``limit``."""
    if headers.get("Transfer-Encoding") is not None:
        raise NudgebotError("request body: send it with Content-Length (no Transfer-Encoding)")
    value = headers.get("Content-Length")
    if value is None or not value.strip():
        return 0
    digits = value.strip()
    if not (digits.isascii() and digits.isdigit()):   # isdigit alone takes "²", which int() does not
        raise NudgebotError(f"Content-Length {_shown(value)}: expected a number of bytes")
    length = int(digits)
    if length > limit:
        raise NudgebotError(f"request body too large ({length} bytes; at most {limit})")
    return length


def parse_json_object(raw: bytes) -> dict:
    """The body as a JSON object (an empty body is ``{}``); NudgebotError otherwise."""
    try:
        body = json.loads(raw or b"{}")
    except (ValueError, RecursionError):  # RecursionError: a deeply nested array within the size limit
        raise NudgebotError("request body: expected JSON") from None
    if not isinstance(body, dict):
        raise NudgebotError("request body: expected a JSON object")
    return body


def _shown(value: str) -> str:
    return repr(value if len(value) <= _SHOWN else value[:_SHOWN] + "…")


@dataclass(frozen=True)
class Guard:
    """The checks for one server: its ``hosts`` and the run's ``token`` (kept out of ``repr``)."""

    hosts: frozenset[str]
    token: str = field(repr=False)

    @classmethod
    def for_address(cls, address: str, port: int, token: str | None = None) -> "Guard":
        """A guard for a server on ``address:port``, with a fresh unguessable token unless one is given."""
        return cls(allowed_hosts(address, port), token if token is not None else secrets.token_urlsafe(32))

    def refuse_read(self, headers: Headers) -> str | None:
        """Why a read-only request (the page, its files, ``/state``, ``/events``) is refused, or None."""
        host = headers.get("Host")
        if host_allowed(host, self.hosts):
            return None
        expected = ", ".join(sorted(self.hosts))
        if host is None:
            return f"no Host header; expected one of {expected}"
        return f"Host {_shown(host)} is not this viewer's address; expected one of {expected}"

    def refuse_data(self, headers: Headers) -> str | None:
        """Why a read of the run's data (the stream, the events, the arm's model) is refused, or None."""
        refusal = self.refuse_read(headers)
        if refusal is not None:
            return refusal
        origin = headers.get("Origin")
        if origin is not None and not origin_allowed(origin, None, self.hosts):
            return f"Origin {_shown(origin)} is not the viewer's own page: only the viewer's own page may read its state"
        site = headers.get("Sec-Fetch-Site")
        if site is not None and site.strip().lower() not in _OWN_SITES:
            return f"Sec-Fetch-Site {_shown(site)}: only the viewer's own page may read its state"
        return None

    def refuse_write(self, headers: Headers) -> str | None:
        """Why a request that changes something is refused, or None: all the checks, in order."""
        refusal = self.refuse_read(headers)
        if refusal is not None:
            return refusal
        origin, referer = headers.get("Origin"), headers.get("Referer")
        if not origin_allowed(origin, referer, self.hosts):
            if origin is None and referer is None:
                return "no Origin or Referer header: only the viewer's own page may send commands"
            shown = _shown(origin) if origin is not None else f"(Referer) {_shown(referer or '')}"
            return f"Origin {shown} is not the viewer's own page: only the viewer's own page may send commands"
        if not is_json(headers.get("Content-Type")):
            return "Content-Type: expected application/json"
        presented = headers.get(TOKEN_HEADER)
        if presented is None:
            return f"no {TOKEN_HEADER} header: only the page this viewer served may send commands"
        if not token_matches(presented, self.token):
            return f"wrong {TOKEN_HEADER}: only the page this viewer served may send commands (reload it)"
        return None
