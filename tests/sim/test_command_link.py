"""The vehicle's response to its commands: the command link's transport delay and the lags
of the onboard controller (docs/vehicle-response.md §2, §3: 100 ms delay, 0.10-0.14 s tilt)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from lab.control.onboard import OnboardParams
from lab.model.errors import ParameterError
from lab.sim.flight import simulate
from lab.sim.reference import Steps
from lab.sim.result import Result
from lab.sim.scenario import Scenario
from lab.sim.sensors import SensorParams
from tests.tolerance import roundoff


def step_flight(onboard: OnboardParams) -> Result:
    """Noiseless hover at 1 m, then a 1 m step in x at t = 0.5 s, forces logged at 1 kHz."""
    sc = Scenario(
        controller="baseline",
        reference=Steps((0.0, 0.0, 1.0), (0.5,), ((1.0, 0.0, 1.0),)),
        duration=1.5,
        sensor=SensorParams.noiseless(),
        onboard=onboard,
    )
    return simulate(dataclasses.replace(sc, rates=dataclasses.replace(sc.rates, log=1000.0)))


def first_answer(res: Result) -> float:
    """When the rotor forces first leave their hover values [s].

    Before the step the noiseless hover holds its forces to their round-off (2 ulp of 1 N
    measured); a commanded step moves them by orders of magnitude more.
    """
    steps = round(res.t[-1] * 1000.0)
    moved = np.any(np.abs(res.forces - res.forces[0]) > roundoff(res.forces[0], steps), axis=1)
    return float(res.t[np.argmax(moved)])


@pytest.mark.parametrize("delay", [0.05, 0.1, 0.2])
def test_the_rotors_answer_a_command_exactly_the_link_delay_later(delay):
    direct = first_answer(step_flight(OnboardParams(command_delay=0.0)))
    late = first_answer(step_flight(OnboardParams(command_delay=delay)))
    assert 0.5 <= direct < 0.5 + 1 / 70 + 0.005  # the next 70 Hz command, the next 200 Hz update
    # the same command arrives `delay` later, then waits for the next 200 Hz onboard update;
    # the times are k * 1 ms, each rounded once: compared to the rounding of seconds
    slack = roundoff(1.5, 4)
    assert delay - slack <= late - direct < delay + 0.005 + slack


def test_the_attitude_lag_puts_the_tilt_response_in_the_measured_range():
    """63 % of a commanded tilt in 0.10-0.14 s (tum_ardrone) with the default lag; about
    0.075 s without it."""

    def t63(onboard: OnboardParams) -> float:
        res = step_flight(dataclasses.replace(onboard, command_delay=0.0))
        pitch, cmd = res.x[:, 4], res.cmd[:, 1]
        k0 = int(np.argmax(np.abs(cmd) > 1e-6))  # the command's first sample
        target = cmd[k0]
        k = k0 + int(np.argmax(np.abs(pitch[k0:]) >= 0.632 * abs(target)))
        return float(res.t[k] - res.t[k0])

    assert 0.10 <= t63(OnboardParams()) <= 0.14
    assert t63(OnboardParams(att_cmd_tau=0.0)) < 0.09


def test_stronger_descents_and_climb_lag_change_the_climb_response():
    sc = Scenario(
        controller="baseline",
        reference=Steps((0.0, 0.0, 1.5), (0.5,), ((0.0, 0.0, 1.0),)),
        duration=2.0,
        sensor=SensorParams.noiseless(),
    )
    z = {
        name: simulate(dataclasses.replace(sc, onboard=ob)).x[:, 2]
        for name, ob in {
            "default": OnboardParams(),
            "double descent": OnboardParams(descent_gain=2.0),
            "slow climb": OnboardParams(climb_cmd_tau=0.5),
        }.items()
    }
    i = len(z["default"]) // 2  # t = 1 s, half a second into the descent
    assert z["double descent"][i] < z["default"][i] < z["slow climb"][i]


@pytest.mark.parametrize(
    "field, value",
    [
        ("command_delay", -0.01),
        ("command_delay", 0.8),
        ("att_cmd_tau", -1.0),
        ("descent_gain", 0.0),
    ],
)
def test_impossible_vehicle_responses_are_refused_with_the_value_named(field, value):
    with pytest.raises(ParameterError, match=f"onboard.{field}"):
        OnboardParams(**{field: value})


def test_switching_a_lag_on_mid_flight_starts_from_the_command_being_flown():
    """Without a lag the lag states follow the commands, so a lag switched on in the browser
    takes over smoothly instead of restarting from zero."""
    from lab.sim.flight import Flight

    sc = Scenario(
        controller="baseline",
        reference=Steps((0.0, 0.0, 1.0), (0.2,), ((1.0, 0.0, 1.0),)),
        duration=3.0,
        sensor=SensorParams.noiseless(),
        onboard=OnboardParams(att_cmd_tau=0.0),
    )
    f, twin = Flight(sc), Flight(sc)
    f.advance(0.6)
    twin.advance(0.6)
    pitch_cmd = f.state.onboard[0].pitch_cmd
    assert abs(pitch_cmd) > 0.05  # the step is being flown, nose down
    f.set_onboard(OnboardParams(att_cmd_tau=0.05))
    f.advance(0.01)
    twin.advance(0.01)
    # the lag moves from the command being flown towards the new commands: no further than
    # the command itself moved meanwhile (the twin without the lag); restarting from zero
    # would drop it by 18 % of pitch_cmd in these 10 ms
    assert abs(f.state.onboard[0].pitch_cmd - pitch_cmd) <= abs(
        twin.state.onboard[0].pitch_cmd - pitch_cmd
    )
