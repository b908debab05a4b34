"""Live changes to a flight (what the browser app does): applied when possible, refused
with a reason otherwise, and the flight left as it was."""

from __future__ import annotations

import numpy as np
import pytest

from lab.control.architectures import L1Config
from lab.control.l1 import L1AxisParams
from lab.model.errors import InfeasibleHoverError, ParameterError
from lab.model.mass_properties import MassProperties, RigidPayload
from lab.model.pendulum import SuspendedPayload
from lab.sim.flight import Flight
from lab.sim.reference import Hold
from lab.sim.scenario import Scenario
from tests.tolerance import assert_mass_close, roundoff


@pytest.fixture
def flight():
    f = Flight(Scenario(controller="l1_velocity", reference=Hold((0, 0, 1)), duration=60.0))
    f.advance(1.0)
    return f


def test_attach_and_detach_change_the_truth_only(flight, ardrone):
    model = flight.model.copy()
    twin = Flight(flight.scenario)  # the same flight, same sensor noise, without the clamp
    twin.advance(1.0)
    clamp = RigidPayload(0.063, ardrone.leg("aft_right"), name="clamp")
    flight.attach(clamp)
    assert flight.payloads == ("clamp",)
    assert flight.truth_now().m == pytest.approx(0.492, rel=roundoff(1.0, 2), abs=0)
    flight.advance(5.0)
    twin.advance(5.0)
    # sigma_hat moved: noise alone moves single samples of it by 0.3, so it is compared with
    # the twin's; the clamp shifts its x-y estimate by about 0.3 in a steady hover
    assert (
        np.linalg.norm(
            flight.controller.kernel.l1_state.sigma_hat[:2]
            - twin.controller.kernel.l1_state.sigma_hat[:2]
        )
        > 0.1
    )
    flight.detach("clamp")
    assert_mass_close(flight.truth_now(), ardrone.mass, ardrone.mass, clamp)
    assert np.array_equal(flight.model, model)


def test_impossible_changes_are_refused_and_leave_the_flight_as_it_was(flight, ardrone):
    before = flight.phases.copy()
    with pytest.raises(InfeasibleHoverError, match="cannot hover"):
        flight.attach(RigidPayload(3.0, (0.0, 0.0, 0.0), name="anvil"))
    with pytest.raises(InfeasibleHoverError):
        flight.set_truth_mass(
            MassProperties.from_cg_inertia(0.43, (0.15, 0, 0), (3e-3, 3e-3, 5e-3))
        )
    with pytest.raises(ParameterError, match="not attached"):
        flight.detach("nothing")
    with pytest.raises(ParameterError, match="unknown controller"):
        flight.set_controller("pid")
    with pytest.raises(ParameterError, match="cutoff"):
        flight.set_l1(L1Config("velocity", (L1AxisParams(omega_c=-1),) * 3))
    assert np.array_equal(flight.phases, before) and flight.payloads == ()
    flight.advance(1.0)
    assert flight.running


def test_hang_a_pendulum_push_and_switch_controller(flight, ardrone):
    flight.hang(SuspendedPayload(0.05, 0.55, ardrone.leg("back_left"), name="bob"))
    flight.advance(0.5)
    assert flight.bob_position[2] < flight.x[2] - 0.5
    flight.push((2.0, 0.0, 0.0), duration=0.2)
    x0 = flight.x[0]
    flight.advance(0.5)
    assert flight.x[0] > x0 + 0.01
    flight.set_controller("baseline")
    flight.set_reference(Hold((0.5, 0.0, 1.2)))
    flight.advance(8.0)
    assert flight.running
    assert np.linalg.norm(flight.x[:3] - [0.5, 0.0, 1.2]) < 0.4


def test_a_drop_that_leaves_an_unhoverable_vehicle_can_be_refused(ardrone):
    """Two masses aft balance a CG 10 cm forward; dropping both leaves a vehicle the rotors
    cannot hold. Checked, the last drop is refused and the flight keeps its payload."""
    bare = MassProperties.from_cg_inertia(0.429, (0.10, 0.0, 0.0), ardrone.mass.J_cg)
    masses = [RigidPayload(0.1, (-0.1, 0.0, 0.0), name=f"m{i}") for i in (1, 2)]
    sc = Scenario(
        controller="l1_velocity", reference=Hold((0, 0, 1)), duration=60.0, truth_mass=bare
    )
    f = Flight(sc, check_hover=False)
    for p in masses:
        f.attach(p)  # with them on, the vehicle hovers
    f.detach("m1", check_hover=True)  # with one left it still does
    before = f.phases.copy()
    with pytest.raises(InfeasibleHoverError, match="cannot hover"):
        f.detach("m2", check_hover=True)
    assert f.payloads == ("m2",) and np.array_equal(f.phases, before)
    assert set(f.attached) == {"m2"}
    f.detach("m2")  # unchecked (a drop in a crash demo) it goes
    assert f.payloads == ()
