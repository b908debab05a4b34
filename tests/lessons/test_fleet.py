"""A fleet of vehicles: each one's mass properties, its distance from the nominal vehicle,
and the checks that refuse a vehicle that is no rigid body or cannot hover."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lab.lessons.experiments import ilc
from lab.lessons.experiments.fleet import Vehicle, read_fleet
from lab.lessons.lesson_file import load_lesson
from lab.model.airframe import load_airframe
from lab.model.equilibrium import hover_trim
from lab.model.errors import ParameterError

AF = load_airframe()
BOB = ilc.lesson_bob(load_lesson("ilc").settings)
M0 = AF.mass.m
J0 = np.diag(AF.mass.J_cg)


def test_a_vehicle_is_the_nominal_airframe_changed_as_it_says():
    v = Vehicle("v", mass_change=0.2, r_off=(0.01, -0.02, 0.005), inertia_change=(0.1, 0.1, 0.15))
    body = v.mass_properties(AF)
    assert body.m == pytest.approx(1.2 * M0, rel=1e-15)
    assert body.r_off.tolist() == [0.01, -0.02, 0.005]
    assert np.diag(body.J_cg) == pytest.approx(J0 * [1.1, 1.1, 1.15], rel=1e-12)
    # the inertia about O_B: the parallel-axis theorem, written out
    r = np.array(v.r_off)
    J_O = np.diag(J0 * [1.1, 1.1, 1.15]) + 1.2 * M0 * (r @ r * np.eye(3) - np.outer(r, r))
    assert body.J == pytest.approx(J_O, rel=1e-12)


def test_the_nominal_vehicle_is_the_airframe_bit_for_bit():
    body = Vehicle("nominal").mass_properties(AF)
    assert body.m == AF.mass.m
    assert np.array_equal(body.r_off, AF.mass.r_off) and np.array_equal(body.J, AF.mass.J)


@pytest.mark.parametrize(
    ("vehicle", "expected"),
    [
        (Vehicle("nominal"), 0.0),
        (Vehicle("heavier", mass_change=0.25), 0.25),
        (Vehicle("lighter", mass_change=-0.1), 0.1),
        (Vehicle("a tenth of an arm", r_off=(0.0, 0.1 * AF.rotor.arm_length, 0.0)), 0.1),
        (Vehicle("inertia", inertia_change=(0.3, 0.3, 0.3)), 0.3),
        (Vehicle("both", mass_change=0.3, r_off=(0.4 * AF.rotor.arm_length, 0.0, 0.0)), 0.5),
    ],
    ids=lambda x: x.name if isinstance(x, Vehicle) else "",
)
def test_the_distance_of_one_change(vehicle, expected):
    assert vehicle.distance(AF, BOB) == pytest.approx(expected, rel=1e-12, abs=1e-15)


def test_the_bob_counts_as_its_weight_at_the_leg():
    m_b, leg = BOB.mass, BOB.attach_B
    dm = m_b / M0
    dr = np.linalg.norm(m_b * leg / (M0 + m_b)) / AF.rotor.arm_length  # the load's CG shift
    d = Vehicle("bob", pendulum=True).distance(AF, BOB)
    assert d == pytest.approx(math.hypot(dm, dr), rel=1e-12)
    assert Vehicle("bob", pendulum=True).changes() == ("pendulum",)


def test_a_vehicle_names_what_it_changes():
    v = Vehicle("v", mass_change=0.1, inertia_change=(0.0, 0.0, 0.2))
    assert v.changes() == ("mass_change", "inertia_change")
    assert Vehicle("n").changes() == ()


@pytest.mark.parametrize(
    ("item", "words"),
    [
        ({"name": "x", "mass": 0.5}, "unknown key"),
        ({"mass_change": 0.1}, "needs a name"),
        ({"name": "x", "mass_change": -1.0}, "mass must stay > 0"),
        ({"name": "x", "mass_change": "heavy"}, "finite number"),
        ({"name": "x", "r_off": [0.0, 0.01]}, "one number or three"),
        ({"name": "x", "inertia_change": [-0.2, -0.2, 0.0]}, "triangle inequality"),
        ({"name": "x", "mass_change": 1.5}, "cannot hover"),
        ({"name": "x", "r_off": [0.12, 0.0, 0.0]}, "cannot hover"),
        ({"name": "x", "pendulum": "yes"}, "true or false"),
    ],
)
def test_an_impossible_vehicle_is_refused_with_its_name_and_why(item, words):
    with pytest.raises(ParameterError, match=words) as err:
        read_fleet([{"name": "nominal"}, item], AF, BOB, "fleet")
    assert "fleet[1]" in str(err.value)
    assert "\n" not in str(err.value)


def test_an_empty_fleet_or_a_repeated_name_is_refused():
    with pytest.raises(ParameterError, match="at least one vehicle"):
        read_fleet([], AF, BOB)
    with pytest.raises(ParameterError, match="two vehicles have this name"):
        read_fleet([{"name": "a"}, {"name": "a", "mass_change": 0.1}], AF, BOB)


def test_the_lessons_fleet_spans_the_changes_it_should_and_every_vehicle_hovers():
    """At least 12 vehicles, from 10 % lighter to 25 % heavier, CG offsets up to 3 cm, other
    inertias, some with the bob; every one can hover with what it carries (eq. 4.48, the
    rotor forces within their limits, checked here on their own); the list is fixed."""
    items = load_lesson("shared-trajectory").settings["fleet"]
    fleet = read_fleet(items, AF, BOB)
    assert fleet == read_fleet(items, AF, BOB)  # a fixed list: the same fleet every time
    assert len(fleet) >= 12
    changes = [v.mass_change for v in fleet]
    assert min(changes) == pytest.approx(-0.10) and max(changes) == pytest.approx(0.25)
    offsets = [float(np.linalg.norm(v.r_off)) for v in fleet]
    assert 0.029 <= max(offsets) <= 0.03 + 1e-12
    assert any(v.changes() == ("inertia_change",) for v in fleet)
    assert 0 < sum(v.pendulum for v in fleet) < len(fleet)
    assert fleet[0].changes() == ()  # the nominal vehicle flies too
    for v in fleet:
        load = v.mass_properties(AF)
        if v.pendulum:
            load = load.with_payload(BOB.hanging_equivalent())
        assert hover_trim(load, AF.rotor).margin > 0.0, v.name
