"""The vehicle's overlays in the scene: what each frame assigns, and only when it changes."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest
import viser

from lab.app.overlays import SATURATED_COLOR, THRUST_COLOR, VehicleOverlays
from lab.app.scene import load_geometry
from lab.control.onboard import OnboardParams
from lab.model.pendulum import SuspendedPayload
from lab.schema.airframe import load_airframe
from lab.sim.limits import VehicleLimits, rotors_at_limit


@pytest.fixture(scope="module")
def overlays() -> Iterator[VehicleOverlays]:
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    rotor = load_airframe().rotor
    yield VehicleOverlays(server.scene, load_geometry(), rotor.F_min, rotor.F_max)
    server.stop()


def test_thrust_arrows_turn_red_at_a_limit_and_back(overlays: VehicleOverlays) -> None:
    limits = VehicleLimits.of(OnboardParams(), load_airframe().rotor)
    hover = np.full(4, 1.05)
    overlays.set_thrust(hover, rotors_at_limit(hover, limits))
    assert np.all(overlays.thrust.colors == np.array(THRUST_COLOR, dtype=np.uint8))
    at_limit = hover.copy()
    at_limit[2] = overlays.F_max
    overlays.set_thrust(at_limit, rotors_at_limit(at_limit, limits))
    assert np.all(overlays.thrust.colors[2] == np.array(SATURATED_COLOR, dtype=np.uint8))
    assert np.all(overlays.thrust.colors[0] == np.array(THRUST_COLOR, dtype=np.uint8))
    overlays.set_thrust(hover, rotors_at_limit(hover, limits))
    assert np.all(overlays.thrust.colors == np.array(THRUST_COLOR, dtype=np.uint8))


def test_the_vehicle_glows_and_says_which_limit_while_it_is_at_one(
    overlays: VehicleOverlays,
) -> None:
    overlays.set_limits(("climb-rate command at its limit (1 m/s) for 2.0 s",))
    assert overlays.limit.visible and overlays.limit_label.visible
    assert overlays.limit_label.text == "AT LIMIT: climb-rate command (1 m/s)"
    overlays.set_limits(())
    assert not overlays.limit.visible and not overlays.limit_label.visible


def test_the_bob_shows_while_it_hangs_and_hides_when_it_is_gone(overlays: VehicleOverlays) -> None:
    overlays.set_pendulum(None, np.zeros(12))
    assert not overlays.bob.visible and not overlays.string.visible
    bob = SuspendedPayload(0.05, 0.55, load_airframe().leg("back_left"))
    x = np.zeros(18)
    x[2], x[12:15] = 1.0, (-0.1, 0.1, 0.4)
    overlays.set_pendulum(bob, x)
    assert overlays.bob.visible and overlays.string.visible
    assert tuple(overlays.bob.position) == (-0.1, 0.1, 0.4)
    overlays.set_pendulum(None, np.zeros(12))
    assert not overlays.bob.visible and not overlays.string.visible


def test_the_drawn_vehicles_file_and_its_schema_have_the_same_keys(tmp_path):
    """Every field of QuadGeometry is a key of assets/quadrotor.toml's schema and back; the
    shipped file reads to its defaults; a typo is refused with its line."""
    import dataclasses

    import pytest

    from lab.app.scene import ASSET, QuadGeometry
    from lab.model.errors import InputFileError
    from lab.schema.assets import keys

    assert sorted(keys()) == sorted(f.name for f in dataclasses.fields(QuadGeometry))
    assert QuadGeometry.from_toml(ASSET) == QuadGeometry()
    bad = tmp_path / "q.toml"
    bad.write_text(ASSET.read_text().replace("nose_color", "nose_colour"))
    with pytest.raises(InputFileError, match=r"line \d+: body.nose_colour = .*unknown key"):
        QuadGeometry.from_toml(bad)
