"""The type checker's configuration, and the `type: ignore` comments left in lab/.

mypy checks lab/ in `make lint` and `make test` (pyproject.toml's [tool.mypy]). A `type:
ignore` silences it on one line: each names the error codes it silences and says why on
the same line, and their number only goes down.
"""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LAB = ROOT / "lab"

#: `type: ignore` comments in lab/ (42 on 2026-12-22, down from 194): lower it as they go
MAX_IGNORES = 42

_IGNORE = re.compile(r"#\s*type:\s*ignore")
_EXPLAINED = re.compile(r"#\s*type:\s*ignore\[[a-z-]+(, [a-z-]+)*\]  # \S.*$")


def _unexplained(text: str) -> list[int]:
    """Line numbers of `type: ignore` comments without error codes or a reason after them."""
    return [
        n
        for n, line in enumerate(text.splitlines(), 1)
        if _IGNORE.search(line) and not _EXPLAINED.search(line)
    ]


def _ignores() -> dict[str, str]:
    out = {}
    for path in sorted(LAB.rglob("*.py")):
        for n, line in enumerate(path.read_text().splitlines(), 1):
            if _IGNORE.search(line):
                out[f"{path.relative_to(ROOT)}:{n}"] = line.strip()
    return out


def test_every_type_ignore_names_its_codes_and_its_reason():
    bad = {
        f"{path.relative_to(ROOT)}:{n}"
        for path in sorted(LAB.rglob("*.py"))
        for n in _unexplained(path.read_text())
    }
    assert not bad, f"a `type: ignore[code]  # reason` is needed at: {sorted(bad)}"


def test_the_type_ignores_do_not_grow():
    found = _ignores()
    assert len(found) <= MAX_IGNORES, (
        f"{len(found)} `type: ignore` comments in lab/ (at most {MAX_IGNORES}): fix the types"
    )


def test_the_finder_tells_an_explained_ignore_from_a_bare_one():
    text = (
        "x = f()  # type: ignore\n"
        "y = g()  # type: ignore[arg-type]\n"
        "z = h()  # type: ignore[arg-type]  # h takes any number\n"
        "w = k()  # type: ignore[attr-defined, union-attr]  # set by reset()\n"
    )
    assert _unexplained(text) == [1, 2]


def test_mypy_checks_lab_in_lint_and_before_the_tests():
    mypy = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["mypy"]
    assert mypy["files"] == ["lab"]
    assert mypy["check_untyped_defs"] is True
    assert mypy["warn_unused_ignores"] is True
    make = (ROOT / "Makefile").read_text()
    lint = make.split("\nlint: ", 1)[1].split("\n\n", 1)[0]
    assert "$(BIN)/mypy" in lint, "`make lint` does not run mypy"
    # `make test` runs the lint target (beside the compile cache's warm-up) before pytest
    test = make.split("\ntest: ", 1)[1].split("\n\n", 1)[0]
    runs_lint = re.search(r"^\t\$\(MAKE\) .*\blint\b", test, re.M)
    assert runs_lint, "`make test` does not run `make lint`"
    assert runs_lint.start() < test.index("$(PYTEST)")
