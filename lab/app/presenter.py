"""Presenter mode: who presents the shared flight, who follows it, who flies their own.

Two ways to present:

- from a browser ("Present my flight to everyone"): that browser's flight is shown in every
  browser; only it can stop presenting;
- ``l1lab serve --presenter`` (``fixed``): one shared flight from the start, presented by
  the first browser opened on the lab's own machine (the projector's), and by the next one
  there if it closes; no browser can stop it.

Only the presenter changes the shared flight. A follower watches it (and moves its own
camera), and can fly its own flight instead ("Fly my own flight") and come back ("Follow
the presenter"). This module decides; the server binds the views. No viser here.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

#: what a browser may ask for
REQUESTS = ("present", "stop", "own", "follow")


@dataclass(frozen=True)
class Mode:
    """One browser's place in the classroom.

    Attributes:
        text: the Classroom line (Markdown).
        buttons: the presenter buttons it is offered (a subset of :data:`REQUESTS`).
        shared: it shows the shared flight.
        in_control: it may change the flight it shows.
    """

    text: str
    buttons: tuple[str, ...]
    shared: bool
    in_control: bool


class Classroom:
    """The presenter state of the lab's browsers (thread-safe).

    Args:
        fixed: ``serve --presenter``: the shared flight always exists, and the first
            browser on the lab's machine presents it.
    """

    def __init__(self, fixed: bool = False) -> None:
        self.fixed = fixed
        self._lock = threading.Lock()
        self._browsers: list[int] = []  # in the order they came
        self._local: set[int] = set()
        self._own: set[int] = set()  # followers flying their own flight
        self._presenter: int | None = None  # who presents from a browser (not fixed)

    @property
    def presenter(self) -> int | None:
        """The presenting browser, or None."""
        with self._lock:
            return self._presenter_locked()

    def _presenter_locked(self) -> int | None:
        if self.fixed:
            return next((b for b in self._browsers if b in self._local), None)
        return self._presenter

    @property
    def presenting(self) -> bool:
        """A shared flight is shown."""
        return self.fixed or self.presenter is not None

    def join(self, browser: int, local: bool) -> None:
        """A browser came (``local``: from the lab's own machine)."""
        with self._lock:
            self._browsers.append(browser)
            if local:
                self._local.add(browser)

    def leave(self, browser: int) -> None:
        """A browser left; if it presented from a browser, presenting stops."""
        with self._lock:
            if browser in self._browsers:
                self._browsers.remove(browser)
            self._local.discard(browser)
            self._own.discard(browser)
            if self._presenter == browser:
                self._presenter = None
                self._own.clear()

    def request(self, browser: int, what: str) -> str | None:
        """Do what a browser asks (one of :data:`REQUESTS`); None, or why it cannot."""
        with self._lock:
            presenter = self._presenter_locked()
            if what == "present":
                if self.fixed:
                    return "This lab was started with one shared flight (serve --presenter)."
                if presenter is not None and presenter != browser:
                    return f"Browser {presenter} presents now; only it can stop presenting."
                self._presenter = browser
                self._own.clear()
            elif what == "stop":
                if self.fixed:
                    return "This lab was started with one shared flight (serve --presenter)."
                if presenter != browser:
                    return "Only the presenter can stop presenting."
                self._presenter = None
                self._own.clear()
            elif what == "own":
                if presenter is None or presenter == browser:
                    return "Nobody else presents: you fly your own flight."
                self._own.add(browser)
            elif what == "follow":
                if presenter is None and not self.fixed:
                    return "Nobody presents now."
                self._own.discard(browser)
            else:
                return f"unknown request {what!r}"
            return None

    def mode(self, browser: int) -> Mode:
        """What a browser shows and may do."""
        with self._lock:
            presenter = self._presenter_locked()
            n = len(self._browsers)
            if not self.fixed and presenter is None:
                return Mode("Your own flight (other browsers fly their own).", ("present",),
                            shared=False, in_control=True)  # fmt: skip
            if browser == presenter:
                others = f"{n - 1} other browser(s)"
                if self.fixed:
                    return Mode(f"**You present** the shared flight to {others}.", (),
                                shared=True, in_control=True)  # fmt: skip
                return Mode(f"**You present** your flight to {others}.", ("stop",),
                            shared=True, in_control=True)  # fmt: skip
            if browser in self._own:
                return Mode(
                    "**Your own flight** while the presenter presents. 'Follow the presenter' "
                    "shows the shared flight again.",
                    ("follow",),
                    shared=False,
                    in_control=True,
                )
            who = "the presenter" if presenter is None else f"browser {presenter}"
            return Mode(
                f"**Following** the flight of {who}: you watch it (and move your camera); only "
                "the presenter changes it. 'Fly my own flight' lets you try things yourself.",
                ("own",),
                shared=True,
                in_control=False,
            )
