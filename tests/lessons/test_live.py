"""Live figures of a running lesson (lab/lessons/live.py)."""

from __future__ import annotations

from matplotlib.figure import Figure

from lab.lessons import live


def test_a_figure_is_drawn_only_for_a_listener_and_only_inside_its_block():
    drawn: list[str] = []

    def draw() -> Figure:
        drawn.append("drawn")
        return Figure()

    live.show("nobody", draw)
    assert drawn == []  # headless: nothing is drawn
    heard: list[tuple[str, Figure]] = []
    with live.report_figures(lambda name, fig: heard.append((name, fig))):
        live.show("search", draw)
        live.show("search", draw)
    live.show("after", draw)
    assert [name for name, _ in heard] == ["search", "search"]
    assert all(isinstance(fig, Figure) for _, fig in heard) and len(drawn) == 2
