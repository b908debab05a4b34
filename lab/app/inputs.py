"""Number inputs that keep their word: sliders dragged live, text typed and read by the lab.

viser's number fields (Mantine's NumberInput, also the box beside each slider) act on every
keystroke and change what is typed on their own: "1e12" arrives as 1, 11, 112; "-0.05"
loses its sign ("-0" travels as 0, and the box then shows "0"); letters vanish; a value
outside the field's range is clamped when the field loses focus. So every number the lab
reads is typed in a plain text box (viser's TextInput sends the text as it is) and parsed
here, and a slider's own box is hidden (:data:`STYLE`) in favour of the text box below it:

- :class:`LiveNumber`, a slider and its box for a value that flies live (mass, CG, inertia,
  L1 tuning, the response to commands). A dragged slider is applied at once and then at
  most every :data:`DRAG_PERIOD` s (:class:`~lab.app.pacing.Pacer`); typed text once it
  has not changed for :data:`TYPING_PAUSE` s, so the flight never gets a value mid-typing
  (text on its way to a number, like "" or "0.", waits :data:`UNFINISHED_PAUSE` s).
  A refused value (the core's :class:`~lab.model.errors.ParameterError`, or text that is
  not a number) leaves the flight, the slider and the box as they were; the notification
  says why. A value applied otherwise than typed is shown as it was applied.
- :class:`NumberBox`, one number or a vector typed for a button (hover point, push force,
  payload), read when the button is pressed.

Both report through the view's :class:`~lab.app.controls.Actions` (``run``, ``notify``);
a view ticks its pending :class:`LiveNumber` from the display thread (:class:`Ticker`).
"""

from __future__ import annotations

import math
import re
import threading
import time
from collections.abc import Callable, Sequence

import viser

from lab.app.pacing import NOTHING, Pacer
from lab.model.errors import ParameterError

#: typed text is read once it has stood this long [s]
TYPING_PAUSE = 1.2
#: text that is still on its way to a number ("", "-", "0.", "1e") waits this long before
#: the box shows the flown value again [s]
UNFINISHED_PAUSE = 4.0
#: a dragged slider is applied at most this often [s]
DRAG_PERIOD = 0.1
#: a refused drag snaps back once the slider has been still this long [s]
RESTORE_PAUSE = 0.4

#: page style: a slider's own number box is hidden (the lab's text box below it takes typed
#: values); wide Markdown tables scroll sideways instead of being cut off by the panel
STYLE = """<style>
.mantine-Slider-root + div { display: none !important; }
.mantine-Paper-root table:not(.u-legend) {
  display: block; overflow-x: auto; max-width: 100%; font-size: 0.8em;
}
</style>"""


def set_markdown(handle: viser.GuiMarkdownHandle, text: str) -> None:
    """Show ``text`` in a Markdown element unless it shows it already (viser parses the
    Markdown again on every assignment, even of the same text)."""
    if handle.content != text:
        handle.content = text


def fmt(value: float) -> str:
    """A number as a box shows it: up to 6 significant digits, no trailing zeros."""
    return f"{value:.6g}"


def parse_numbers(text: str, n: int, what: str) -> tuple[float, ...]:
    """``n`` numbers from typed text ("0.45", "1e-3", "0, 0, 1" or "[0 0 1]").

    Raises:
        ParameterError: the text is not ``n`` numbers (it names what was typed).
    """
    parts = [p for p in re.split(r"[\s,;]+", text.strip().strip("[]()")) if p]
    if len(parts) != n:
        need = "a number" if n == 1 else f"{n} numbers separated by commas"
        raise ParameterError(what, text, f"needs {need}")
    values = []
    for p in parts:
        try:
            values.append(float(p))
        except ValueError:
            raise ParameterError(what, text, f"'{p}' is not a number") from None
    return tuple(values)


def unfinished(text: str) -> bool:
    """Whether typed text is still on its way to a number: empty, a sign, a trailing "."
    or exponent ("", "-", "0.", "1e", "2e-")."""
    t = text.strip()
    return t in ("", "-", "+", ".") or t.endswith((".", "e", "E", "e-", "E-", "e+", "E+"))


