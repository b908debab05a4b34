"""The Python API: scenarios from code or files, any controller, results that plot and export."""

from __future__ import annotations

import numpy as np
import pytest

from lab.api import (
    Command,
    Controller,
    Flight,
    MassEstimator,
    Scenario,
    Signal,
    Steps,
    compare,
    fly,
)
from lab.control.plugins import ControllerError
from lab.model.errors import ParameterError

SHORT = Scenario(reference=Steps((0.0, 0.0, 1.0), (0.5,), ((0.3, 0.0, 1.0),)), duration=2.0)


class Climb(Controller):
    """Holds the attitude level and the height (a controller defined in a test, as in a cell)."""

    signals = (Signal("e_z", "m"),)

    def step(self, t, y, r):
        e_z = r.position[2] - y.position[2]
        return Command(0.0, 0.0, 0.0, 2.0 * e_z), {"e_z": e_z}


def test_any_controller_flies_a_scenario_from_code_or_a_name():
    by_class = fly(SHORT, controller=Climb)
    by_instance = fly(SHORT, controller=Climb())
    assert by_class.label == "Climb" and np.array_equal(by_class.x, by_instance.x)
    assert fly(SHORT).label == "baseline"
    l1 = fly(SHORT, controller="l1_velocity", seed=3)
    assert l1.scenario.seed == 3 and l1.signal_names[0] == "sigma_hat_x"
    assert fly("hover-step", duration=1.0).completed
    # the same built-in through its Python step: the same flight
    assert np.array_equal(fly(SHORT, compiled=False).x, fly(SHORT).x)


def test_results_export_and_plot():
    res = fly(SHORT, controller="l1_position")
    frame = res.to_pandas()
    assert frame.index.name == "t" and len(frame) == len(res.t)
    np.testing.assert_array_equal(frame["sigma_hat_x"].to_numpy(), res.signal("sigma_hat_x"))
    for kind in ("position", "attitude", "commands", "forces", "signals", "u_x"):
        assert len(res.plot(kind).axes) >= 1
    fig = compare([res, fly(SHORT)], "position")
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert labels == ["reference", "l1_position", "baseline"]
    assert res.summary()["controller"] == "l1_position"


def test_mistakes_are_named():
    with pytest.raises(ParameterError, match="choose one of"):
        fly(SHORT).plot("nothing")
    with pytest.raises(ParameterError, match="choose from"):
        fly(SHORT, controller="pid")
    with pytest.raises(ControllerError, match="is not a controller"):
        fly(SHORT, controller=dict)
    with pytest.raises(ParameterError, match="signals"):
        fly(SHORT).signal("sigma_hat_x")


def test_an_estimator_rides_beside_a_flight_without_changing_it():
    est = MassEstimator()
    flight = Flight(SHORT, observer=est)
    flight.advance()
    assert np.array_equal(flight.result().x, fly(SHORT).x)
    assert len(est.history().t) == round(SHORT.duration * SHORT.sensor.rate)
    true_m = SHORT.truth_phases()[0].mass.m
    e = est.estimate()
    assert abs(e.m - true_m) <= 3.0 * e.m_std < 0.05 * true_m
