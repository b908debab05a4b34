"""Reference presets of the browser lab: hover point, step, delivery path, ILC trajectory.

A live flight switches reference at any time ``t_now``; the presets are therefore built
relative to now (:class:`Moved` shifts a reference in time and space), so a step chosen at
t = 300 s still steps one second later. Positions are inertial [m], z up.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from lab.model.errors import ParameterError
from lab.sim.reference import Hold, Reference, Steps
from lab.sim.scenario_file import load_scenario

#: the presets, in the order of the GUI's dropdown
REFERENCE_KINDS = ("hover", "step", "delivery path", "ILC trajectory")

#: delay between choosing a step and the step itself [s]
STEP_DELAY = 1.0


@dataclass(frozen=True)
class Moved(Reference):
    """``base`` started at ``t0`` [s] and translated by ``offset`` [m] (inertial).

    ``sample(t)`` is ``base.sample(t - t0)`` with ``offset`` added to the positions.
    """

    base: Reference
    t0: float = 0.0
    offset: Sequence[float] = (0.0, 0.0, 0.0)

    def sample(self, t: np.ndarray) -> np.ndarray:
        out = self.base.sample(np.asarray(t, dtype=float) - self.t0)
        out[:, :3] += np.asarray(self.offset, dtype=float)
        return out

    def describe(self) -> dict[str, object]:
        d = dict(self.base.describe())
        d.update(t0=float(self.t0), offset=[float(v) for v in self.offset])
        return d


@dataclass(frozen=True)
class FigureEight(Reference):
    """A 3D figure eight around ``centre`` that fades in from rest (the ILC-style trajectory).

    The thesis does not state the shape of its ILC trajectory (docs/ilc.md §4); this is
    a smooth, repeating stand-in that starts at rest at the centre with a lead-in, as
    docs/ilc.md §5 asks:

        p(t) = centre + e(t) [a sin(w s), (a/2) sin(2 w s), h sin(w s)],   s = t - lead_in

    with the minimum-jerk envelope e rising from 0 to 1 over the first period.

    Attributes:
        centre: centre of the figure [m] (inertial).
        size: half-width a along x [m].
        height: half-height h of the vertical wave [m].
        period: time of one loop [s].
        lead_in: time at rest before it starts [s].
    """

    centre: Sequence[float] = (0.0, 0.0, 1.0)
    size: float = 1.0
    height: float = 0.25
    period: float = 10.0
    lead_in: float = 1.0

    def __post_init__(self) -> None:
        for name in ("size", "period"):
            v = getattr(self, name)
            if not math.isfinite(v) or v <= 0:
                raise ParameterError(f"reference.{name}", v, "must be a finite number > 0")

    def sample(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        s = np.clip(t - self.lead_in, 0.0, None)
        w = 2.0 * math.pi / self.period
        u = np.clip(s / self.period, 0.0, 1.0)
        e = u**3 * (10 - 15 * u + 6 * u**2)
        de = np.where(u < 1.0, 30 * u**2 * (1 - u) ** 2 / self.period, 0.0)
        de = np.where(s > 0.0, de, 0.0)
        a, h = self.size, self.height
        shape = np.stack(
            [a * np.sin(w * s), 0.5 * a * np.sin(2 * w * s), h * np.sin(w * s)], axis=1
        )
        dshape = (
            np.stack(
                [a * w * np.cos(w * s), a * w * np.cos(2 * w * s), h * w * np.cos(w * s)], axis=1
            )
            * (s > 0.0)[:, None]
        )
        out = np.zeros((len(t), 7))
        out[:, :3] = np.asarray(self.centre, dtype=float) + e[:, None] * shape
        out[:, 3:6] = de[:, None] * shape + e[:, None] * dshape
        return out

    def describe(self) -> dict[str, object]:
        return {"type": "figure-eight", "centre": [float(v) for v in self.centre]}


@functools.cache
def _delivery_path() -> Reference:
    return load_scenario("delivery-baseline").reference


def make_reference(
    kind: str, hover: Sequence[float], step: Sequence[float], t_now: float
) -> Reference:
    """The preset ``kind`` built for a flight at time ``t_now`` [s].

    Args:
        kind: one of :data:`REFERENCE_KINDS`.
        hover: the hover point [m] (inertial); the other presets start there.
        step: the step's displacement from the hover point [m] (inertial).
        t_now: the flight's clock now [s].

    Raises:
        ParameterError: for an unknown kind or non-finite points.
    """
    p = np.asarray(hover, dtype=float).reshape(-1)
    d = np.asarray(step, dtype=float).reshape(-1)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise ParameterError("reference.hover", list(hover), "must be 3 finite numbers [m]")
    if d.shape != (3,) or not np.all(np.isfinite(d)):
        raise ParameterError("reference.step", list(step), "must be 3 finite numbers [m]")
    if kind == "hover":
        return Hold(tuple(p))
    if kind == "step":
        base = Steps(start=(0.0, 0.0, 0.0), times=(STEP_DELAY,), positions=(tuple(d),))
        return Moved(base, t_now, tuple(p))
    if kind == "delivery path":
        path = _delivery_path()
        start = path.initial_position()
        return Moved(path, t_now, tuple(p - start))
    if kind == "ILC trajectory":
        return Moved(FigureEight(centre=(0.0, 0.0, 0.0)), t_now, tuple(p))
    raise ParameterError("reference", kind, f"choose one of {list(REFERENCE_KINDS)}")
