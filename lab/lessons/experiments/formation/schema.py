"""The front matter of an ``experiment = "formation"`` lesson (a vehicle holding its place
in another's downwash): its keys, and the checks across them."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

from pydantic import Field

from lab.model.errors import ParameterError
from lab.schema.fields import num, vector
from lab.schema.lesson import Common, QuickDuration, Variants, budget, unique
from lab.schema.problems import Doc, refuse
from lab.schema.scenario import ScenarioFile
from lab.sim.scenario import Scenario

Separation = num("m", gt=0.0, le=5.0, why="below 5 m the downwash is a few percent of it")
Separations = Annotated[
    list[Separation],
    Field(min_length=1, max_length=12),
    Doc(expects="a list of separations in m", why="each is a flight per variant"),
]


class Formation(Common):
    """experiment = "formation": a vehicle holding its place below and beside another that
    steps over it, in its downwash, per controller and vertical separation (eq. 7.7); with
    ``crazyflie``, a pair of Crazyflies too."""

    experiment: Literal["formation"]
    variants: Annotated[Variants, Field(description="the lower vehicle's controllers")] = [
        "baseline"
    ]
    separations: Annotated[
        Separations, Field(description="how far below the upper vehicle the lower one holds")
    ] = [0.8]
    quick_separations: Annotated[
        Separations, Field(description="the separations flown under --quick")
    ] = None
    station: Annotated[
        vector(2, "m", le_abs=100.0),
        Field(description="where the lower vehicle holds, x and y (the upper one steps over)"),
    ] = [0.0, 0.2]
    stack_separation: Annotated[
        Separation,
        Field(description="the stack of three: each vehicle this far below the one above"),
    ] = 0.8
    quick_duration: QuickDuration = None
    scenario: Annotated[
        ScenarioFile,
        Field(description="the upper vehicle's flight (a scenario file's keys); the lower "
              "vehicles fly its keys too, holding at the station"),
    ]  # fmt: skip
    crazyflie: Annotated[
        str | None,
        Field(max_length=200, description="a second pair, of Crazyflies: the upper one's "
              "flight, a built-in scenario's name or a .toml file (relative to the lesson); "
              "none: no second pair"),
    ] = None  # fmt: skip
    crazyflie_separations: Annotated[
        Separations, Field(description="how far below the upper Crazyflie the lower one holds")
    ] = [0.3, 0.5, 1.0]
    quick_crazyflie_separations: Annotated[
        Separations, Field(description="the Crazyflie pair's separations under --quick")
    ] = None
    crazyflie_station: Annotated[
        vector(2, "m", le_abs=100.0),
        Field(description="where the lower Crazyflie holds, x and y (directly under the "
              "upper one's path, as the published forces were measured)"),
    ] = [0.0, 0.0]  # fmt: skip


def separations(config: Formation, quick: bool, pair: str = "") -> list[float]:
    """The separations the run flies [m]: the AR.Drone pair's, or with ``pair =
    "crazyflie"`` the Crazyflie pair's."""
    key = f"{pair}_separations" if pair else "separations"
    chosen = getattr(config, f"quick_{key}") if quick else None
    return list(chosen if chosen is not None else getattr(config, key))


def crazyflie_scenario(config: Formation, base: Path | None) -> Scenario | None:
    """The upper Crazyflie's flight (the ``crazyflie`` key's scenario), or None.

    Raises:
        ParameterError: no such built-in scenario, or the file is refused.
    """
    from lab.sim.scenario_file import load_scenario

    ref = config.crazyflie
    if ref is None:
        return None
    if ref.endswith(".toml") and base is not None and not Path(ref).is_absolute():
        ref = str((base / ref).resolve())
    return load_scenario(ref)


def _check_below(config: Formation, key: str, z: float, ground_z: float) -> None:
    """Each separation of ``key`` listed once, and leaving the lower vehicle at least 0.2 m
    above the ground below an upper vehicle starting at height ``z`` [m]."""
    values = getattr(config, key) or []
    unique((key,), values)
    for i, dz in enumerate(values):
        if z - dz <= ground_z + 0.2:
            refuse((key, i), dz, f"puts the lower vehicle below 0.2 m above the ground "
                   f"(the upper one starts at z = {z:g} m)")  # fmt: skip


def _check_crazyflie(config: Formation, base: Path | None) -> float:
    """The Crazyflie pair's scenario and separations; the vehicle seconds it flies per
    variant (a pair per separation, one flight alone; 0: no pair) [s]."""
    try:
        cf = crazyflie_scenario(config, base)
    except ParameterError as exc:
        refuse(("crazyflie",), config.crazyflie, exc.reason)
    if cf is None:
        return 0
    z = float(cf.reference.initial_position()[2])
    for key in ("crazyflie_separations", "quick_crazyflie_separations"):
        _check_below(config, key, z, cf.volume.ground_z)
    return cf.duration * (2 * len(config.crazyflie_separations) + 1)


def check(config: Formation, base: Path | None, scenarios: dict[str, Scenario]) -> None:
    """Separations listed once; the lower vehicles above the ground; the work bounded."""
    sc = scenarios["scenario"]
    z = float(sc.reference.initial_position()[2])
    for key in ("separations", "quick_separations"):
        _check_below(config, key, z, sc.volume.ground_z)
    if z - 2.0 * config.stack_separation <= sc.volume.ground_z + 0.2:
        why = f"puts the stack's bottom vehicle below 0.2 m above the ground (z = {z:g} m)"
        refuse(("stack_separation",), config.stack_separation, why)
    n = len(config.variants)
    ardrones = sc.duration * (2 * len(config.separations) + 1 + 3)  # pairs, alone, stack
    crazyflies = _check_crazyflie(config, base)
    flown = n * (ardrones + crazyflies)
    key = "crazyflie_separations" if crazyflies > ardrones else "separations"
    budget((key,), getattr(config, key), flown, flown)
