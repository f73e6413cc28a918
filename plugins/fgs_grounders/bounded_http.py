"""One HTTP POST with hard bounds, for the LLM grounder (standard library only).

``post(endpoint, body, headers, timeout_s=..., max_bytes=...)`` sends ``body`` to an
``Endpoint`` (a URL parsed and checked once, by ``parse_endpoint``) and returns the status and
the whole answer, whatever the status:

* **one deadline** covers the whole exchange: resolving, connecting, sending, the status line,
  the headers and every byte of the body, error bodies included. Every socket operation is
  given only the time left, and the caller waits for the worker thread no longer than the
  deadline (a name lookup, which no socket timeout bounds, is abandoned there too);
* **a size cap**: a ``Content-Length`` above ``max_bytes`` is refused before a byte of the body
  is read, and a body without one (chunked) is cut and refused as soon as it passes the cap;
  an error body is read up to ``ERROR_BODY_BYTES`` only (it is shown, never parsed);
* **the URL is parsed and checked**: http or https, a host, a port in 1..65535 (an
  out-of-range port is refused, never wrapped onto another one), no user name or password in
  it, no query or fragment;
* **credentials go only to the configured origin**: a redirect is followed (at most
  ``MAX_REDIRECTS``) only to the same scheme, host and port and only when it keeps the POST
  (307, 308); any other redirect is refused without a request to its target.
"""

from __future__ import annotations

import http.client
import ipaddress
import math
import socket
import threading
import time
import urllib.parse
from dataclasses import dataclass
from typing import Mapping

__all__ = ["Endpoint", "HTTPBoundsError", "BadURL", "Timeout", "TooLarge", "RedirectRefused", "Unreachable", "Broken",
           "Answer", "parse_endpoint", "post", "ERROR_BODY_BYTES", "MAX_REDIRECTS"]

ERROR_BODY_BYTES = 65536  # of an error reply's body, only this much is read: it is shown, not parsed
MAX_REDIRECTS = 3
_CHUNK = 65536


class HTTPBoundsError(Exception):
    """The exchange did not end in a complete answer within its bounds (subclasses say why)."""


class BadURL(HTTPBoundsError, ValueError):
    """The URL cannot be used: not http(s), no host, a port outside 1..65535, credentials in it."""


class Timeout(HTTPBoundsError):
    """No complete answer before the deadline."""


class TooLarge(HTTPBoundsError):
    """The answer is larger than the cap (``size`` the bytes announced or read so far)."""

    def __init__(self, size: int, cap: int, announced: bool):
        super().__init__(f"{size} bytes, above the cap of {cap}")
        self.size, self.cap, self.announced = size, cap, announced


class RedirectRefused(HTTPBoundsError):
    def __init__(self, code: int, target: str, why: str):
        super().__init__(why)
        self.code, self.target, self.why = code, target, why


class Unreachable(HTTPBoundsError):
    """The connection could not be made (refused, no route, the name does not resolve)."""


class Broken(HTTPBoundsError):
    """The connection broke, or the server spoke something that is not HTTP."""


@dataclass(frozen=True)
class Endpoint:
    """A checked URL: ``scheme`` (http/https), ``host``, ``port`` (explicit or the scheme's),
    ``path`` (with a leading ``/``)."""

    scheme: str
    host: str
    port: int
    path: str

    @property
    def origin(self) -> tuple[str, str, int]:
        return (self.scheme, self.host.lower(), self.port)

    @property
    def url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"{self.scheme}://{host}:{self.port}{self.path}"

    def join(self, path: str) -> "Endpoint":
        """This endpoint with ``path`` appended (``/v1`` + ``chat/completions``)."""
        return Endpoint(self.scheme, self.host, self.port, self.path.rstrip("/") + "/" + path.lstrip("/"))


def parse_endpoint(url: object) -> Endpoint:
    """``url`` parsed and checked (see the module docstring); ``BadURL`` saying what is wrong."""
    if not isinstance(url, str) or not url.strip():
        raise BadURL(f"must be an http(s) URL such as http://127.0.0.1:11434/v1, got {url!r}")
    if any(not ch.isprintable() or ch.isspace() for ch in url):
        raise BadURL("holds white space or control characters")
    if not url.isascii():
        raise BadURL("holds characters outside ASCII; percent-encode them (and write a host name in its xn-- form)")
    try:
        u = urllib.parse.urlsplit(url)
        u.hostname, u.username, u.password  # noqa: B018 - each may raise on a malformed netloc
    except ValueError as exc:
        raise BadURL(f"cannot be parsed ({exc})") from None
    scheme = u.scheme.lower()
    if scheme not in ("http", "https"):
        raise BadURL(f"must be an http(s) URL such as http://127.0.0.1:11434/v1, got scheme {u.scheme or '(none)'!r}")
    if u.username is not None or u.password is not None:
        raise BadURL("holds a user name or password; the key goes in the variable named by api_key_env, never in the URL")
    if not u.hostname:
        raise BadURL("names no host")
    if u.query or u.fragment:
        raise BadURL("must not have a query (?...) or a fragment (#...)")
    netloc_port = u.netloc.rpartition("]")[2] if u.netloc.startswith("[") else u.netloc
    raw_port = netloc_port.rpartition(":")[2] if ":" in netloc_port else ""
    if ":" in netloc_port and not (raw_port.isdigit() and raw_port.isascii()):
        raise BadURL(f"has the port {raw_port!r}, not a number in 1..65535")
    port = int(raw_port) if raw_port else (443 if scheme == "https" else 80)
    if not 1 <= port <= 65535:
        raise BadURL(f"has the port {port}, outside 1..65535")
    host = u.hostname
    try:
        ipaddress.ip_address(host)
    except ValueError:
        if not all(p and len(p) <= 63 and all(c.isalnum() or c in "-_" for c in p) for p in host.rstrip(".").split(".")):
            raise BadURL(f"has the host {host!r}, not a host name or an IP address") from None
    return Endpoint(scheme, host, port, u.path or "/")


