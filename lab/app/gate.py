"""Who may open the lab: websocket origins, and at most so many browsers at once.

A page on another site could otherwise open a full session against a classroom server (a
websocket is not bound by the same-origin policy), and every connection costs the server a
flight and a display. :class:`Gate` checks each HTTP request before viser answers it:

- a websocket whose ``Origin`` is neither the lab's own address (the request's ``Host``)
  nor one of ``allowed_origins`` is refused (403). A request without an ``Origin`` (not a
  browser, e.g. a test client) is let through: the check protects browsers' users;
- past ``max_browsers`` open websockets, the page itself is a short "the lab is full" page
  (which retries on its own) and further websockets are refused (503).

:func:`parse_origin` and :func:`parse_max_browsers` check the values of ``l1lab serve``.
"""

from __future__ import annotations

import contextlib
import http
import threading
from collections.abc import Callable, Iterator, Sequence
from typing import Any
from urllib.parse import urlsplit

import websockets.asyncio.server
from websockets.datastructures import Headers
from websockets.http11 import Request, Response

from lab.model.errors import ParameterError

#: browsers served at once by default (30 fly in real time on 2 cores; see the README)
DEFAULT_MAX_BROWSERS = 40
#: the page a browser gets when the lab is full; it tries again by itself
FULL_PAGE = """<!doctype html>
<html><head><meta charset="utf-8"><meta http-equiv="refresh" content="{retry}">
<title>l1lab - the lab is full</title>
<style>body {{ font-family: sans-serif; margin: 15vh auto; max-width: 34em; color: #222; }}
h1 {{ color: #7b2cbf; }}</style></head>
<body><h1>The lab is full</h1>
<p>{n} browsers are flying in this lab, as many as it serves at once. This page tries again
every {retry} seconds; it opens the lab as soon as a place is free.</p>
<p><small>(Whoever runs the lab can allow more: <code>l1lab serve --max-browsers N</code>.)
</small></p></body></html>
"""
RETRY_S = 15


def parse_origin(text: str) -> str:
    """An allowed websocket origin, "scheme://host[:port]" (e.g. "http://lab.school.edu:8080").

    Raises:
        ParameterError: anything else (a path, no scheme, another scheme).
    """
    parts = urlsplit(text.strip())
    if (
        parts.scheme not in ("http", "https")
        or not parts.hostname
        or parts.path not in ("", "/")
        or parts.query
        or parts.fragment
    ):
        raise ParameterError(
            "--allow-origin",
            text,
            "must be an origin like http://host:8080 (scheme, host and port; no path)",
        )
    return f"{parts.scheme}://{parts.netloc}".lower()


def parse_max_browsers(value: int) -> int:
    """The connection cap of ``l1lab serve``.

    Raises:
        ParameterError: not a whole number >= 1.
    """
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ParameterError("--max-browsers", value, "must be a whole number of browsers >= 1")
    return value


def _origin_of_host(scheme: str, host: str) -> str:
    return f"{scheme}://{host}".lower()


class Gate:
    """The lab's door: origin check and connection cap (see the module docstring).

    Args:
        allowed_origins: origins allowed besides the lab's own (:func:`parse_origin`).
        max_browsers: the most websockets open at once.
    """

    def __init__(self, allowed_origins: Sequence[str] = (), max_browsers: int = 40) -> None:
        self.allowed = {parse_origin(o) for o in allowed_origins}
        self.max_browsers = parse_max_browsers(max_browsers)
        #: requests refused so far, by reason ("origin", "full")
        self.refused = {"origin": 0, "full": 0}

    def origin_ok(self, request: Request) -> bool:
        """Whether a websocket request comes from the lab's own page or an allowed origin."""
        origin = request.headers.get("Origin")
        if origin is None:
            return True
        origin = origin.lower()
        host = request.headers.get("Host", "")
        own = {_origin_of_host(s, host) for s in ("http", "https")}
        return origin in own or origin in self.allowed

    def check(self, open_now: int, request: Request) -> Response | None:
        """The answer to a request before viser's (None: let viser answer it).

        Args:
            open_now: websockets open now.
            request: the HTTP request (a websocket upgrade or a page).
        """
        upgrade = request.headers.get("Upgrade", "").lower() == "websocket"
        full = open_now >= self.max_browsers
        if upgrade:
            if not self.origin_ok(request):
                self.refused["origin"] += 1
                return Response(
                    http.HTTPStatus.FORBIDDEN,
                    "Forbidden",
                    Headers({"Content-Type": "text/plain"}),
                    b"l1lab: this page's origin may not open the lab "
                    b"(see l1lab serve --allow-origin)\n",
                )
            if full:
                self.refused["full"] += 1
                return Response(
                    http.HTTPStatus.SERVICE_UNAVAILABLE,
                    "Service Unavailable",
                    Headers({"Content-Type": "text/plain"}),
                    b"l1lab: the lab is full\n",
                )
            return None
        if full and request.path.partition("?")[0] in ("/", "/index.html"):
            self.refused["full"] += 1
            body = FULL_PAGE.format(n=open_now, retry=RETRY_S).encode()
            return Response(
                http.HTTPStatus.SERVICE_UNAVAILABLE,
                "Service Unavailable",
                Headers({"Content-Type": "text/html; charset=utf-8", "Retry-After": str(RETRY_S)}),
                body,
            )
        return None

    def wrap(self, viser_answer: Callable[..., Any] | None) -> Callable[..., Any]:
        """A ``process_request`` that asks the gate first, then viser's own."""

        def process_request(connection: Any, request: Request) -> Any:
            answer = self.check(len(connection.server.connections), request)
            if answer is not None:
                return answer
            return None if viser_answer is None else viser_answer(connection, request)

        return process_request


_PATCH_LOCK = threading.Lock()


@contextlib.contextmanager
def guarding(gate: Gate) -> Iterator[None]:
    """Let the viser server built inside this block ask ``gate`` about every request.

    viser builds its websockets server (``websockets.asyncio.server.serve``, with its own
    ``process_request`` for the page) in its background thread, before its constructor
    returns; while the block lasts that call gets the gate's ``process_request`` around
    viser's. One server is built at a time.
    """
    with _PATCH_LOCK:
        original = websockets.asyncio.server.serve

        def serve(*args: Any, process_request: Any = None, **kwargs: Any) -> Any:
            return original(*args, process_request=gate.wrap(process_request), **kwargs)

        websockets.asyncio.server.serve = serve  # type: ignore[assignment]
        try:
            yield
        finally:
            websockets.asyncio.server.serve = original  # type: ignore[assignment]
