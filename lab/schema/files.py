"""Reading the lab's input files: regular files only, TOML parsed safely, keys found by line.

A file is opened without blocking and read only if it is a regular file, so a FIFO named
``flight.toml`` is refused instead of hanging the reader, and a folder or a device is named
as what it is. TOML that nests deeper than Python's parser can follow is refused with a
message, not a ``RecursionError``.
"""

from __future__ import annotations

import os
import re
import stat
import tomllib
from pathlib import Path
from typing import Any

from lab.model.errors import NO_VALUE, InputFileError

#: what :func:`read_text` says a file is that is not a regular file
_KINDS = (
    (stat.S_ISDIR, "a folder"),
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


def file_kind(mode: int) -> str:
    """What a file of this ``st_mode`` is, in words ("a folder", "a FIFO (named pipe)")."""
    return next((what for test, what in _KINDS if test(mode)), "not a regular file")


def read_text(
    path: str | Path, max_bytes: int, error: type[InputFileError] = InputFileError
) -> str:
    """The UTF-8 text of the regular file ``path`` (at most ``max_bytes`` bytes).

    Raises:
        InputFileError (or ``error``): the file is missing, is not a regular file (a folder,
            a FIFO, a device), is larger than ``max_bytes``, or is not UTF-8 text.
    """
    where = str(path)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)  # a FIFO opens without a writer
    except FileNotFoundError:
        raise error(where, "file", NO_VALUE, "no such file") from None
    except OSError as exc:
        raise error(where, "file", NO_VALUE, f"cannot be opened ({exc.strerror})") from None
    try:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            raise error(where, "file", NO_VALUE, f"is {file_kind(mode)}, not a regular file")
        with os.fdopen(fd, "rb", closefd=False) as fh:
            data = fh.read(max_bytes + 1)
    except OSError as exc:
        raise error(where, "file", NO_VALUE, f"cannot be read ({exc.strerror})") from None
    finally:
        os.close(fd)
    if len(data) > max_bytes:
        raise error(where, "file", NO_VALUE, f"is larger than {max_bytes} bytes")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(
            where, "file", NO_VALUE, f"cannot be read (UnicodeDecodeError: not UTF-8 text: {exc})"
        ) from None


def parse_toml(
    text: str, path: str, error: type[InputFileError] = InputFileError, line_offset: int = 0
) -> dict[str, Any]:
    """The TOML document ``text`` as data.

    Raises:
        InputFileError (or ``error``): not valid TOML (with the parser's line), or nested
            too deeply to parse.
    """
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        m = re.search(r"line (\d+)", str(exc))
        line = int(m.group(1)) + line_offset if m else None
        raise error(path, "file", NO_VALUE, f"not valid TOML ({exc})", line) from None
    except RecursionError:
        raise error(
            path, "file", NO_VALUE, "not valid TOML here: its tables or lists nest too deeply"
        ) from None


def _strip_index(name: str) -> str:
    return re.sub(r"\[\d+\]", "", name)


def line_of(text: str, dotted: str, table: str = "", line_offset: int = 0) -> int | None:
    """Best-effort line (1-based, counted in the whole file) of the key ``dotted``
    (``"vehicle.mass"``, ``"events[1].duration"``) in the TOML ``text``.

    The key's last part is looked for after its table's header (the ``[[events]]`` header
    of the i-th event for ``events[i].key``); a table written inline
    (``steps = [{ t = 1.0, ... }]``) is found at its own key. ``table`` names the table the
    document sits in within a larger file (``"scenario"`` in a lesson's front matter), whose
    ``text`` starts ``line_offset`` lines into the file. None if the key is not written.
    """
    lines = text.splitlines()
    parts = [p for p in re.split(r"\.(?![^\[]*\])", dotted) if p]
    if not parts:
        return None
    tables = ([table] if table else []) + parts[:-1]
    start, end = 0, len(lines)
    for depth in range(1, len(tables) + 1):
        name = ".".join(_strip_index(t) for t in tables[:depth])
        index = re.search(r"\[(\d+)\]$", tables[depth - 1])
        header = re.compile(r"^\s*\[\[?\s*" + re.escape(name) + r"\s*\]\]?\s*(#.*)?$")
        hits = [i for i in range(start, len(lines)) if header.match(lines[i])]
        k = int(index.group(1)) if index else 0
        if len(hits) <= k:
            # not a table of its own: an inline table or list, found at its key
            return _key_line(lines, _strip_index(tables[depth - 1]), start, end, line_offset)
        start = hits[k] + 1
        end = next(
            (i for i in range(start, len(lines)) if re.match(r"^\s*\[", lines[i])), len(lines)
        )
    found = _key_line(lines, _strip_index(parts[-1]), start, end, line_offset)
    if found is None:  # the key may name a table of its own: its header's line
        name = ".".join(_strip_index(t) for t in [*tables, parts[-1]])
        index = re.search(r"\[(\d+)\]$", parts[-1])
        header = re.compile(r"^\s*\[\[?\s*" + re.escape(name) + r"\s*\]\]?\s*(#.*)?$")
        hits = [i for i in range(len(lines)) if header.match(lines[i])]
        k = int(index.group(1)) if index else 0
        found = hits[k] + 1 + line_offset if len(hits) > k else None
    return found


def _key_line(lines: list[str], key: str, start: int, end: int, offset: int) -> int | None:
    pat = re.compile(r"(^|[\s{,])\"?" + re.escape(key) + r"\"?\s*=")
    for i in range(start, min(end, len(lines))):
        if pat.search(lines[i]):
            return i + 1 + offset
    return None


def split_front_matter(
    text: str, path: str, error: type[InputFileError] = InputFileError
) -> tuple[str, str]:
    """A lesson file's front matter (the TOML between its first two ``+++`` lines) and the
    text after it.

    Raises:
        InputFileError (or ``error``): the file does not start with ``+++``, or has no
            closing ``+++`` line.
    """
    lines = text.splitlines()
    if not lines or lines[0].strip() != "+++":
        raise error(path, "front matter", NO_VALUE, "a lesson starts with a '+++' line", 1)
    try:
        end = next(i for i in range(1, len(lines)) if lines[i].strip() == "+++")
    except StopIteration:
        raise error(path, "front matter", NO_VALUE, "no closing '+++' line") from None
    return "\n".join(lines[1:end]), "\n".join(lines[end + 1 :])