def refusal(what: str, reason: str) -> tuple[str, str]:
    """Title and body of the notification for a refused value."""
    return f"Not applied: {what}", f"{reason}. Nothing changed: the flight goes on as it was."


class Ticker:
    """The live numbers of one browser that wait for their time (a typing pause, the end of
    a drag); the display thread calls :meth:`tick` every frame."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._waiting: set[LiveNumber] = set()

    def add(self, number: LiveNumber) -> None:
        with self._lock:
            self._waiting.add(number)

    def tick(self, now: float | None = None) -> None:
        """Hand on what is due (``now`` [s], monotonic; default the clock now)."""
        if not self._waiting:
            return
        now = time.monotonic() if now is None else now
        with self._lock:
            waiting = list(self._waiting)
        done = [n for n in waiting if not n.tick(now)]
        with self._lock:
            self._waiting.difference_update(done)


class LiveNumber:
    """A slider and a text box for one number that flies live.

    Args:
        gui: the browser's GUI API.
        ticker: the browser's :class:`Ticker`.
        label: the slider's label (name and unit).
        lo, hi, step: the slider's range and step.
        value: the value now.
        apply: tries a value on the flight; returns whether it was applied (when it was
            not, it has already said why).
        notify: shows a notification (title, body, color) in the browser.
        read: the value the flight has now, to show what was applied (default: the value
            applied).
        hint: the slider's tooltip.
        visible: shown at first.
    """

    def __init__(
        self,
        gui: viser.GuiApi,
        ticker: Ticker,
        label: str,
        lo: float,
        hi: float,
        step: float,
        value: float,
        apply: Callable[[float], bool],
        notify: Callable[[str, str, str], None],
        read: Callable[[], float] | None = None,
        hint: str | None = None,
        visible: bool = True,
    ) -> None:
        self.label = label
        self.ticker = ticker
        self.apply = apply
        self.notify = notify
        self.read = read
        self.step = step
        self.lock = threading.RLock()
        #: the value flown now (what the slider and the box show when nobody moves them)
        self.current = float(value)
        lo, hi = min(lo, self.current), max(hi, self.current)
        self.slider = gui.add_slider(label, lo, hi, step, self.current, hint=hint, visible=visible)
        self.box = gui.add_text("", fmt(self.current), visible=visible)
        self._drag = Pacer(DRAG_PERIOD, leading=True)
        self._typed = Pacer(TYPING_PAUSE, leading=False)
        self._snap_back = False
        self.slider.on_update(self._dragged)
        self.box.on_update(self._typing)

    # ------------------------------------------------------------------ browser events
    def _dragged(self, event: viser.GuiEvent) -> None:
        if event.client is None:  # our own assignment (see docs/viser-notes.md)
            return
        value = self._drag.offer(float(self.slider.value), time.monotonic())
        if value is not NOTHING:
            self._try(float(value), dragged=True)  # type: ignore[arg-type]
        self.ticker.add(self)

    def _typing(self, event: viser.GuiEvent) -> None:
        if event.client is None:
            return
        self._typed.offer(self.box.value, time.monotonic())
        self.ticker.add(self)

    def tick(self, now: float) -> bool:
        """Apply what is due; return whether something still waits."""
        dragged = self._drag.due(now)
        if dragged is not NOTHING:
            self._try(float(dragged), dragged=True)  # type: ignore[arg-type]
        pause = UNFINISHED_PAUSE if unfinished(str(self._typed.peek())) else None
        typed = self._typed.due(now, pause)
        if typed is not NOTHING:
            self._typed_text(str(typed))
        with self.lock:
            if self._snap_back and now - self._drag.last_change >= RESTORE_PAUSE:
                self._snap_back = False
                self._show_current()
            return self._drag.pending or self._typed.pending or self._snap_back

    # ------------------------------------------------------------------ applying
    def _typed_text(self, text: str) -> None:
        try:
            (value,) = parse_numbers(text, 1, self.label)
        except ParameterError as exc:
            self.notify(*refusal(f"{self.label} = '{text}'", exc.reason), "red")
            with self.lock:
                self._show_current()
            return
        self._try(value, dragged=False, typed=text)

    def _try(self, value: float, dragged: bool, typed: str | None = None) -> None:
        with self.lock:
            if self.apply(value):
                flown = float(self.read()) if self.read is not None else value
                self.current = flown
                if dragged:
                    self._snap_back = False
                    self.box.value = fmt(flown)
                else:
                    self._show_current()
                if not math.isclose(flown, value, rel_tol=1e-9, abs_tol=1e-12):
                    self.notify(
                        f"Applied as {fmt(flown)}: {self.label}",
                        f"You gave {typed if typed is not None else fmt(value)}; the flight "
                        f"takes {fmt(flown)}.",
                        "blue",
                    )
            elif dragged:
                self._snap_back = True  # back to the flown value once the drag has stopped
                self.ticker.add(self)
            else:
                self._show_current()

    # ------------------------------------------------------------------ showing
    def _show_current(self) -> None:
        v = self.current
        if v < self.slider.min or v > self.slider.max:
            self.slider.min, self.slider.max = min(self.slider.min, v), max(self.slider.max, v)
        self.slider.value = v
        self.box.value = fmt(v)

    @property
    def busy(self) -> bool:
        """The user is moving or typing it (the lab then leaves it alone)."""
        return self._drag.pending or self._typed.pending or self._snap_back

    def show(self, value: float) -> None:
        """Show a value the flight took from elsewhere (a reset, another browser, a lesson);
        left alone while the user is dragging or typing, or while a value is being applied
        (which shows the flown value itself). Never waits: the display thread calls it."""
        if not self.lock.acquire(blocking=False):
            return
        try:
            if self.busy:
                return
            self.current = float(value)
            self._show_current()
        finally:
            self.lock.release()

    def set_range(self, lo: float, hi: float) -> None:
        """The slider's range (it always includes the value flown now); never waits."""
        if not self.lock.acquire(blocking=False):
            return
        try:
            if self.busy:
                return
            lo, hi = min(lo, self.current), max(hi, self.current)
            if (lo, hi) != (self.slider.min, self.slider.max):
                self.slider.min, self.slider.max = lo, hi
        finally:
            self.lock.release()

    @property
    def visible(self) -> bool:
        return self.slider.visible

    @visible.setter
    def visible(self, on: bool) -> None:
        self.slider.visible = on
        self.box.visible = on

    @property
    def disabled(self) -> bool:
        return self.slider.disabled

    @disabled.setter
    def disabled(self, off: bool) -> None:
        self.slider.disabled = off
        self.box.disabled = off


