"""What a lesson run produces: metrics, tables beside the thesis, figures, time series."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lab.sim.result import Result


@dataclass
class Table:
    """A results table; ``thesis`` holds the thesis's value per row where it has one."""

    title: str
    columns: list[str]
    rows: list[list[Any]]

    def as_dict(self) -> dict[str, Any]:
        return {"title": self.title, "columns": self.columns, "rows": self.rows}


@dataclass
class LessonResult:
    """The output of one lesson run.

    Attributes:
        lesson: lesson name.
        title: lesson title.
        metrics: the numbers tests and reports read (``result.json`` ``metrics``).
        tables: tables to print, the lab's values beside the thesis's.
        figures: matplotlib figures by file stem.
        flights: flown results by name (written as CSV).
        notes: observations, including where the simulation disagrees with the thesis.
        quick: whether this was a shortened (--quick) run.
    """

    lesson: str
    title: str
    metrics: dict[str, Any] = field(default_factory=dict)
    tables: list[Table] = field(default_factory=list)
    figures: dict[str, Any] = field(default_factory=dict)
    flights: dict[str, Result] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    quick: bool = False

    def summary(self) -> dict[str, Any]:
        return {
            "lesson": self.lesson,
            "title": self.title,
            "quick": self.quick,
            "metrics": _jsonable(self.metrics),
            "tables": [t.as_dict() for t in self.tables],
            "notes": self.notes,
            "figures": [f"{k}.png" for k in self.figures],
            "flights": {k: r.summary() for k, r in self.flights.items()},
        }

    def write(self, out_dir: str | Path) -> list[Path]:
        """Write figures (PNG), time series (CSV) and ``result.json`` into ``out_dir``."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        written = []
        for name, fig in self.figures.items():
            p = out / f"{name}.png"
            fig.savefig(p, dpi=110, bbox_inches="tight")
            written.append(p)
        for name, res in self.flights.items():
            p = out / f"{name}.csv"
            res.to_csv(p)
            written.append(p)
        p = out / "result.json"
        p.write_text(json.dumps(self.summary(), indent=2, default=_default))
        written.append(p)
        return written


def _default(o: Any) -> Any:
    import numpy as np

    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.floating | np.integer):
        return o.item()
    return str(o)


def _jsonable(o: Any) -> Any:
    import numpy as np

    if isinstance(o, dict):
        return {k: _jsonable(v) for k, v in o.items()}
    if isinstance(o, list | tuple):
        return [_jsonable(v) for v in o]
    if isinstance(o, np.ndarray):
        return _jsonable(o.tolist())
    if isinstance(o, np.floating | float):
        v = float(o)
        return v if math.isfinite(v) else str(v)
    if isinstance(o, np.integer):
        return int(o)
    return o
