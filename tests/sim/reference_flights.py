"""The flights pinned by ``test_reference_flights.py`` (also run to regenerate the data)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from lab.model.mass_properties import RigidPayload
from lab.model.pendulum import SuspendedPayload
from lab.sim.events import Attach, Hang, Push
from lab.sim.flight import simulate
from lab.sim.reference import Steps
from lab.sim.scenario import Scenario

DATA = Path(__file__).parent / "data" / "reference_flights.json"
STACKS = ("baseline", "l1_velocity", "l1_position", "l1_attitude", "velocity_tracking")


def scenarios() -> dict[str, Scenario]:
    """2 s flights of every stack with noise, a step, a payload, a push and a pendulum."""
    from lab.schema.airframe import load_airframe

    legs = load_airframe()
    ref = Steps((0.0, 0.0, 1.0), (0.2,), ((0.4, -0.3, 1.2),))
    clamp = RigidPayload(0.063, legs.leg("aft_right"), name="clamp")
    bob = SuspendedPayload(0.05, 0.55, legs.leg("back_left"), swing=0.2, name="bob")
    events = (Attach(0.5, clamp), Push(1.0, 0.1, np.array([0.4, 0.0, 0.0])), Hang(1.3, bob))
    out = {
        s: Scenario(name=s, controller=s, reference=ref, duration=2.0, seed=7, events=events)
        for s in STACKS
    }
    out["motors"] = Scenario(
        name="motors", controller="motors", duration=0.5, fixed_forces=(1.1, 1.0, 1.1, 1.05)
    )
    return out


def summary(res) -> dict[str, list[float]]:
    """What is pinned: the final truth, the last sample of every logged series, and sums."""
    return {
        "final_state": res.final_state.tolist(),
        "bob": res.bob[-1].tolist(),
        "meas_last": res.meas[-1].tolist(),
        "cmd_sum": res.cmd.sum(axis=0).tolist(),
        "forces_sum": res.forces.sum(axis=0).tolist(),
        "signals_sum": res.signals[:, : len(res.signal_names)].sum(axis=0).tolist(),
        "mean_error_m": [res.mean_position_error()],
        "cost_7_9": [res.cost()],
    }


def compute() -> dict[str, dict[str, list[float]]]:
    return {name: summary(simulate(sc)) for name, sc in scenarios().items()}


if __name__ == "__main__":
    DATA.write_text(json.dumps(compute(), indent=1) + "\n")
    print(f"wrote {DATA}", file=sys.stderr)
