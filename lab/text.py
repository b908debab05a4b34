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


#: characters that start Markdown or HTML anywhere in a line, and those that start it at the
#: beginning of a line after a line break (a heading, a quote, a list item; the text itself
#: is placed inside a line: a table cell, a list item, bold)
_INLINE = re.compile(r"([\\`*_\[\]<>|~])")
_LEADING = re.compile(r"(?<=\n)([ \t]*)([#>+-]|\d+(?=\.))")


def markdown(text: object) -> str:
    """``text`` for a Markdown view: control characters visible, the characters that would
    start markup (emphasis, links, code, tables, HTML tags; headings and lists at a line's
    start) escaped, so it shows as written."""
    escaped = _INLINE.sub(r"\\\1", visible(text))

    def lead(m: re.Match[str]) -> str:  # "\#", "\-", or "12\." (a digit cannot be escaped)
        mark = m.group(2)
        return m.group(1) + (mark + "\\" if mark[0].isdigit() else "\\" + mark)

    return _LEADING.sub(lead, escaped)
