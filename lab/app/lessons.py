"""The Lesson tab: choose a lesson, read its sheet, run it, see its table beside the thesis's.

A compare-lesson flies live (:meth:`~lab.app.session.FlightSession.start_lesson`): its
controllers side by side, the vehicle and the ghosts in thesis colours, with a progress
bar; its table appears when every flight has ended. Any other lesson runs headless in a
worker thread (:func:`lab.lessons.runner.run_lesson`, an animated progress bar while it
runs); its tables, notes and figures appear when it is done.
"""

from __future__ import annotations

from concurrent.futures import Executor

import numpy as np
import viser

from lab.app.controls import Actions, _from_browser
from lab.app.lesson_flights import is_compare, result_markdown, uses_scenario, with_vehicle
from lab.app.overlays import LANE_SPACING
from lab.app.session import FlightSession, Snapshot
from lab.lessons.lesson_file import LESSON_DIR, Lesson, load_lesson, load_lesson_by_name
from lab.model.errors import ParameterError

NO_LESSON = "(no lesson found)"


def lesson_names() -> tuple[str, ...]:
    """Names of the readable lessons, in course order (a broken file is skipped)."""
    names = []
    for path in sorted(LESSON_DIR.glob("*.md")):
        if not path.name[0].isdigit():
            continue
        try:
            names.append(load_lesson(path).name)
        except ParameterError:
            continue
    return tuple(names)


def demote_headings(markdown: str, levels: int = 2) -> str:
    """Markdown with every heading ``levels`` deeper (a lesson's "# Title" fits a side panel)."""
    out = []
    fenced = False
    for line in markdown.splitlines():
        if line.lstrip().startswith("```"):
            fenced = not fenced
        if not fenced and line.startswith("#"):
            line = "#" * levels + line
        out.append(line)
    return "\n".join(out)


