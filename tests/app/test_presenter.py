"""Presenter mode's roles without a browser: who presents, who follows, who controls
(lab.app.presenter)."""

from __future__ import annotations

from lab.app.presenter import Classroom


def test_only_the_presenter_controls_and_stops_the_shared_flight() -> None:
    room = Classroom()
    for b in (1, 2, 3):
        room.join(b, local=True)
    assert all(room.mode(b).in_control and not room.mode(b).shared for b in (1, 2, 3))
    assert room.request(1, "present") is None
    assert room.mode(1).in_control and room.mode(1).buttons == ("stop",)
    follower = room.mode(2)
    assert follower.shared and not follower.in_control and follower.buttons == ("own",)
    assert "Only the presenter" in (room.request(2, "stop") or "")
    assert room.request(2, "present") is not None  # cannot take over
    assert room.request(2, "own") is None  # back to its own flight, in control
    assert (
        not room.mode(2).shared and room.mode(2).in_control and room.mode(2).buttons == ("follow",)
    )
    assert room.request(2, "follow") is None and room.mode(2).shared
    room.leave(1)  # the presenter closes its tab: everyone flies their own again
    assert room.presenter is None and not room.mode(2).shared and room.mode(3).in_control


def test_serve_presenter_fixes_the_first_browser_on_the_labs_machine() -> None:
    room = Classroom(fixed=True)
    room.join(1, local=False)  # a student's laptop
    room.join(2, local=True)  # the projector's browser
    room.join(3, local=True)
    assert room.presenter == 2
    assert room.mode(2).in_control and room.mode(2).buttons == ()
    assert not room.mode(1).in_control and not room.mode(3).in_control
    assert room.request(2, "stop") is not None and room.request(1, "present") is not None
    room.leave(2)
    assert room.presenter == 3 and room.mode(3).in_control
