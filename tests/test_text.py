"""Text from files is shown as written: no terminal codes, no rich markup, no Markdown."""

from __future__ import annotations

import io

from rich.console import Console

from lab.text import markdown, terminal, visible


def test_terminal_codes_are_shown_not_obeyed():
    assert visible("a\x1b[31mb\x07\tc\n") == "a\\x1b[31mb\\x07\tc\n"


def test_rich_markup_from_a_file_prints_as_written():
    out = io.StringIO()
    Console(file=out, width=200, color_system=None).print(terminal("a[/red]b[bold]c\x1b[2J"))
    assert out.getvalue().strip() == "a[/red]b[bold]c\\x1b[2J"


def test_markdown_from_a_file_shows_as_written():
    text = "**T** <b>x</b> [l](u) | `c`\n# head\n- item\n12. x"  # shown inside a line
    shown = markdown(text)
    assert "\\*\\*T\\*\\*" in shown and "\\<b\\>" in shown and "\\[l\\]" in shown
    assert shown.splitlines()[1:] == ["\\# head", "\\- item", "12\\. x"]
    assert markdown("0.233 m, Fig. 7.5 (a-b)") == "0.233 m, Fig. 7.5 (a-b)"  # plain text stays
