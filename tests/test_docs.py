"""What the code cites lives in the repository: every docs/ citation leads somewhere.

Comments, docstrings, lesson sheets and data files cite the project's own documents as
``docs/<file>.md §N`` (or ``docs/<file>.md#anchor``). Each cited file must exist and have
the cited section; no file may cite notes that are not part of the repository; and the
tests and sections that the documents themselves name must exist too.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
SOURCES = ("lab", "tests", "lessons", "benchmarks", "scripts", "assets")
TOP_LEVEL = ("README.md", "Makefile", "pyproject.toml")
SUFFIXES = {".py", ".md", ".toml", ".txt", ".cfg", ".ini", ".sh", ""}

#: a citation: the file, then a section list (§3, §1-§3, §6, §7) or an anchor
CITATION = re.compile(
    r"docs/(?P<file>[A-Za-z0-9_.-]+?\.md)"
    r"(?:#(?P<anchor>[A-Za-z0-9_-]+)|(?P<sections>\s+§\d+(?:\s*(?:-|,|and|to)\s*§?\d+)*))?"
)
#: notes that were never part of the repository (written so that this file does not match)
FOREIGN = re.compile(
    r"(?<!docs/)\b(?:thesis|ilc|viser)-notes\b|\bILC notes\b|\bardrone-dynamics\b"
    r"|\bAR\.?Drone notes\b|\bplugin-design\b|\.\./shared\b|/work/" + "shared\\b",
    re.IGNORECASE,
)
HEADING = re.compile(r"^#{1,6}\s+(?P<title>.+?)\s*$", re.MULTILINE)
TEST_REF = re.compile(r"(?P<file>tests/[\w/]+\.py)?::(?P<name>test_\w+)")


def source_files() -> list[Path]:
    files = [ROOT / name for name in TOP_LEVEL if (ROOT / name).is_file()]
    for folder in SOURCES:
        for path in sorted((ROOT / folder).rglob("*")):
            if path.is_file() and path.suffix in SUFFIXES and "__pycache__" not in path.parts:
                files.append(path)
    return files


def slug(title: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"[^\w\s-]", "", title.strip().lower())
    return re.sub(r"\s", "-", text)


def sections(doc: Path) -> tuple[set[int], set[str]]:
    """The numbered sections (headings "N. ...") and the anchors of a document."""
    numbers, anchors = set(), set()
    for m in HEADING.finditer(doc.read_text(encoding="utf-8")):
        title = m.group("title")
        anchors.add(slug(title))
        number = re.match(r"§?\s*(\d+)[.)]?\s", title)
        if number:
            numbers.add(int(number.group(1)))
    return numbers, anchors


def cited_numbers(text: str) -> set[int]:
    """Section numbers of "§1", "§1-§3", "§6, §7", "§2 to §4"."""
    out: set[int] = set()
    for lo, hi in re.findall(r"§?(\d+)(?:\s*(?:-|to)\s*§?(\d+))?", text):
        a = int(lo)
        out.update(range(a, int(hi) + 1) if hi else [a])
    return out


def citations() -> list[tuple[str, str, str | None, set[int]]]:
    """(where, docs file, anchor, section numbers) for every citation in the sources."""
    found = []
    for path in source_files():
        text = path.read_text(encoding="utf-8", errors="replace")
        for m in CITATION.finditer(text):
            line = text.count("\n", 0, m.start()) + 1
            where = f"{path.relative_to(ROOT)}:{line}"
            numbers = cited_numbers(m.group("sections") or "")
            found.append((where, m.group("file"), m.group("anchor"), numbers))
    return found


def test_the_sources_cite_the_docs_at_all():
    """The scan finds the citations (a broken pattern would make the next test vacuous)."""
    cited = {file for _, file, _, _ in citations()}
    assert {"thesis-errata.md", "conventions.md", "ilc.md", "viser-notes.md"} <= cited


def test_every_cited_file_and_section_exists():
    problems = []
    for where, file, anchor, numbers in citations():
        doc = DOCS / file
        if not doc.is_file():
            problems.append(f"{where}: docs/{file} does not exist")
            continue
        have_numbers, have_anchors = sections(doc)
        for n in sorted(numbers - have_numbers):
            problems.append(f"{where}: docs/{file} has no section {n}")
        if anchor is not None and anchor not in have_anchors:
            problems.append(f"{where}: docs/{file} has no heading #{anchor}")
    assert not problems, "\n".join(problems)


def test_nothing_cites_notes_outside_the_repository():
    hits = []
    for path in source_files():
        if path == Path(__file__).resolve():
            continue
        text = path.read_text(encoding="utf-8", errors="replace")
        for m in FOREIGN.finditer(text):
            line = text.count("\n", 0, m.start()) + 1
            hits.append(f"{path.relative_to(ROOT)}:{line}: {m.group(0)!r}")
    assert not hits, "cite docs/ instead of:\n" + "\n".join(hits)


@pytest.mark.parametrize("doc", sorted(DOCS.glob("*.md")), ids=lambda p: p.name)
def test_the_docs_name_only_tests_and_sections_that_exist(doc: Path):
    """Links between the documents, and the tests they name as pinning a statement.

    ``tests/x.py::test_name`` names a test; a bare ``::test_name`` one of the file named
    last before it.
    """
    text = doc.read_text(encoding="utf-8")
    problems = []
    for target, anchor in re.findall(r"\]\(([A-Za-z0-9_.-]+\.md)(?:#([\w-]+))?\)", text):
        if not (DOCS / target).is_file():
            problems.append(f"links to {target}, which does not exist")
        elif anchor and anchor not in sections(DOCS / target)[1]:
            problems.append(f"links to {target}#{anchor}, which has no such heading")
    current = None
    for m in TEST_REF.finditer(text):
        current = m.group("file") or current
        if current is None:
            problems.append(f"::{m.group('name')} without a test file before it")
            continue
        module = ROOT / current
        source = module.read_text(encoding="utf-8") if module.is_file() else ""
        if not re.search(rf"^def {m.group('name')}\(", source, re.MULTILINE):
            problems.append(f"{current}::{m.group('name')} does not exist")
    assert not problems, f"{doc.name}: " + "; ".join(problems)