@dataclass(frozen=True)
class Answer:
    status: int
    body: bytes
    content_type: str


def _deadline_left(deadline: float) -> float:
    left = deadline - time.monotonic()
    if left <= 0:
        raise Timeout
    return left


def _read_body(resp: http.client.HTTPResponse, sock_of, deadline: float, cap: int, refuse_above: bool) -> bytes:
    """The body of ``resp``, every read bounded by the time left; above ``cap`` bytes it is
    refused (``refuse_above``) or cut there (an error body, shown only)."""
    length = resp.getheader("Content-Length")
    if length is not None and length.strip().isdigit() and int(length) > cap and refuse_above:
        raise TooLarge(int(length), cap, announced=True)
    chunks: list[bytes] = []
    got = 0
    while True:
        sock = sock_of()
        if sock is not None:
            sock.settimeout(_deadline_left(deadline))
        else:
            _deadline_left(deadline)
        chunk = resp.read1(min(_CHUNK, cap + 1 - got))
        if not chunk:
            break
        chunks.append(chunk)
        got += len(chunk)
        if got > cap:
            if refuse_above:
                raise TooLarge(got, cap, announced=False)
            return b"".join(chunks)[:cap]
    return b"".join(chunks)


def _exchange(ep: Endpoint, body: bytes, headers: Mapping[str, str], deadline: float, max_bytes: int) -> Answer:
    for _ in range(MAX_REDIRECTS + 1):
        left = _deadline_left(deadline)
        cls = http.client.HTTPSConnection if ep.scheme == "https" else http.client.HTTPConnection
        conn = cls(ep.host, ep.port, timeout=left)
        try:
            try:
                conn.connect()
            except socket.timeout:
                raise Timeout from None
            except OSError as exc:
                raise Unreachable(str(exc) or type(exc).__name__) from None
            conn.sock.settimeout(_deadline_left(deadline))
            conn.request("POST", ep.path, body=body, headers=dict(headers))
            conn.sock.settimeout(_deadline_left(deadline))
            resp = conn.getresponse()
            status = resp.status
            ctype = resp.getheader("Content-Type") or ""
            if status in (301, 302, 303, 307, 308):
                target = resp.getheader("Location") or ""
                try:
                    new = parse_endpoint(urllib.parse.urljoin(ep.url, target))
                except (BadURL, ValueError) as exc:
                    raise RedirectRefused(status, target, f"a redirect to an unusable URL ({exc}), refused") from None
                if new.origin != ep.origin:
                    raise RedirectRefused(status, target, "another origin, refused so that the key is never sent there")
                if status not in (307, 308):
                    raise RedirectRefused(status, target, "a redirect that turns the POST into a GET, refused")
                ep = new
                continue
            ok = 200 <= status < 300
            data = _read_body(resp, lambda conn=conn: conn.sock, deadline, max_bytes if ok else min(max_bytes, ERROR_BODY_BYTES), refuse_above=ok)
            return Answer(status, data, ctype)
        except (socket.timeout, TimeoutError):
            raise Timeout from None
        except HTTPBoundsError:
            raise
        except (OSError, http.client.HTTPException, ValueError) as exc:  # ValueError: a header or URL http.client cannot encode
            raise Broken(f"{type(exc).__name__}: {exc}") from None
        finally:
            conn.close()
    raise RedirectRefused(0, ep.url, f"more than {MAX_REDIRECTS} redirects, refused")


def post(ep: Endpoint, body: bytes, headers: Mapping[str, str], *, timeout_s: float, max_bytes: int) -> Answer:
    """POST ``body`` to ``ep`` within ``timeout_s`` (the whole exchange) and return the
    ``Answer``; raises an ``HTTPBoundsError`` (see the module docstring)."""
    if not (isinstance(timeout_s, (int, float)) and math.isfinite(timeout_s) and timeout_s > 0):
        raise ValueError(f"timeout_s must be a finite number of seconds > 0, got {timeout_s!r}")
    if not (isinstance(max_bytes, int) and max_bytes > 0):
        raise ValueError(f"max_bytes must be a whole number of bytes > 0, got {max_bytes!r}")
    deadline = time.monotonic() + float(timeout_s)
    box: dict = {}

    def run() -> None:
        try:
            box["answer"] = _exchange(ep, body, headers, deadline, max_bytes)
        except BaseException as exc:  # handed to the caller's thread
            box["error"] = exc

    worker = threading.Thread(target=run, name="fgs-bounded-post", daemon=True)
    worker.start()
    worker.join(max(deadline - time.monotonic(), 0.0) + 0.05)
    if worker.is_alive():  # its socket operations end at the deadline; a name lookup may not
        raise Timeout
    if "error" in box:
        raise box["error"]
    return box["answer"]