class NumberBox:
    """One number or a vector typed in a text box and read when a button is pressed.

    Args:
        gui: the browser's GUI API.
        label: the box's label (name and unit).
        value: the value shown first (a number, or a sequence for a vector).
        hint: the box's tooltip.
    """

    def __init__(
        self,
        gui: viser.GuiApi,
        label: str,
        value: float | Sequence[float],
        hint: str | None = None,
        visible: bool = True,
    ) -> None:
        self.label = label
        self.n = 1 if isinstance(value, int | float) else len(value)
        self.box = gui.add_text(label, self._text(value), hint=hint, visible=visible)

    def _text(self, value: float | Sequence[float]) -> str:
        if isinstance(value, int | float):
            return fmt(float(value))
        return ", ".join(fmt(float(v)) for v in value)

    def read(self, notify: Callable[[str, str, str], None]) -> tuple[float, ...] | None:
        """The numbers typed, or None (and a notification saying why) if they are not."""
        try:
            return parse_numbers(self.box.value, self.n, self.label)
        except ParameterError as exc:
            notify(*refusal(f"{self.label} = '{self.box.value}'", exc.reason), "red")
            return None

    def show(self, value: float | Sequence[float]) -> None:
        """Show a value (set by the lab)."""
        self.box.value = self._text(value)

    @property
    def visible(self) -> bool:
        return self.box.visible

    @visible.setter
    def visible(self, on: bool) -> None:
        self.box.visible = on

    @property
    def disabled(self) -> bool:
        return self.box.disabled

    @disabled.setter
    def disabled(self, off: bool) -> None:
        self.box.disabled = off
