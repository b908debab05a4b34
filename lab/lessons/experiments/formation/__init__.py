"""Experiment ``formation``: an AR.Drone holding its place below and beside another while the
upper one steps over it, in its downwash (lab.sim.fleet, docs/downwash.md), flown by the
baseline and the three L1 architectures at several vertical separations, a stack of three,
and the same pairs of Crazyflies beside Neural-Swarm2's published downwash (thesis 8.2:
formation flight, disturbances no model names).

The package: ``schema`` (the front matter's keys and their checks), ``run`` (compute,
metrics, tables, figures, notes; :mod:`lab.lessons.experiment`).
"""

from __future__ import annotations

from lab.lessons.experiment import Experiment
from lab.lessons.experiments.formation.schema import Formation, check

EXPERIMENT = Experiment(
    name="formation",
    config=Formation,
    check=check,
    steps="lab.lessons.experiments.formation.run",
    scenario_tables=("scenario",),
    conditional_notes=("expectation_holds", "expectation_fails"),
)