def figure_image(fig: object, dpi: int = 60) -> np.ndarray:
    """A matplotlib figure rendered to an RGB array (H, W, 3) uint8."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)  # type: ignore[arg-type]
    fig.set_dpi(dpi)  # type: ignore[attr-defined]
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()


class LessonTab:
    """The Lesson tab of one browser.

    Args:
        gui: the browser's GUI API (inside the tab).
        actions: the browser's view.
        jobs: where headless lessons run.
        initial: the lesson to show first (``l1lab serve --lesson NAME``).
    """

    def __init__(
        self, gui: viser.GuiApi, actions: Actions, jobs: Executor, initial: str | None = None
    ) -> None:
        self.gui = gui
        self.actions = actions
        self.jobs = jobs
        names = lesson_names() or (NO_LESSON,)
        first = initial if initial in names else names[0]
        self.choice = gui.add_dropdown("lesson", names, initial_value=first)
        self.title = gui.add_markdown("")
        self.quick = gui.add_checkbox("quick run (short flights)", False)
        self.mine = gui.add_checkbox(
            "with my vehicle",
            False,
            hint="fly the lesson with the vehicle of the Vehicle tab (mass, CG, inertia, "
            "rigid payloads) instead of the nominal AR.Drone",
        )
        self.run = gui.add_button("Run lesson", icon=viser.Icon.PLAYER_PLAY)
        self.end = gui.add_button("End lesson", icon=viser.Icon.PLAYER_STOP, visible=False)
        self.progress = gui.add_progress_bar(0.0, visible=False)
        self.results = gui.add_markdown("")
        self.replay = gui.add_button(
            "Replay its flights", icon=viser.Icon.PLAYER_PLAY, visible=False
        )
        self.figures = gui.add_folder("Lesson figures", visible=False)
        with gui.add_folder("Lesson sheet", expand_by_default=True):
            self.body = gui.add_markdown("")
        self._images: list[viser.GuiImageHandle] = []
        self._flights: dict[str, object] = {}
        self._shown: object = None
        self._busy = False
        self.show_lesson(first)

        self.choice.on_update(lambda _: self.show_lesson(self.choice.value))
        self.run.on_click(lambda e: _from_browser(e) and self.start())
        self.end.on_click(
            lambda e: _from_browser(e) and actions.run(lambda s: s.end_lesson(), "end lesson")
        )
        self.replay.on_click(
            lambda e: (
                _from_browser(e) and actions.run(lambda s: s.start_replay(self._flights), "replay")
            )  # type: ignore[arg-type]
        )

    def lesson(self) -> Lesson | None:
        """The chosen lesson (None if it cannot be read)."""
        name = self.choice.value
        if name == NO_LESSON:
            return None
        try:
            # the value comes from the browser: only a lesson of the lessons folder, by name
            return load_lesson_by_name(name)
        except ParameterError as exc:
            self.actions.notify(f"Lesson {name} cannot be read", str(exc), "red")
            return None

    def show_lesson(self, name: str) -> None:
        """Show the lesson's title and sheet (Markdown)."""
        lesson = self.lesson() if name != NO_LESSON else None
        if lesson is None:
            self.title.content = "_no lesson_"
            self.body.content = ""
            return
        how = (
            "flies its controllers side by side"
            if is_compare(lesson)
            else "runs headless, then shows its tables"
        )
        if is_compare(lesson):
            how += f" (each ghost in its own lane, {LANE_SPACING:g} m apart along x)"
        self.title.content = f"**{lesson.title}**\n\n_Run lesson_ {how}."
        self.body.content = demote_headings(lesson.body)

    def start(self) -> None:
        """Run the chosen lesson (live for a compare-lesson, headless otherwise)."""
        lesson = self.lesson()
        if lesson is None or self._busy:
            return
        quick = bool(self.quick.value)
        if self.mine.value and uses_scenario(lesson):
            s = self.actions.session
            with s.lock:
                truth = s.flight.truth_now()
            lesson = with_vehicle(lesson, truth)
        self.results.content = ""
        self.replay.visible = False
        self._clear_figures()
        if is_compare(lesson):
            self.actions.run(lambda s: s.start_lesson(lesson, quick), f"lesson {lesson.name}")
            return
        self._busy = True
        self.progress.visible = True
        self.progress.animated = True
        self.progress.value = 100.0
        self.results.content = f"running **{lesson.title}** headless..."
        self.jobs.submit(self._headless, lesson, quick)

    def _headless(self, lesson: Lesson, quick: bool) -> None:
        from lab.lessons.runner import run_lesson

        try:
            result = run_lesson(lesson, quick=quick)
            self.results.content = result_markdown(result)
            self._flights = dict(result.flights)
            self.replay.visible = bool(self._flights)
            images = [(k, figure_image(f)) for k, f in result.figures.items()]
            with self.figures:
                self._images = [self.gui.add_image(img, label=k) for k, img in images]
            self.figures.visible = bool(images)
            self.actions.notify(
                "Lesson finished", f"{lesson.title}: the table is in the Lesson tab"
            )
        except Exception as exc:  # an experiment still being written, or a failing one
            self.results.content = f"**the lesson could not run**: {exc!r}"
            self.actions.notify(f"Lesson {lesson.name} failed", repr(exc), "red")
        finally:
            self._busy = False
            self.progress.visible = False
            self.progress.animated = False

    def _clear_figures(self) -> None:
        for img in self._images:
            img.remove()
        self._images = []
        self.figures.visible = False

    def show(self, snap: Snapshot, session: FlightSession) -> None:
        """Progress of a live lesson, and its table once it has ended."""
        run = session.lesson
        self.end.visible = run is not None
        if run is None:
            if not self._busy:
                self.progress.visible = False
            return
        self.progress.visible = not run.done
        if snap.lesson_progress is not None:
            self.progress.value = round(100.0 * snap.lesson_progress, 1)
        if run.done and self._shown is not run:
            self._shown = run
            self.results.content = run.results
            self.actions.notify(
                "Lesson finished", f"{run.lesson.title}: the table is in the Lesson tab"
            )
        elif not run.done and self._shown is not None and self._shown is not run:
            self._shown = None
