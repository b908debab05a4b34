"""The lab's door without a browser: the origin check, the connection cap and its page,
and the values of serve --allow-origin / --max-browsers (lab.app.gate)."""

from __future__ import annotations

import pytest
from websockets.datastructures import Headers
from websockets.http11 import Request

from lab.app.gate import Gate, parse_max_browsers, parse_origin
from lab.model.errors import ParameterError


def request(path: str = "/", origin: str | None = None, upgrade: bool = True) -> Request:
    headers = Headers({"Host": "127.0.0.1:8080"})
    if upgrade:
        headers["Upgrade"] = "websocket"
    if origin is not None:
        headers["Origin"] = origin
    return Request(path, headers)


def test_the_door_lets_in_the_labs_own_page_and_allowed_origins_only() -> None:
    gate = Gate(allowed_origins=("https://lab.school.edu",), max_browsers=2)
    assert gate.check(0, request(origin="http://127.0.0.1:8080")) is None
    assert gate.check(0, request(origin="HTTPS://LAB.SCHOOL.EDU")) is None
    assert gate.check(0, request()) is None  # no Origin: not a browser's page
    refused = gate.check(0, request(origin="http://evil.example"))
    assert refused is not None and refused.status_code == 403
    assert gate.check(0, request(origin="http://127.0.0.1:9999")).status_code == 403
    assert gate.refused["origin"] == 2


def test_past_the_cap_the_page_says_the_lab_is_full_and_websockets_are_refused() -> None:
    gate = Gate(max_browsers=2)
    assert gate.check(1, request(upgrade=False)) is None  # viser serves the page
    page = gate.check(2, request(upgrade=False))
    assert page is not None and page.status_code == 503
    assert b"The lab is full" in page.body and b"2 browsers" in page.body
    assert gate.check(2, request("/assets/x.js", upgrade=False)) is None  # not the page
    assert gate.check(2, request(origin="http://127.0.0.1:8080")).status_code == 503


@pytest.mark.parametrize("bad", ["lab.school.edu", "ftp://x", "http://x/path", "http://"])
def test_serve_refuses_an_origin_that_is_not_one(bad: str) -> None:
    with pytest.raises(ParameterError, match="must be an origin like http://host:8080"):
        parse_origin(bad)


@pytest.mark.parametrize("bad", [0, -3, True])
def test_serve_refuses_a_cap_below_one_browser(bad: int) -> None:
    with pytest.raises(ParameterError, match="whole number of browsers >= 1"):
        parse_max_browsers(bad)
