"""Every built-in scenario does what its description says.

Each scenario file in ``lab/sim/scenarios/`` maps to the phrases of its description that
make a claim and to a check that flies it and tests each claim. A new scenario without an
entry here fails :func:`test_every_scenario_has_its_claims_checked`, and a description
edited so that a checked phrase disappears fails too: the check and the sentence change
together.

Tolerances: where the claim is a physical law (free fall, torque-free motion), the bound
is the integrator's: RK4 is exact for the free fall's polynomial motion, so only round-off
is left (a few ulps per step, times the number of steps); for torque-free tumbling at
rates up to omega its local error is that of RK4 on y' = i omega y, (omega dt)^5 / 120 a
step, and it adds up over the N steps. Where the claim is a controller's
("holds its point"), the bound is what the words mean: within
:data:`HOLD_M` of the point, well above the sensor noise (0.5 mm) and well below any
offset a payload causes.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from lab.model.rotation import C_IB
from lab.sim.events import Attach, Detach, Hang
from lab.sim.flight import simulate
from lab.sim.reference import Hold, Steps, Waypoints
from lab.sim.result import Result
from lab.sim.scenario import Scenario
from lab.sim.scenario_file import available_scenarios, load_scenario

EPS = np.finfo(float).eps
#: "holds its point": the mean position error over the last HOLD_WINDOW_S seconds [m]
HOLD_M = 0.01
HOLD_WINDOW_S = 2.0


def settled_error(res: Result, t_end: float | None = None, axes: slice = slice(0, 3)) -> float:
    """Mean |r_des - r| [m] over the HOLD_WINDOW_S seconds before ``t_end`` (default: the
    end), over the position ``axes`` (default x, y, z)."""
    t_end = res.t[-1] if t_end is None else t_end
    sel = (res.t > t_end - HOLD_WINDOW_S) & (res.t <= t_end)
    err = res.ref[sel, axes] - res.x[sel, axes]
    return float(np.mean(np.linalg.norm(err, axis=1)))


def round_off(res: Result, scale: float) -> float:
    """Round-off bound of an exactly integrated quantity of size ``scale``: 8 ulps a step."""
    steps = res.t_final * res.scenario.rates.dynamics
    return 8.0 * EPS * steps * scale


def only(events: tuple, kind: type) -> list:
    return [e for e in events if isinstance(e, kind)]


# ------------------------------------------------------------------ the checks
def free_fall(sc: Scenario, res: Result) -> None:
    """Motors and drag off, tilted: z(t) = z0 - g t^2 / 2, x and y fixed, no rotation."""
    assert sc.controller == "motors" and not any(sc.fixed_forces)
    assert not np.any(sc.truth_drag_B) and np.any(sc.truth.r_off)  # an offset CG, no drag
    assert np.any(sc.initial.euler)  # tilted
    x0 = res.x[0]
    z = x0[2] - 0.5 * sc.gravity * res.t**2
    assert np.max(np.abs(res.x[:, 2] - z)) < round_off(res, x0[2])
    assert np.max(np.abs(res.x[:, :2] - x0[:2])) < round_off(res, x0[2])
    assert np.max(np.abs(res.x[:, 3:6] - x0[3:6])) < round_off(res, 1.0)  # attitude [rad]
    assert np.max(np.abs(res.x[:, 9:12])) < round_off(res, 1.0) / res.t_final  # rates [rad/s]


def torque_free(sc: Scenario, res: Result) -> None:
    """No gravity, no rotor force, no drag: kinetic energy, linear momentum and the angular
    momentum about the CG stay constant (computed here from the CG's velocity and J_cg)."""
    assert sc.gravity == 0.0 and not any(sc.fixed_forces) and not np.any(sc.truth_drag_B)
    mass = sc.truth
    assert np.any(mass.r_off) and np.any(mass.J_cg - np.diag(np.diag(mass.J_cg)))
    T, p, h = [], [], []
    for x in res.x:
        R = C_IB(*x[3:6])
        v_B, w_B = x[6:9], x[9:12]
        v_cg_B = v_B + np.cross(w_B, mass.r_off)
        T.append(0.5 * mass.m * v_cg_B @ v_cg_B + 0.5 * w_B @ mass.J_cg @ w_B)
        p.append(mass.m * R @ v_cg_B)
        h.append(R @ mass.J_cg @ w_B)
    T, p, h = np.array(T), np.array(p), np.array(h)
    w_max = np.max(np.linalg.norm(res.x[:, 9:12], axis=1))
    dt = sc.rates.dt
    steps = res.t_final / dt
    bound = steps * (w_max * dt) ** 5 / 120.0 + round_off(res, 1.0)  # relative
    assert np.max(np.abs(T - T[0])) < bound * T[0]
    assert np.max(np.linalg.norm(p - p[0], axis=1)) < bound * np.linalg.norm(p[0]) + 1e-15
    assert np.max(np.linalg.norm(h - h[0], axis=1)) < bound * np.linalg.norm(h[0])
    assert np.ptp(res.x[:, 9:12], axis=0).max() > 0.1 * w_max  # it does tumble


def attached(sc: Scenario, t: float, mass: float, where: tuple[float, float] | None) -> Attach:
    """The scenario attaches ``mass`` [kg] at time ``t`` [s], at a leg on the side ``where``
    (signs of x and y, body frame), if given."""
    (ev,) = [e for e in only(sc.events, Attach) if e.t == t]
    assert ev.payload.mass == pytest.approx(mass)
    if where is not None:
        assert tuple(np.sign(ev.payload.position_B[:2])) == where
    return ev


def clamp_in_hover(sc: Scenario, res: Result) -> None:
    """The 63 g clamp on the aft-right leg, 0.17 m from the centre, at t = 2 s, in hover."""
    ev = attached(sc, 2.0, 0.063, (-1.0, -1.0))
    assert round(float(np.linalg.norm(ev.payload.position_B[:2])), 2) == 0.17
    assert isinstance(sc.reference, Hold) and res.completed
    assert abs(res.x[-1, 2] - res.ref[-1, 2]) < HOLD_M  # the height is held


def baseline_with_clamp(sc: Scenario, res: Result) -> None:
    """... and the baseline, a PD loop, settles off its hover point."""
    clamp_in_hover(sc, res)
    assert sc.controller == "baseline"
    assert settled_error(res) > 10 * HOLD_M


def l1_with_clamp(sc: Scenario, res: Result) -> None:
    """... and the velocity-based L1 returns to its hover point."""
    clamp_in_hover(sc, res)
    assert sc.controller == "l1_velocity"
    assert settled_error(res) < HOLD_M


def pendulum(sc: Scenario, res: Result) -> None:
    """50 g hung 55 cm below the back-left leg at t = 2 s; the vehicle hovers and holds its
    height, and the bob hangs on its string (taut: stretched by a few mm at most)."""
    (ev,) = only(sc.events, Hang)
    bob = ev.payload
    assert (ev.t, bob.mass, bob.length) == (2.0, 0.05, 0.55)
    assert tuple(np.sign(bob.attach_B[:2])) == (-1.0, 1.0)  # back, left
    assert isinstance(sc.reference, Hold) and res.completed
    assert abs(np.mean(res.x[-400:, 2] - res.ref[-400:, 2])) < HOLD_M
    hung = res.t > ev.t + 1.0
    attach_I = np.array([x[:3] + C_IB(*x[3:6]) @ bob.attach_B for x in res.x[hung]])
    string = np.linalg.norm(res.bob[hung] - attach_I, axis=1)
    assert np.all(np.abs(string - bob.length) < HOLD_M)
    assert np.all(res.bob[hung, 2] < attach_I[:, 2])  # below the leg


def step_in_x(sc: Scenario, res: Result) -> None:
    """Hover at 1 m, then a 1 m step in x at t = 3 s: it holds the hover, then the new point."""
    ref = sc.reference
    assert isinstance(ref, Steps) and ref.start == (0.0, 0.0, 1.0)
    assert ref.times == (3.0,) and ref.positions == ((1.0, 0.0, 1.0),)
    assert settled_error(res, 3.0) < HOLD_M
    assert settled_error(res) < HOLD_M


def thesis_step(sc: Scenario, res: Result) -> None:
    """2 m in x and y and 0.75 m in z at t = 1 s: it arrives and holds the new point."""
    ref = sc.reference
    assert isinstance(ref, Steps) and ref.times == (1.0,)
    assert np.allclose(np.subtract(ref.positions[0], ref.start), (2.0, 2.0, 0.75))
    assert settled_error(res) < HOLD_M


def delivery(sc: Scenario, res: Result) -> None:
    """A 60 g package picked up at t = 2 s, a horizontal path, dropped at t = 14 s: the
    vehicle ends over the last waypoint (its height still recovering from the drop)."""
    attached(sc, 2.0, 0.060, None)
    assert [(e.t, e.name) for e in only(sc.events, Detach)] == [(14.0, "package")]
    ref = sc.reference
    assert isinstance(ref, Waypoints)
    assert len({p[2] for p in ref.positions}) == 1  # horizontal
    assert np.ptp(res.ref[:, 2]) == 0.0
    assert settled_error(res, axes=slice(0, 2)) < HOLD_M


def crazyflie_hover(sc: Scenario, res: Result) -> None:
    """The Crazyflie 2.1 with the firmware's altitude hold, the velocity L1 holds its point."""
    assert sc.airframe.name == "Bitcraze Crazyflie 2.1" and sc.onboard.ki_att > 0.0
    assert sc.controller == "l1_velocity" and isinstance(sc.reference, Hold)
    assert settled_error(res) < HOLD_M


def crazyflie_clamp(sc: Scenario, res: Result) -> None:
    """Lesson 6's clamp scaled to the Crazyflie: the same share of the vehicle's mass (63 g
    of 429 g, 4 g of 27 g, 15 %) on the aft-right motor mount at t = 2 s; the velocity L1
    returns to its hover point."""
    ev = attached(sc, 2.0, 0.004, (-1.0, -1.0))
    assert ev.payload.mass / sc.airframe.mass.m == pytest.approx(0.063 / 0.429, rel=0.02)
    assert sc.controller == "l1_velocity" and res.completed
    assert settled_error(res, 2.0) < HOLD_M  # at its point before the clamp
    assert np.max(np.linalg.norm(res.x[:, :3] - res.ref[:, :3], axis=1)) > 10 * HOLD_M
    assert settled_error(res) < HOLD_M


def crazyflie_step(sc: Scenario, res: Result) -> None:
    """The Crazyflie with the firmware's altitude hold, baseline: a 2 m step in x at
    t = 1 s from a hover at 1.6 m (where it starts); it holds the new point."""
    assert sc.airframe.name == "Bitcraze Crazyflie 2.1" and sc.onboard.ki_att > 0.0
    ref = sc.reference
    assert sc.controller == "baseline" and isinstance(ref, Steps) and ref.times == (1.0,)
    assert ref.start[2] == 1.6 and np.allclose(np.subtract(ref.positions[0], ref.start), (2, 0, 0))
    assert np.allclose(res.x[0, :3], ref.start)
    assert settled_error(res) < HOLD_M


#: scenario name -> (phrases of its description that each check tests, the check)
CLAIMS: dict[str, tuple[tuple[str, ...], Callable[[Scenario, Result], None]]] = {
    "free-fall": (("Motors and drag off", "tilted", "falls at g without turning"), free_fall),
    "tumble": (
        ("Torque-free", "zero gravity", "rotors and drag off", "offset CG", "full inertia"),
        torque_free,
    ),
    "hover-disturbance-baseline": (
        ("63 g clamp", "aft-right leg", "0.17 m", "t = 2 s", "settles off its hover point"),
        baseline_with_clamp,
    ),
    "hover-disturbance-l1": (
        ("63 g", "aft-right leg", "0.17 m", "velocity-based L1", "returns to its hover point"),
        l1_with_clamp,
    ),
    "pendulum": (
        ("50 g", "55 cm below the back-left leg", "t = 2 s", "holds its height"),
        pendulum,
    ),
    "hover-step": (("Hover at 1 m", "1 m step in x at t = 3 s", "baseline"), step_in_x),
    "step-baseline": (("2 m in x and y and 0.75 m in z at t = 1 s",), thesis_step),
    "crazyflie-hover": (
        ("Crazyflie 2.1", "velocity-based L1", "holds its hover point"),
        crazyflie_hover,
    ),
    "crazyflie-clamp": (
        (
            "clamp scaled to the Crazyflie 2.1",
            "4 g on its aft-right motor mount",
            "velocity-based L1",
            "returns to its hover point",
        ),
        crazyflie_clamp,
    ),
    "crazyflie-formation": (
        (
            "Crazyflie 2.1",
            "baseline",
            "hovers at 1.6 m",
            "steps 2 m in x at t = 1 s",
            "holds its new point",
        ),
        crazyflie_step,
    ),
    "delivery-baseline": (
        ("60 g package at t = 2 s", "horizontal", "drop it at t = 14 s"),
        delivery,
    ),
}


def test_every_scenario_has_its_claims_checked():
    assert sorted(CLAIMS) == available_scenarios(), "a scenario without a checked description"


@pytest.mark.parametrize("name", available_scenarios())
def test_a_scenario_does_what_its_description_says(name):
    assert name in CLAIMS, f"{name}: add the claims of its description to CLAIMS"
    phrases, check = CLAIMS[name]
    sc = load_scenario(name)
    for phrase in phrases:
        assert phrase in sc.description, (name, phrase, sc.description)
    res = simulate(sc, check_hover=sc.controller != "motors")
    assert res.completed, res.stop_reason
    check(sc, res)


def test_the_checks_fail_with_the_airframe_drag_on():
    """The physics checks can fail: with the default airframe's drag the free fall slows
    and turns, and the tumble loses energy."""
    import dataclasses

    for name in ("free-fall", "tumble"):
        sc = dataclasses.replace(load_scenario(name), drag_B=None)
        assert np.any(sc.truth_drag_B)
        with pytest.raises(AssertionError):
            CLAIMS[name][1](sc, simulate(sc, check_hover=False))
