"""Numbers in a lesson's text filled in from its run: ``{{ name:format }}`` placeholders.

A lesson's sheet and notes never type a simulated result; they name the metric::

    the baseline settles {{ steady_error_m.baseline:.2f }} m from its hover point

``name`` is a dotted path into the run's metrics, the ``metrics`` of ``result.json``
(a list entry by its index, ``error_m.l1_ilc.9``); ``format`` is a Python format spec
(``.2f``, ``.1e``, ``.0%``; default ``.3g``, a whole number in full). Nothing is evaluated:
a placeholder only looks a value up and formats it. Before a run the text shows
:data:`BEFORE_RUN` in its place. A malformed placeholder is refused when the lesson file is
read; a name the run did not produce is refused when the run ends, with the names it did
produce.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterator, Mapping
from typing import Any

from lab.model.errors import ParameterError

#: ``{{ name }}`` or ``{{ name:spec }}``; a name may hold spaces (a sensitivity's name)
PLACEHOLDER = re.compile(r"\{\{(?P<body>[^{}]*)\}\}")
#: what a placeholder shows before the run
BEFORE_RUN = "(after the run)"
DEFAULT_FORMAT = ".3g"


class TemplateError(ParameterError):
    """A placeholder that is malformed, or names a metric the run did not produce."""

    def __init__(self, where: str, placeholder: str, reason: str) -> None:
        super().__init__(f"{where}: {placeholder}", placeholder, reason)
        self.args = (f"{where}: placeholder {placeholder}: {reason}",)

    def __str__(self) -> str:
        return str(self.args[0])


def _parse(body: str) -> tuple[list[str], str]:
    """The path segments and the format spec of a placeholder's inside."""
    name, _, spec = body.partition(":")
    return [part.strip() for part in name.split(".")], spec.strip()


def placeholders(text: str) -> Iterator[re.Match[str]]:
    return PLACEHOLDER.finditer(text)


def check(text: str, where: str) -> None:
    """Refuse malformed placeholders in ``text`` (an unclosed ``{{``, an empty name, a
    format spec that formats no number).

    Raises:
        TemplateError: naming ``where`` (the lesson file and the part of it) and why.
    """
    rest = PLACEHOLDER.sub("", text)
    if "{{" in rest or "}}" in rest:
        at = rest.find("{{") if "{{" in rest else rest.find("}}")
        snippet = " ".join(rest[max(0, at - 20) : at + 30].split())
        raise TemplateError(where, f"...{snippet}...", "an unmatched '{{' or '}}'")
    for m in placeholders(text):
        path, spec = _parse(m.group("body"))
        if not all(path):
            raise TemplateError(
                where, m.group(0), "needs a metric name, e.g. {{ mean_error_m.baseline:.3f }}"
            )
        try:
            format(1.0, spec or DEFAULT_FORMAT)
        except ValueError as exc:
            raise TemplateError(where, m.group(0), f"bad format spec {spec!r} ({exc})") from None


def metric_names(metrics: Mapping[str, Any], prefix: str = "") -> list[str]:
    """Every name a placeholder can use (a list as ``name.0..N``)."""
    out = []
    for key, value in metrics.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out += metric_names(value, f"{name}.")
        elif isinstance(value, list):
            out.append(f"{name}.0..{len(value) - 1}" if value else f"{name} (empty)")
        else:
            out.append(name)
    return out


def lookup(metrics: Mapping[str, Any], path: list[str]) -> Any:
    """The value at ``path``; KeyError if there is none."""
    value: Any = metrics
    for part in path:
        if isinstance(value, Mapping) and part in value:
            value = value[part]
        elif isinstance(value, list) and re.fullmatch(r"-?\d+", part):
            i = int(part)
            if not -len(value) <= i < len(value):
                raise KeyError(part)
            value = value[i]
        else:
            raise KeyError(part)
    return value


def _shown(value: Any, spec: str) -> str:
    if value is None:  # a metric that has no value in this run (e.g. "never")
        return "none"
    if isinstance(value, bool) or not isinstance(value, int | float):
        if spec:
            raise TypeError(f"is {value!r}, not a number, so it takes no format spec")
        return str(value)
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, int) and not spec:
        return str(value)  # a count, in full
    return format(value, spec or DEFAULT_FORMAT)


def fill(text: str, metrics: Mapping[str, Any], where: str) -> str:
    """``text`` with every placeholder replaced by its metric, formatted.

    ``metrics`` as ``result.json`` holds them (:meth:`lab.lessons.result.LessonResult.summary`).

    Raises:
        TemplateError: a placeholder names no metric of the run, or a table of them; the
            message lists the names the run has.
    """

    def one(m: re.Match[str]) -> str:
        path, spec = _parse(m.group("body"))
        try:
            value = lookup(metrics, path)
        except KeyError:
            names = ", ".join(metric_names(metrics))
            raise TemplateError(
                where, m.group(0), f"the run has no metric {'.'.join(path)!r}; it has: {names}"
            ) from None
        if isinstance(value, Mapping):
            under = ", ".join(metric_names(value, f"{'.'.join(path)}."))
            raise TemplateError(where, m.group(0), f"names a table of metrics: {under}")
        try:
            return _shown(value, spec)
        except (TypeError, ValueError) as exc:
            raise TemplateError(where, m.group(0), f"{'.'.join(path)} {exc}") from None

    return PLACEHOLDER.sub(one, text)


def before_run(text: str) -> str:
    """``text`` with every placeholder shown as :data:`BEFORE_RUN`."""
    return PLACEHOLDER.sub(BEFORE_RUN, text)
