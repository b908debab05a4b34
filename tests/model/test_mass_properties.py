"""Mass properties: parallel axis, payload composition and removal, validation messages."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st

from lab.model.errors import MassPropertiesError
from lab.model.mass_properties import MassProperties, RigidPayload
from tests.tolerance import assert_mass_close, roundoff

pos = st.tuples(*(st.floats(-0.3, 0.3),) * 3)


def test_parallel_axis_matches_the_definition():
    mp = MassProperties.from_cg_inertia(0.5, (0.02, -0.01, 0.03), (2e-3, 3e-3, 4e-3))
    r = mp.r_off
    expected = np.diag([2e-3, 3e-3, 4e-3]) + 0.5 * (r @ r * np.eye(3) - np.outer(r, r))
    # sums of three or four terms, each no larger than the largest entry of J
    tol = roundoff(np.max(np.abs(expected)), 8)
    np.testing.assert_allclose(mp.J, expected, rtol=0, atol=tol)
    np.testing.assert_allclose(mp.J_cg, np.diag([2e-3, 3e-3, 4e-3]), rtol=0, atol=tol)


def test_box_payload_inertia_matches_trimesh():
    """Our closed form for a uniform box against trimesh's mesh integration."""
    size = np.array([0.10, 0.06, 0.04])
    box = trimesh.creation.box(extents=size)
    box.density = 0.2 / box.volume
    p = RigidPayload(0.2, (0.0, 0.0, 0.0), size)
    # trimesh sums polynomial integrals over the 12 triangles (some hundred operations)
    tol = roundoff(np.max(box.moment_inertia), 1000)
    np.testing.assert_allclose(p.inertia_about_own_cg(), box.moment_inertia, rtol=0, atol=tol)


@settings(max_examples=50, deadline=None)
@given(st.floats(0.01, 0.3), pos, st.tuples(*(st.floats(0.0, 0.2),) * 3))
def test_payload_add_then_remove_restores_the_airframe(mass, position, size):
    base = MassProperties.from_cg_inertia(0.43, (0.0, 0.0, 0.0), (2.24e-3, 2.99e-3, 4.8e-3))
    p = RigidPayload(mass, position, size)
    assert_mass_close(base.with_payload(p).without_payload(p), base, base, p)


def test_composition_equals_a_direct_sum_over_point_masses():
    rng = np.random.default_rng(4)
    pts, ms = rng.normal(0, 0.1, (6, 3)), rng.uniform(0.05, 0.1, 6)
    total = MassProperties(
        ms.sum(),
        (ms[:, None] * pts).sum(0) / ms.sum(),
        sum(m * (p @ p * np.eye(3) - np.outer(p, p)) for m, p in zip(ms, pts, strict=True)),
    )
    first = MassProperties(
        ms[:4].sum(),
        (ms[:4, None] * pts[:4]).sum(0) / ms[:4].sum(),
        sum(m * (p @ p * np.eye(3) - np.outer(p, p)) for m, p in zip(ms[:4], pts[:4], strict=True)),
    )
    built = first.with_payload(RigidPayload(ms[4], pts[4])).with_payload(
        RigidPayload(ms[5], pts[5])
    )
    added = [RigidPayload(m, x) for m, x in zip(ms[4:], pts[4:], strict=True)]
    assert_mass_close(built, total, first, *added)


def test_the_thesis_clamp_moves_the_cg_towards_the_aft_right_leg(ardrone):
    clamp = RigidPayload(0.063, ardrone.leg("aft_right"), name="clamp")
    mp = ardrone.mass.with_payload(clamp)
    assert mp.m == 0.429 + 0.063
    np.testing.assert_allclose(
        mp.r_off, 0.063 * ardrone.leg("aft_right") / mp.m, rtol=0, atol=roundoff(0.17, 4)
    )
    assert mp.r_off[0] < 0 and mp.r_off[1] < 0  # aft = -x, right = -y
    # 0.17 m out (thesis 7.2.2); the airframe file gives 0.17 / sqrt(2) to four decimals
    assert np.hypot(*ardrone.leg("aft_right")[:2]) == pytest.approx(0.17, abs=5e-5 * np.sqrt(2))


@pytest.mark.parametrize(
    ("kwargs", "name", "words"),
    [
        ({"m": 0.0}, "m", "greater than zero"),
        ({"m": -1.0}, "m", "greater than zero"),
        ({"m": float("nan")}, "m", "finite"),
        ({"m": float("inf")}, "m", "finite"),
        ({"r_off": (0.0, float("nan"), 0.0)}, "r_off", "finite"),
        ({"J": [[1e-3, 1e-4, 0], [0, 1e-3, 0], [0, 0, 2e-3]]}, "J", "symmetric"),
        ({"J": np.diag([1e-3, -1e-3, 2e-3])}, "J", "not positive definite"),
        ({"J": np.diag([1e-3, 1e-3, 3e-3])}, "J", "triangle inequality"),
        ({"J": np.diag([1e-5, 1e-5, 1e-5]), "r_off": (0.1, 0, 0)}, "J", "about the CG"),
        ({"J": [[1e-3, 0], [0, 1e-3]]}, "J", "3x3"),
    ],
)
def test_impossible_mass_properties_name_the_value_and_the_reason(kwargs, name, words):
    args = {"m": 0.5, "r_off": (0.0, 0.0, 0.0), "J": np.diag([2e-3, 3e-3, 4e-3])} | kwargs
    with pytest.raises(MassPropertiesError) as info:
        MassProperties(**args)
    assert info.value.name == name
    assert words in str(info.value)


def test_removing_more_than_the_vehicle_is_refused():
    base = MassProperties.from_cg_inertia(0.1, (0, 0, 0), (1e-4, 1e-4, 1.5e-4))
    with pytest.raises(MassPropertiesError, match="<= 0"):
        base.without_payload(RigidPayload(0.2, (0.0, 0.0, 0.0)))
