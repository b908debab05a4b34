"""Text from files shown as text: never as terminal codes, rich markup or Markdown.

A scenario's name, a lesson's title, a note or a message may hold anything a file holds:
``[/red]`` (rich markup), ``\\x1b[2J`` (a terminal code), ``**`` or ``<b>`` (Markdown, HTML).
Everything the lab prints or shows from a file goes through :func:`terminal` (the CLI) or
:func:`markdown` (the browser), which make it show as written.
"""

from __future__ import annotations

import re
import unicodedata

from rich.markup import escape


def visible(text: object) -> str:
    """``text`` with its control characters (terminal codes, bells, NULs; not line breaks
    or tabs) written as escapes (``\\x1b``), so they show instead of acting."""
    out = []
    for ch in str(text):
        if ch not in "\n\t" and unicodedata.category(ch) in ("Cc", "Cf") and ch != "\u200d":
            out.append(ch.encode("unicode_escape").decode("ascii"))
        else:
            out.append(ch)
    return "".join(out)


def terminal(text: object) -> str:
    """``text`` for a rich console: control characters visible, markup as literal text."""
    return escape(visible(text))


_MARKDOWN = re.compile(r"([\\`*_{}\[\]()#+\-.!|<>~])")


def markdown(text: object) -> str:
    """``text`` for a Markdown view: control characters visible, every Markdown or HTML
    character escaped, so it shows as written (line breaks kept)."""
    return _MARKDOWN.sub(r"\\\1", visible(text))
