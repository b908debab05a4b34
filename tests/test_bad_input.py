"""Every kind of impossible input is refused with a message naming the value and the reason.

The cases here are the table in ``docs/bad-input.md``; a test keeps the two in sync.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from lab.analysis.l1_closed_loop import VelocityL1Params
from lab.app.gate import parse_max_browsers, parse_origin
from lab.control.architectures import L1Config
from lab.control.l1 import L1AxisParams, pack_l1_axis
from lab.control.onboard import OnboardParams
from lab.estimation.estimator import EstimatorSettings, MassEstimator
from lab.lessons.lesson_file import load_lesson, parse_lesson
from lab.lessons.template import fill as fill_template
from lab.model.airframe import Rotor
from lab.model.equilibrium import require_hover
from lab.model.errors import ParameterError
from lab.model.mass_properties import MassProperties, RigidPayload
from lab.model.pendulum import SuspendedPayload
from lab.schema.airframe import load_airframe
from lab.sim.events import Push
from lab.sim.flight import Flight
from lab.sim.reference import Hold, Steps, Waypoints
from lab.sim.scenario import FlightVolume, Rates, Scenario
from lab.sim.scenario_file import load_fleet, load_scenario, scenario_from_text
from lab.sim.sensors import SensorParams

DOCS = Path(__file__).resolve().parents[1] / "docs" / "bad-input.md"
LESSON_DIR_FILES = {
    p.name[:2]: p for p in (Path(__file__).resolve().parents[1] / "lessons").glob("*.md")
}
J0 = np.diag([2.24e-3, 2.99e-3, 4.8e-3])


def _binary_file() -> Path:
    import tempfile

    path = Path(tempfile.mkdtemp()) / "garbled.toml"
    path.write_bytes(b"\xff\xfe\x00 not text")
    return path


def _fleet_file(vehicles: str) -> Path:
    """A fleet file of a hover with these ``[[vehicles]]`` tables."""
    import tempfile

    path = Path(tempfile.mkdtemp()) / "fleet.toml"
    path.write_text(f"duration = 1.0\n{vehicles}")
    return path


def _airframe_file(old: str, new: str) -> Path:
    """A copy of the default airframe file with ``old`` replaced by ``new``."""
    import tempfile

    from lab.model.airframe import AIRFRAME_DIR

    path = Path(tempfile.mkdtemp()) / "mine.toml"
    path.write_text((AIRFRAME_DIR / "ardrone2.toml").read_text().replace(old, new))
    return path


#: a controller file; each case below breaks one thing in it
CONTROLLER = """\
from lab.control.interface import Command, Controller, Signal


class Hover(Controller):
    signals = (Signal("e_z", "m", "height error"),)

    def step(self, t, y, r):
        e_z = r.position[2] - y.position[2]
        return Command(0.0, 0.0, 0.0, 1.5 * e_z), {"e_z": e_z}
"""


def _controller(old: str = "", new: str = "", cls: str = "Hover") -> str:
    """The spec FILE.py:Hover of :data:`CONTROLLER` with ``old`` replaced by ``new``."""
    import tempfile

    path = Path(tempfile.mkdtemp()) / "hover.py"
    path.write_text(CONTROLLER.replace(old, new) if old else CONTROLLER)
    return f"{path}:{cls}"


def _folder_of(spec: str) -> str:
    return str(Path(spec.rpartition(":")[0]).parent)


def scenario_beside_controller(text: str) -> None:
    """Read the scenario file ``text`` as ``f.toml`` beside the file of :data:`CONTROLLER`
    (``hover.py``), in a folder that is not the working one."""
    scenario_from_text(text, str(Path(_folder_of(_controller())) / "f.toml"))


def _fly(spec: str) -> None:
    from lab.sim.flight import simulate

    simulate(Scenario(duration=0.5, controller=spec))


#: the outside try: two frames up from a step in the simulator's process is the flight's
#: command tick, whose local ``st`` is the flight's state; it writes the true height
_WALK = "__import__('inspect').currentframe().f_back.f_back.f_locals['st'].x[2] = 1.489\n        "


def _fly_isolated(spec: str) -> None:
    """:func:`_fly` with the controller in a process of its own (small limits)."""
    from lab.control.isolation import Limits, isolated

    with isolated(Limits(step=0.05, load=0.5)):
        _fly(spec)


#: a small compare lesson; each case breaks one thing in it
LESSON = """+++
name = "mine"
title = "My lesson"
experiment = "compare"
variants = ["baseline", "l1_velocity"]
window = [2.0, 22.0]
[scenario]
duration = 22.0
[thesis.mean_error_m]
baseline = 0.233
+++
# My lesson
"""


def broken_lesson(old: str, new: str):
    """Parse :data:`LESSON` with ``old`` replaced by ``new``."""
    return lambda: parse_lesson(LESSON.replace(old, new), "l.md")


def broken_wind_lesson(old: str, new: str):
    """Parse the wind lesson with ``old`` replaced by ``new``."""
    text = LESSON_DIR_FILES["15"].read_text()
    assert old in text, old
    return lambda: parse_lesson(text.replace(old, new, 1), "w.md")


def sc(text: str):
    """Read the scenario file ``text`` (as ``f.toml``)."""
    return lambda: scenario_from_text(text, "f.toml")


def lesson_text(front: str):
    """Parse a lesson whose front matter is ``front``."""
    return lambda: parse_lesson(f"+++\n{front}+++\n# L\n", "l.md")


def fifo_scenario() -> None:
    import tempfile

    path = Path(tempfile.mkdtemp()) / "x.toml"
    os.mkfifo(path)
    load_scenario(path)


def cli_options(command: str, **given: str):
    from lab.schema.cli import options

    return lambda: options(command, given)


def fly(text: str):
    """Read and fly the scenario file ``text``."""

    def run() -> None:
        from lab.sim.flight import simulate

        simulate(scenario_from_text(text, "f.toml"))

    return run


def quiet(fn):
    """``fn`` with every warning an error: a refusal comes before numpy meets the value."""

    def run() -> None:
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("error")
            fn()

    return run


def full_disk() -> None:
    """A lesson's results written to a full disk: the write of result.json fails (ENOSPC)."""
    import errno
    import tempfile
    from unittest import mock

    from lab.lessons.result import LessonResult
    from lab.output import replace_folder

    out = Path(tempfile.mkdtemp()) / "out"
    full = OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), "result.json")
    with mock.patch.object(Path, "write_text", side_effect=full):
        with replace_folder("--out", out) as staging:
            LessonResult("l", "L", metrics={"x": 1.0}).write(staging)


def one_path_twice() -> None:
    import tempfile

    path = str(Path(tempfile.mkdtemp()) / "r.json")
    cli_options("run", target="hover-step", json=path, csv=path)()


L1 = 'duration = 2.0\ncontroller = "l1_velocity"\n[l1]\n'
TC = 'name = "t"\ntitle = "T"\nexperiment = "tuning-contour"\n[scenario]\nduration = 2.0\n'
AT = (
    'name = "a"\ntitle = "A"\nexperiment = "auto-tune"\n[scenario]\nduration = 2.0\n'
    "[domain]\nomega_c = [0.5, 6.0, 0.1]\npole = [0.6, 6.0, 0.15]\n"
    "[landscape]\nomega_c = [0.5, 6.0, 0.3]\npole = [0.6, 6.0, 0.6]\n"
)
SAFE = "[safety]\nmax_cost_over_seed = 1.35\n"
L1B = 'name = "b"\ntitle = "B"\nexperiment = "l1-basics"\nduration = 8.0\n'
ILC = 'name = "i"\ntitle = "I"\nexperiment = "ilc"\n'
SHARED = 'name = "s"\ntitle = "S"\nexperiment = "shared-trajectory"\n'
NOMINAL = '[[fleet]]\nname = "nominal"\n'
EOA = 'name = "e"\ntitle = "E"\nexperiment = "estimate-or-adapt"\n[scenario]\nduration = 20.0\n'
PARAMETRIC = 'duration = 1\ncontroller = "parametric"\n[estimator]\n'
DEEP = "duration = 1.0\nx = " + "{a = " * 1000 + "1" + "}" * 1000 + "\n"


def mp(**kw):
    args = {"m": 0.43, "r_off": (0, 0, 0), "J": J0} | kw
    return MassProperties(**args)


CASES = {
    "mass-zero": (lambda: mp(m=0.0), "m", "greater than zero"),
    "mass-negative": (lambda: mp(m=-0.1), "m", "greater than zero"),
    "mass-nan": (lambda: mp(m=float("nan")), "m", "finite"),
    "mass-inf": (lambda: mp(m=float("inf")), "m", "finite"),
    "cg-nan": (lambda: mp(r_off=(0.0, float("nan"), 0.0)), "r_off", "finite"),
    "inertia-not-symmetric": (
        lambda: mp(J=J0 + np.triu(np.full((3, 3), 1e-4), 1)),
        "J",
        "symmetric",
    ),
    "inertia-not-positive-definite": (
        lambda: mp(J=np.diag([1e-3, -1e-3, 2e-3])),
        "J",
        "not positive definite",
    ),
    "inertia-triangle-inequality": (
        lambda: mp(J=np.diag([1e-3, 1e-3, 3e-3])),
        "J",
        "triangle inequality",
    ),
    "inertia-too-small-for-cg": (
        lambda: mp(J=np.diag([1e-5] * 3), r_off=(0.1, 0, 0)),
        "J",
        "about the CG",
    ),
    "inertia-wrong-shape": (lambda: mp(J=[[1e-3, 0], [0, 1e-3]]), "J", "3x3"),
    "cg-unbalanceable": (
        lambda: require_hover(
            MassProperties.from_cg_inertia(0.43, (0.17, 0, 0), J0), load_airframe().rotor
        ),
        "r_off",
        "cannot hover",
    ),
    "payload-too-heavy": (
        lambda: require_hover(
            load_airframe().mass.with_payload(RigidPayload(1.0, (0, 0, 0))), load_airframe().rotor
        ),
        "mass",
        "cannot hover",
    ),
    "payload-mass-zero": (
        lambda: RigidPayload(0.0, (0, 0, 0)),
        "payload.mass",
        "greater than zero",
    ),
    "pendulum-length": (lambda: SuspendedPayload(0.05, -0.5, (0, 0, 0)), "pendulum.length", "> 0"),
    "omega-c-not-positive": (lambda: L1AxisParams(omega_c=0.0), "l1.omega_c", "cutoff must be > 0"),
    "predictor-pole-unstable": (lambda: L1AxisParams(m=-2.1), "l1.m", "stable"),
    "gamma-not-positive": (lambda: L1AxisParams(Gamma=-5.0), "l1.Gamma", "adaptation rate"),
    "gamma-too-large-for-rate": (
        lambda: pack_l1_axis(L1AxisParams(Gamma=1e6), 1 / 70),
        "l1.Gamma",
        "too large",
    ),
    "sigma-max-not-positive": (
        lambda: L1AxisParams(sigma_max=0.0),
        "l1.sigma_max",
        "projection bound",
    ),
    "filter-order-unsupported": (
        lambda: L1AxisParams(filter_order=2),
        "l1.filter_order",
        "1 and 3",
    ),
    "analysis-bound-negative": (
        lambda: VelocityL1Params(A=((1.0,), (1.0, 1.0)), L=-0.1),
        "L",
        "a bound must be a finite number >= 0",
    ),
    "l1-architecture-unknown": (lambda: L1Config("torque"), "l1.architecture", "choose one of"),
    "time-step-too-large": (
        lambda: Rates(dynamics=50.0),
        "rates.dynamics",
        "too large for the integrator",
    ),
    "rate-not-dividing": (
        lambda: (
            Scenario(rates=Rates(onboard=300.0))
            and __import__("lab.sim.flight", fromlist=["Flight"]).Flight(
                Scenario(rates=Rates(onboard=300.0))
            )
        ),
        "rates.onboard",
        "divide",
    ),
    "event-after-end": (
        lambda: Scenario(duration=5.0, events=(Push(9.0),)),
        "events[0].t",
        "after the end",
    ),
    "event-negative-time": (
        lambda: Scenario(duration=5.0, events=(Push(-1.0),)),
        "events[0].t",
        ">= 0",
    ),
    "push-duration": (lambda: Push(1.0, duration=0.0), "push.duration", "> 0"),
    "reference-times-not-increasing": (
        lambda: Waypoints((0.0, 2.0, 1.0), ((0, 0, 1),) * 3),
        "reference.times",
        "increase",
    ),
    "reference-below-the-floor": (
        lambda: FlightVolume().require_reachable(Hold((0.0, 0.0, -3.0))),
        "reference",
        "below the floor",
    ),
    "reference-outside-the-room": (
        lambda: FlightVolume(xy_max=4.0).require_reachable(
            Steps((0.0, 0.0, 1.0), (2.0,), ((5.0, 0.0, 1.0),))
        ),
        "reference",
        "2 s from now it would be outside the room",
    ),
    "reference-position-nan": (
        lambda: Steps((0, 0, float("nan"))).sample(np.zeros(1)),
        "reference.start",
        "finite",
    ),
    "sensor-noise-negative": (
        lambda: SensorParams(noise_position=-1.0),
        "sensor.noise_position",
        ">= 0",
    ),
    "command-delay-negative": (
        lambda: OnboardParams(command_delay=-0.05),
        "onboard.command_delay",
        ">= 0 s",
    ),
    "command-delay-too-long": (
        lambda: OnboardParams(command_delay=2.0),
        "onboard.command_delay",
        "fly blind",
    ),
    "duration-not-positive": (lambda: Scenario(duration=0.0), "duration", "> 0"),
    "seed-negative": (lambda: Scenario(seed=-3), "seed", "whole number"),
    "controller-unknown": (lambda: Scenario(controller="pid"), "controller", "unknown controller"),
    "rotor-limits-inverted": (
        lambda: Rotor(0.19, 1e-7, 0.016, 5000.0, 4000.0),
        "rotor.omega_min",
        "below",
    ),
    "airframe-unknown": (lambda: load_airframe("blimp"), "airframe", "no such airframe"),
    "airframe-unknown-key": (
        lambda: load_airframe(_airframe_file("k_f = 1.2e-7", "kf = 1.2e-7")),
        "rotor.kf",
        "unknown key; allowed here: arm_length",
    ),
    "drag-negative": (
        lambda: scenario_from_text("duration = 5\n[vehicle]\ndrag_B = [0.2, -0.1, 0]\n", "f.toml"),
        "vehicle.drag_B",
        "must be >= 0 N/(m/s)",
    ),
    "drag-wrong-length": (
        lambda: scenario_from_text("duration = 5\n[vehicle]\ndrag_B = [0.2, 0.2]\n", "f.toml"),
        "vehicle.drag_B",
        "list of 3 numbers",
    ),
    "drag-wrong-type": (
        lambda: scenario_from_text("duration = 5\n[vehicle]\ndrag_B = false\n", "f.toml"),
        "vehicle.drag_B",
        "list of 3 numbers",
    ),
    "scenario-unknown": (lambda: load_scenario("no-such-flight"), "scenario", "no such scenario"),
    "lesson-unknown": (lambda: load_lesson("no-such-lesson"), "lesson", "no such lesson"),
    "file-missing-key": (
        lambda: scenario_from_text("controller = 'baseline'\n", "f.toml"),
        "duration",
        "missing key",
    ),
    "file-wrong-type": (
        lambda: scenario_from_text("duration = 'ten'\n", "f.toml"),
        "duration",
        "must be a number",
    ),
    "file-unknown-key-with-line": (
        lambda: scenario_from_text("duration = 5\n\nspeeed = 2\n", "f.toml"),
        "speeed",
        "line 3",
    ),
    "file-not-toml": (
        lambda: scenario_from_text("duration = = 5\n", "f.toml"),
        "file",
        "not valid TOML",
    ),
    "file-unreadable": (lambda: load_scenario(_binary_file()), "file", "cannot be read"),
    "fleet-one-vehicle": (
        lambda: load_fleet(_fleet_file('[[vehicles]]\nname = "a"\n')),
        "vehicles",
        "needs at least 2, not 1",
    ),
    "fleet-overlapping-start": (
        lambda: load_fleet(_fleet_file("[[vehicles]]\n[[vehicles]]\noffset = [0.05, 0.0, 0.0]\n")),
        "vehicles[1].offset",
        "starts with its rotor discs in those of 'v1'",
    ),
    "file-missing": (
        lambda: load_scenario(Path("/nonexistent/flight.toml")),
        "file",
        "no such file",
    ),
    "ilc-settle-negative": (
        lambda: parse_lesson(
            '+++\nname = "i"\ntitle = "I"\nexperiment = "ilc"\n[trajectory]\nsettle = -2.0\n+++\n',
            "i.md",
        ),
        "trajectory.settle",
        "must be >= 0 s",
    ),
    "lesson-unknown-key": (
        broken_lesson("variants", "varients"),
        "varients",
        "unknown key; allowed here:",
    ),
    "lesson-window-reversed": (
        broken_lesson("[2.0, 22.0]", "[22.0, 2.0]"),
        "window",
        "must have t0 < t1",
    ),
    "lesson-variants-empty": (
        broken_lesson('["baseline", "l1_velocity"]', "[]"),
        "variants",
        "needs at least 1, not 0: a list of controllers",
    ),
    "lesson-variant-unknown": (
        broken_lesson('"l1_velocity"', '"l1_velocty"'),
        "l1_velocty",
        "unknown controller",
    ),
    "lesson-thesis-not-a-number": (
        broken_lesson("baseline = 0.233", 'baseline = "x"'),
        "thesis.mean_error_m.baseline",
        "must be a number",
    ),
    "duration-too-long": (lambda: Scenario(duration=1e9), "duration", "<= 3600 s"),
    "serve-origin-not-an-origin": (
        lambda: parse_origin("lab.school.edu/page"),
        "--allow-origin",
        "must be an origin like http://host:8080",
    ),
    "serve-max-browsers-zero": (
        lambda: parse_max_browsers(0),
        "--max-browsers",
        "must be a whole number of browsers >= 1",
    ),
    "lesson-placeholder-malformed": (
        broken_lesson("# My lesson", "# My lesson: {{ mean_error_m.baseline:.2q }}"),
        "placeholder {{ mean_error_m.baseline:.2q }}",
        "bad format spec",
    ),
    "lesson-placeholder-unknown": (
        lambda: fill_template(
            "{{ mean_error_m.basline }}", {"mean_error_m": {"baseline": 0.2}}, "l.md (sheet)"
        ),
        "placeholder {{ mean_error_m.basline }}",
        "the run has no metric 'mean_error_m.basline'; it has: mean_error_m.baseline",
    ),
    "controller-file-missing": (
        lambda: Scenario(controller="/nonexistent/pd.py:PD"),
        "pd.py",
        "no such file",
    ),
    "controller-file-does-not-load": (
        lambda: _fly(_controller("class Hover(Controller):", "class Hover(Controller)")),
        "line 4",
        "does not load: SyntaxError",
    ),
    "controller-class-missing": (
        lambda: _fly(_controller(cls="PD")),
        "class PD",
        "not in the file; controllers there: ['Hover']",
    ),
    "controller-not-a-controller": (
        lambda: _fly(_controller("class Hover(Controller):", "class Hover:")),
        "line 4",
        "is not a controller: subclass lab.control.interface.Controller",
    ),
    "controller-step-signature": (
        lambda: _fly(_controller("def step(self, t, y, r):", "def step(self, y):")),
        "Hover.step",
        "it must take (self, t, y, r)",
    ),
    "controller-step-raises": (
        lambda: _fly(_controller("e_z = r.position[2]", "e_z = 1 / 0 + r.position[2]")),
        "line 8",
        "raised ZeroDivisionError: division by zero (at t = 0.000 s)",
    ),
    "controller-step-nan": (
        lambda: _fly(_controller("Command(0.0, 0.0", "Command(0.0, float('nan')")),
        "Hover.step",
        "returned pitch = nan at t = 0.000 s",
    ),
    "controller-command-shape": (
        lambda: _fly(_controller("Command(0.0, 0.0, 0.0, 1.5 * e_z)", "[0.0, 0.0, 1.5 * e_z]")),
        "Hover.step",
        "returned 3 values at t = 0.000 s; a command is four numbers",
    ),
    "controller-signal-missing": (
        lambda: _fly(_controller('{"e_z": e_z}', "{}")),
        "Hover.step",
        "missing ['e_z']",
    ),
    "controller-command-strings": (
        lambda: _fly(_controller("Command(0.0, 0.0, 0.0, 1.5 * e_z)", '["0", "0", "0", "1"]')),
        "Hover.step",
        "returned roll = '0' (a str) at t = 0.000 s; a command is four numbers (a boolean or "
        "a string is not a number)",
    ),
    "controller-command-from-strings": (
        lambda: _fly(_controller("Command(0.0, 0.0, 0.0,", 'Command("0.0", "0.0", "0.0",')),
        "Hover.step",
        "returned roll = '0.0' (a str) at t = 0.000 s",
    ),
    "controller-command-booleans": (
        lambda: _fly(
            _controller("Command(0.0, 0.0, 0.0, 1.5 * e_z)", "[True, False, False, True]")
        ),
        "Hover.step",
        "returned roll = True (a bool) at t = 0.000 s",
    ),
    "controller-signal-not-a-number": (
        lambda: _fly(_controller('{"e_z": e_z}', '{"e_z": "high"}')),
        "Hover.step",
        "signal e_z = 'high' (a str) at t = 0.000 s is not a number",
    ),
    "controller-step-exits": (
        lambda: _fly(_controller("e_z = r.position[2]", "e_z = __import__('sys').exit(3) or 0")),
        "line 8",
        "called sys.exit(3); a controller cannot end the run (at t = 0.000 s)",
    ),
    "controller-file-exits": (
        lambda: _fly(_controller("from lab", "import sys; sys.exit(0)\nfrom lab")),
        "line 1",
        "file: does not load: called sys.exit(0); a controller cannot end the run",
    ),
    "controller-step-moves-the-truth": (
        lambda: _fly(_controller("e_z = r.position[2]", _WALK + "e_z = r.position[2]")),
        "Hover.step",
        "changed the simulated vehicle while it ran (at t = 0.000 s): a controller reads its "
        "measurement and returns a command; it cannot reach the truth",
    ),
    "isolated-step-reaches-for-the-truth": (
        lambda: _fly_isolated(_controller("e_z = r.position[2]", _WALK + "e_z = r.position[2]")),
        "line 8",
        "Hover.step: raised KeyError: 'st' (at t = 0.000 s)",
    ),
    "isolated-step-exits": (
        lambda: _fly_isolated(
            _controller("e_z = r.position[2]", "e_z = __import__('os')._exit(0)")
        ),
        "Hover.step",
        "its process exited with code 0 during step 1 at t = 0.000 s",
    ),
    "isolated-step-crashes": (
        lambda: _fly_isolated(
            _controller("e_z = r.position[2]", "e_z = __import__('ctypes').string_at(0)")
        ),
        "Hover.step",
        "its process crashed (signal SIGSEGV) during step 1 at t = 0.000 s",
    ),
    "isolated-step-over-budget": (
        lambda: _fly_isolated(
            _controller("e_z = r.position[2]", "while t > 0.01: pass\n        e_z = r.position[2]")
        ),
        "Hover.step",
        "step 2 at t = 0.014 s did not return within its time budget of 0.05 s (no answer after",
    ),
    "isolated-file-hangs-at-import": (
        lambda: _fly_isolated(_controller("from lab", "while True: pass\nfrom lab")),
        "file",
        "loading the file did not return within 0.5 s (no answer after",
    ),
    "controller-in-scenario-file": (
        lambda: scenario_from_text('duration = 5\ncontroller = "gone.py:PD"\n', "f.toml"),
        "f.toml, line 2",
        "gone.py: file: no such file",
    ),
    "wind-speed-negative": (
        sc("duration = 5\n[wind]\nspeed = -2.0\n"),
        "f.toml, line 3",
        "wind.speed = -2.0: must be >= 0 m/s (a speed: turn the direction for the other way",
    ),
    "wind-speed-too-strong": (
        sc("duration = 5\n[wind]\nspeed = 1e9\n"),
        "f.toml, line 3",
        "wind.speed = 1000000000.0: must be <= 50 m/s",
    ),
    "wind-direction-a-text": (
        sc('duration = 5\n[wind]\ndirection = "north"\n'),
        "f.toml, line 3",
        "wind.direction = 'north': must be a number in deg",
    ),
    "wind-turbulence-unknown": (
        sc('duration = 5\n[wind]\nspeed = 2.0\nturbulence = "gale"\n'),
        "f.toml, line 4",
        "wind.turbulence = 'gale': must be one of 'none', 'light', 'moderate', 'severe'",
    ),
    "wind-turbulence-without-wind": (
        sc('duration = 5\n[wind]\nturbulence = "light"\n'),
        "wind.speed",
        "turbulence needs a steady wind > 0 m/s to carry the gusts past the vehicle",
    ),
    "wind-level-and-w20": (
        sc('duration = 5\n[wind]\nspeed = 2.0\nturbulence = "light"\nw20 = 4.0\n'),
        "f.toml, line 5",
        "wind.w20 = 4.0: give a turbulence level or w20, not both",
    ),
    "wind-w20-nan": (
        sc("duration = 5\n[wind]\nspeed = 2.0\nw20 = nan\n"),
        "f.toml, line 4",
        "wind.w20 = nan: must be finite",
    ),
    "wind-altitude-too-high": (
        sc("duration = 5\n[wind]\naltitude = 500.0\n"),
        "f.toml, line 3",
        "wind.altitude = 500.0: must be <= 304.8 m (1000 ft: the low-altitude model's top)",
    ),
    "wind-seed-negative": (
        sc("duration = 5\n[wind]\nseed = -1\n"),
        "f.toml, line 3",
        "wind.seed = -1: must be >= 0",
    ),
    "wind-unknown-key": (
        sc("duration = 5\n[wind]\nsped = 2.0\n"),
        "f.toml, line 3",
        "wind.sped = 2.0: unknown key; allowed here: altitude, direction, seed, speed",
    ),
    "wind-lesson-level-w20-negative": (
        broken_wind_lesson('{ name = "gusty", w20 = 6.0 }', '{ name = "gusty", w20 = -6.0 }'),
        "levels[2].w20",
        "levels[2].w20 = -6.0: must be > 0 m/s",
    ),
    "wind-lesson-level-twice": (
        broken_wind_lesson('{ name = "gusty", w20 = 6.0 }', '{ name = "gentle", w20 = 6.0 }'),
        "levels[2].name",
        "levels[2].name = 'gentle': another level has this name",
    ),
    "wind-lesson-seed-twice": (
        broken_wind_lesson("quick_seeds = [0]", "quick_seeds = [0, 0]"),
        "quick_seeds[1]",
        "quick_seeds[1] = 0: is listed twice",
    ),
    "wind-lesson-scenario-duration": (
        broken_wind_lesson("[scenario]\nseed = 0", "[scenario]\nduration = 5.0"),
        "scenario.duration",
        "each [[paths]] item gives its flight's duration",
    ),
    "wind-lesson-turbulence-in-scenario": (
        broken_wind_lesson("direction = 30.0", 'direction = 30.0\nturbulence = "severe"'),
        "scenario.wind.turbulence",
        "the lesson's levels set it in every flight",
    ),
    "wind-lesson-speed-in-scenario": (
        broken_wind_lesson("direction = 30.0", "direction = 30.0\nspeed = 1.5"),
        "scenario.wind.speed",
        "the lesson's levels set it in every flight (the mean wind of their W20 at its height)",
    ),
    "wind-lesson-window-past-the-path": (
        broken_wind_lesson(
            'name = "hover"\nduration = 20.0',
            'name = "hover"\nduration = 20.0\nwindow = [5.0, 30.0]',
        ),
        "paths[0].window",
        "ends after the flight: paths[0].duration = 20 s",
    ),
    "wind-lesson-waypoints-back-in-time": (
        broken_wind_lesson("{ t = 18.0, position", "{ t = 12.0, position"),
        "paths[1].reference.points",
        "must increase",
    ),
    "wind-lesson-too-many-seeds": (
        broken_wind_lesson("seeds = [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]", f"seeds = {list(range(60))}"),
        "seeds",
        "hours of flight records; at most 4 hours fit one lesson run",
    ),
    "estimator-alpha-too-small": (
        quiet(sc(PARAMETRIC + "alpha = 1e-300\n")),
        "f.toml, line 4",
        "estimator.alpha = 1e-300: must be >= 0.0001 (the sigma points' spread",
    ),
    "estimator-prior-too-wide": (
        quiet(sc(PARAMETRIC + "prior_mass_rel = 1e300\n")),
        "f.toml, line 4",
        "estimator.prior_mass_rel = 1e+300: must be <= 1 (a standard deviation > 0; wider says "
        "nothing more",
    ),
    "estimator-walk-too-wide": (
        quiet(sc(PARAMETRIC + "walk_mass_rel = 1e300\n")),
        "f.toml, line 4",
        "estimator.walk_mass_rel = 1e+300: must be <= 1 1/sqrt(s) (wider says nothing more",
    ),
    "estimator-covariance-not-positive": (
        lambda: EstimatorSettings(prior_mass_rel=0.0),
        "estimator.prior_mass_rel",
        "a covariance must be positive",
    ),
    "estimator-noise-not-positive": (
        lambda: EstimatorSettings(noise=(5e-4, -2e-3, 5e-3, 5e-3)),
        "estimator.noise (attitude)",
        "a measurement covariance must be > 0",
    ),
    "estimator-walk-negative": (
        lambda: EstimatorSettings(walk_mass_rel=-0.01),
        "estimator.walk_mass_rel",
        "must be >= 0",
    ),
    "estimator-outputs-unknown": (
        lambda: EstimatorSettings(outputs=("attitude", "gyros")),
        "estimator.outputs",
        "choose from",
    ),
    "estimator-rate-not-the-sensors": (
        lambda: Flight(Scenario(duration=1.0), observer=MassEstimator(EstimatorSettings(rate=100))),
        "estimator.rate",
        "the sensor samples at 200 Hz",
    ),
    "estimator-rate-in-scenario-file": (
        sc(PARAMETRIC + "rate = 70\n"),
        "f.toml, line 4",
        "estimator.rate = 70.0: the sensor samples at 200 Hz",
    ),
    "estimator-noise-in-scenario-file": (
        sc(PARAMETRIC + "noise = [5e-4, 0.0, 5e-3, 5e-3]\n"),
        "f.toml, line 4",
        "estimator.noise[1] = 0.0: must be > 0 (a measurement covariance must be > 0)",
    ),
    "estimator-outputs-in-scenario-file": (
        sc(PARAMETRIC + 'outputs = ["attitude", "gyros"]\n'),
        "estimator.outputs[1]",
        '\'gyros\': must be a list of "position", "attitude", "velocity", "rates"',
    ),
    "estimator-key-unknown": (
        sc(PARAMETRIC + "prior_mass = 0.1\n"),
        "estimator.prior_mass",
        "unknown key; allowed here: alpha, beta,",
    ),
    "estimator-filter-too-long": (
        sc('duration = 3600.0\ncontroller = "parametric"\n[estimator]\nsubsteps = 2\n'),
        "f.toml, line 1",
        "the parametric controller's filter takes 1.44e+06 steps; at most 7.2e+05 fit",
    ),
    "lesson-excitation-unequal": (
        lesson_text(EOA + "[excitation]\ntimes = [5.0, 7.0]\nheadings = [0.8]\n"),
        "excitation.headings",
        "one heading per time",
    ),
    "lesson-unobservable-outputs-twice": (
        lesson_text('unobservable_outputs = ["rates", "rates"]\n' + EOA),
        "unobservable_outputs",
        "a group twice",
    ),
    "lesson-check-after-the-flight": (
        lesson_text("check_after = 1e9\n" + EOA),
        "check_after",
        "check_after = 1000000000.0: must be <= 20 s: the check, that long after the start, "
        "must lie inside the flight (scenario.duration = 20 s)",
    ),
    "lesson-front-matter-missing": (
        lambda: parse_lesson("# no front matter\n", "l.md"),
        "front matter",
        "'+++'",
    ),
    "l1-gain-a-text": (sc(L1 + 'K = "abc"\n'), "l1.K", "line 4: l1.K = 'abc': must be a number"),
    "l1-gain-a-table": (sc(L1 + "K = {a = 1}\n"), "l1.K", "must be a number"),
    "l1-gain-a-boolean": (sc(L1 + "K = true\n"), "l1.K", "l1.K = True: must be a number"),
    "event-type-a-list": (
        sc("duration = 2.0\n[[events]]\ntype = [1]\nt = 1.0\n"),
        "events[0].type",
        "unknown type; choose 'attach'",
    ),
    "event-type-a-table": (
        sc("duration = 2.0\n[[events]]\ntype = {}\nt = 1.0\n"),
        "events[0].type",
        "unknown type",
    ),
    "predictor-pole-too-small": (
        sc(L1 + "m = 1e-300\n"),
        "l1.m",
        "too small for the L1 loop rate 70 Hz",
    ),
    "predictor-pole-too-small-piecewise": (
        sc(L1 + 'm = 1e-300\nlaw = "piecewise"\n'),
        "l1.m",
        "too small for the L1 loop rate",
    ),
    "inertia-a-boolean": (
        sc("duration = 2.0\n[vehicle]\nJ_cg = [true, 3e-3, 5e-3]\n"),
        "vehicle.J_cg[0]",
        "must be a number in kg m^2",
    ),
    "inertia-nan-entry": (
        sc("duration = 2.0\n[vehicle]\nJ = [[nan, 0, 0], [0, 3e-3, 0], [0, 0, 5e-3]]\n"),
        "vehicle.J[0][0]",
        "vehicle.J[0][0] = nan: must be finite",
    ),
    "volume-negative": (
        sc("duration = 2.0\n[volume]\nxy_max = -1.0\n"),
        "volume.xy_max",
        "must be > 0 m",
    ),
    "tilt-cosine-above-one": (
        sc("duration = 2.0\n[onboard]\nmin_tilt_cos = 5\n"),
        "onboard.min_tilt_cos",
        "must be <= 1 (a cosine)",
    ),
    "push-too-long": (
        sc("duration = 2.0\n[[events]]\ntype = 'push'\nt = 0.5\nduration = 1e300\n"),
        "f.toml, line 5",
        "events[0].duration = 1e+300: must be <= 3600 s (the longest flight)",
    ),
    "push-too-strong": (
        sc("duration = 2.0\n[[events]]\ntype = 'push'\nt = 0.5\nforce = [1e300, 0, 0]\n"),
        "events[0].force[0]",
        "must be <= 100 N",
    ),
    "latency-too-long": (
        sc("duration = 2.0\n[sensor]\nlatency = 5e6\n"),
        "sensor.latency",
        "must be <= 0.5 s",
    ),
    "dynamics-rate-too-high": (
        sc("duration = 2.0\n[rates]\ndynamics = 1e7\n"),
        "rates.dynamics",
        "must be <= 10000 Hz",
    ),
    "flight-too-many-steps": (
        sc("duration = 3600.0\n[rates]\ndynamics = 2000\n"),
        "duration",
        "integration steps; at most 3.6e+06",
    ),
    "outer-rate-too-low": (
        sc("duration = 2.0\n[rates]\nouter = 0.001\n"),
        "rates.outer",
        "must be >= 1 Hz",
    ),
    "gravity-too-strong": (
        sc("duration = 2.0\ngravity = 1000.0\n"),
        "gravity",
        "must be <= 30 m/s^2",
    ),
    "gravity-zero-hover": (
        fly("duration = 2.0\ngravity = 0.0\n"),
        "gravity",
        "at gravity = 0 m/s^2",
    ),
    "mass-too-small-to-hover": (
        fly("duration = 2.0\n[vehicle]\nmass = 1e-6\n"),
        "mass",
        "the mass 1e-06 kg is too small",
    ),
    "text-control-character": (
        sc('name = "a\\u001b[31mb"\nduration = 2.0\n'),
        "name",
        "contains the control character '\\x1b'",
    ),
    "file-nested-too-deep": (sc(DEEP), "file", "nest too deeply"),
    "file-a-fifo": (fifo_scenario, "file", "is a FIFO (named pipe), not a regular file"),
    "airframe-file-not-toml": (
        lambda: load_airframe(_airframe_file("[mass]", "[mass] = =")),
        "file",
        "not valid TOML",
    ),
    "airframe-leg-not-a-point": (
        lambda: load_airframe(_airframe_file("[legs]", '[legs]\ncolour = "red"')),
        "legs.colour",
        "must be a list of 3 numbers",
    ),
    "airframe-text-for-a-number": (
        lambda: load_airframe(_airframe_file("k_f = 1.2e-7", 'k_f = "1.2e-7"')),
        "rotor.k_f",
        "must be a number in N/rpm^2",
    ),
    "controller-spec-malformed": (
        sc('duration = 2.0\ncontroller = "ctl.txt:Ctl"\n'),
        "f.toml, line 2: controller = 'ctl.txt:Ctl'",
        "unknown controller; choose from ['baseline'",
    ),
    "controller-class-not-in-scenario-file": (
        lambda: scenario_beside_controller('duration = 2.0\ncontroller = "hover.py:PD"\n'),
        "f.toml, line 2: controller = 'hover.py:PD'",
        "hover.py: class PD: not in the file; controllers there: ['Hover']",
    ),
    "controller-variant-file-missing": (
        broken_lesson('"l1_velocity"]', '"gone.py:PD"]'),
        "l.md, line 5: variants[1] = 'gone.py:PD'",
        "gone.py: file: no such file",
    ),
    "controller-option-file-missing": (
        cli_options("run", target="hover-step", controller="gone.py:PD"),
        "--controller = 'gone.py:PD'",
        "gone.py: file: no such file",
    ),
    "controller-option-null-byte": (
        cli_options("run", target="hover-step", controller="a\x00.py:PD"),
        "--controller",
        "a file name cannot contain a NUL character",
    ),
    "controllers-folder-broken": (
        lambda: cli_options("serve", controllers=_folder_of(_controller("):", ")")))(),
        "--controllers",
        "hover.py, line 4: file: does not load: SyntaxError",
    ),
    "exercise-block-missing": (
        lesson_text(
            'name = "m"\ntitle = "M"\nexperiment = "adaptation-law"\ncontroller = "gone.py"\n'
            "[scenario]\nduration = 2.0\n"
        ),
        "l.md, line 5: controller = 'gone.py'",
        "gone.py: file: no such file",
    ),
    "exercise-block-not-a-block": (
        lambda: cli_options("check", file=_controller().rpartition(":")[0])(),
        "FILE.py",
        "file: must define exactly one L1AxisBlock subclass (found [])",
    ),
    "lesson-thesis-a-number": (
        lesson_text(
            'name = "m"\ntitle = "M"\nexperiment = "compare"\nthesis = 5\n'
            "[scenario]\nduration = 2.0\n"
        ),
        "thesis",
        "thesis = 5: must be a table",
    ),
    "lesson-sensitivity-a-number": (
        broken_lesson("[scenario]", "sensitivity = 5\n[scenario]"),
        "sensitivity",
        "must be a list of [[sensitivity]] tables",
    ),
    "lesson-scenario-a-number": (
        broken_lesson("[scenario]\nduration = 22.0", "scenario = 5"),
        "scenario",
        "must be a table",
    ),
    "lesson-window-past-the-flight": (
        broken_lesson("[2.0, 22.0]", "[5.0, 30.0]"),
        "window",
        "ends after the flight: scenario.duration = 22 s",
    ),
    "lesson-name-a-path": (
        broken_lesson('name = "mine"', 'name = "../x"'),
        "name",
        "lower-case letters",
    ),
    "lesson-too-much-flight": (
        lesson_text(
            'name = "m"\ntitle = "M"\nexperiment = "compare"\n'
            'variants = ["baseline", "l1_velocity", "l1_position", "l1_attitude", '
            '"velocity_tracking"]\n'
            "[scenario]\nduration = 3600.0\n"
        ),
        "variants",
        "hours of flight records; at most 4 hours",
    ),
    "grid-not-numbers": (
        lesson_text(TC + '[grid]\nomega_c = ["a", "b", "c"]\n'),
        "grid.omega_c[0]",
        "must be a number",
    ),
    "grid-step-zero": (
        lesson_text(TC + "[grid]\nomega_c = [1.0, 2.0, 0.0]\n"),
        "grid.omega_c",
        "step > 0",
    ),
    "grid-too-fine": (
        lesson_text(TC + "[grid]\nomega_c = [1.0, 2.0, 1e-6]\n"),
        "grid.omega_c",
        "at most 50 per axis",
    ),
    "auto-tune-no-threshold": (lesson_text(AT), "safety", "missing table [safety]"),
    "auto-tune-threshold-not-above-the-seed": (
        lesson_text(AT + "[safety]\nmax_cost_over_seed = 0.9\n"),
        "safety.max_cost_over_seed",
        "must be > 1 (the seed's own flight must be safe)",
    ),
    "auto-tune-domain-too-fine": (
        lesson_text(AT.replace("[0.5, 6.0, 0.1]", "[0.5, 6.0, 0.01]") + SAFE),
        "domain.omega_c",
        "550 values; at most 100 per axis",
    ),
    "auto-tune-too-many-flights": (
        lesson_text(AT + SAFE + "[safeopt]\nflights = 500\n"),
        "safeopt.flights",
        "must be <= 100",
    ),
    "auto-tune-seed-outside-the-domain": (
        lesson_text(AT + SAFE + "[safeopt]\nseed = [50.0, 50.0]\n"),
        "safeopt.seed",
        "safeopt.seed = [50.0, 50.0]: must lie in the search domain [domain]: omega_c from 0.5 "
        "to 5.9 rad/s, m from 0.6 to 6 1/s (SafeOpt starts from the seed)",
    ),
    "l1-basics-rate-zero": (lesson_text(L1B + "rate = 0\n"), "rate", "must be > 0 Hz"),
    "l1-basics-rate-a-text": (
        lesson_text(L1B + 'rate = "fast"\n'),
        "rate",
        "must be a number in Hz",
    ),
    "l1-basics-gamma-too-large-for-rate": (
        lesson_text(L1B + "gammas = [1e6]\n"),
        "gammas[0]",
        "too large for the L1 loop rate 70 Hz",
    ),
    "ilc-unknown-parameter": (
        lesson_text(ILC + "[ilc]\nTss = 0.05\n"),
        "ilc.Tss",
        "unknown key; allowed here: Ts",
    ),
    "ilc-too-many-iterations": (
        lesson_text(ILC + "iterations = 1000000\n"),
        "iterations",
        "must be <= 30",
    ),
    "shared-learn-from-not-ilc": (
        lesson_text(SHARED + 'learn_from = "step"\n' + NOMINAL),
        "learn_from",
        "is a 'compare' lesson; it must be an 'ilc' lesson",
    ),
    "shared-learn-from-missing": (
        lesson_text(SHARED + 'learn_from = "no-such-lesson"\n' + NOMINAL),
        "learn_from",
        "no such lesson",
    ),
    "shared-works-below-above-one": (
        lesson_text(SHARED + "works_below = 1.5\n" + NOMINAL),
        "works_below",
        "must be <= 1",
    ),
    "shared-vehicle-cannot-hover": (
        lesson_text(SHARED + NOMINAL + '[[fleet]]\nname = "far out"\nr_off = [0.12, 0.0, 0.0]\n'),
        "fleet[1].r_off",
        "this vehicle cannot hover",
    ),
    "shared-vehicle-no-rigid-body": (
        lesson_text(SHARED + '[[fleet]]\nname = "flat"\ninertia_change = [-0.2, -0.2, 0.0]\n'),
        "fleet[0].inertia_change",
        "triangle inequality",
    ),
    "shared-vehicle-too-heavy": (
        lesson_text(SHARED + NOMINAL + '[[fleet]]\nname = "heavy"\nmass_change = 5.0\n'),
        "fleet[1].mass_change",
        "fleet[1].mass_change = 5.0: this vehicle cannot hover: the mass 2.574 kg is too large",
    ),
    "shared-vehicle-cannot-fly": (
        lesson_text(SHARED + NOMINAL + '[[fleet]]\nname = "feather"\ninertia_change = -0.99\n'),
        "fleet[1].inertia_change",
        "fleet[1].inertia_change = -0.99: the vehicle 'feather' cannot fly: its onboard roll "
        "loop (200 Hz, tuned for J_xx = 0.00224 kg m^2) is unstable with J_xx = 2.24e-05 kg "
        "m^2, 100 times its design gain; it is stable below 10 times (inertia_change > -0.9 on x)",
    ),
    "shared-vehicle-name-twice": (
        lesson_text(SHARED + NOMINAL + NOMINAL),
        "fleet[1].name",
        "another vehicle has this name",
    ),
    "shared-fleet-too-large": (
        lesson_text(SHARED + "".join(f'[[fleet]]\nname = "v{i}"\n' for i in range(41))),
        "fleet",
        "at most 40 fit",
    ),
    "load-map-too-fine": (
        lesson_text('name = "l"\ntitle = "L"\nexperiment = "load-limits"\nn_points = 200001\n'),
        "n_points",
        "must be <= 401",
    ),
    "bench-repeats-zero": (cli_options("bench", repeats="0"), "--repeats", "must be >= 1"),
    "bench-repeats-negative": (cli_options("bench", repeats="-3"), "--repeats", "must be >= 1"),
    "warm-workers-zero": (cli_options("warm", workers="0"), "--workers", "must be >= 1"),
    "warm-workers-text": (cli_options("warm", workers="all"), "--workers", "whole number"),
    "serve-host-absent": (
        cli_options("serve", host="10.254.254.254"),
        "--host",
        "this machine cannot listen on it",
    ),
    "run-target-too-long": (
        cli_options("run", target="a" * 5000),
        "target",
        "is 5000 characters long: no lesson, scenario or file has so long a name",
    ),
    "run-series-without-json": (
        cli_options("run", target="hover-step", series=True),
        "--series",
        "needs --json PATH: it writes the time series into that file",
    ),
    "run-json-and-csv-one-path": (
        one_path_twice,
        "--csv",
        "is the path given to --json too; give each its own file",
    ),
    "output-disk-full": (
        full_disk,
        "--out",
        "cannot be written (result.json): No space left on device; nothing was written, and "
        "what the folder held before is kept",
    ),
    "output-a-device": (
        cli_options("run", target="hover-step", json="/dev/full"),
        "--json",
        "is a character device, not a regular file",
    ),
    "output-folder-unwritable": (
        cli_options("run", target="hover-step", csv="/proc/x.csv"),
        "--csv",
        "cannot write in this folder",
    ),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_input_is_refused_with_name_and_reason(case):
    fn, name, words = CASES[case]
    with pytest.raises(ParameterError) as info:
        fn()
    err = info.value
    text = str(err)
    assert name == err.name or name in text, (case, text)
    assert words in text, (case, text)
    assert "\n" not in text, (case, "not one line", text)


def test_an_unhoverable_vehicle_is_described_in_numbers_not_as_an_object():
    with pytest.raises(ParameterError) as info:
        require_hover(MassProperties.from_cg_inertia(1.2, (0.03, 0, 0), J0), load_airframe().rotor)
    text = str(info.value)
    assert "this vehicle cannot hover: the mass 1.2 kg is too large" in text
    assert "MassProperties" not in text and "array(" not in text


def test_docs_table_lists_every_case():
    rows = re.findall(r"^\| `([a-z0-9-]+)` \|", DOCS.read_text(), flags=re.M)
    assert sorted(rows) == sorted(CASES)
    assert len(CASES) >= 25


def test_cli_reports_bad_input_without_a_traceback(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("duration = 5\n[vehicle]\nJ_cg = [1e-3, 1e-3, 3e-3]\n")
    proc = subprocess.run(
        [sys.executable, "-m", "lab.cli", "run", str(bad)], capture_output=True, text=True
    )
    assert proc.returncode == 2
    assert "triangle inequality" in proc.stderr and "Traceback" not in proc.stderr


@pytest.mark.parametrize("name", ["../README.md", "/etc/hostname.md", "05-step.md", "step.md", ""])
def test_lessons_by_name_never_read_a_path(name):
    from lab.lessons.lesson_file import load_lesson_by_name

    with pytest.raises(ParameterError, match="no such lesson"):
        load_lesson_by_name(name)
    assert load_lesson_by_name("step").name == "step"


def test_the_sample_lesson_of_these_cases_is_valid():
    assert parse_lesson(LESSON, "l.md").settings["variants"] == ["baseline", "l1_velocity"]


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["run", "tunning-contour"], "no such lesson or scenario; lessons: ["),
        (["run", "hover-disturbance", "--csv", "x.csv"], "--csv = 'hover-disturbance': applies"),
        (["run", "hover-step", "--quick"], "--quick = 'hover-step': applies to lessons"),
        (["serve", "--port", "-1"], "--port = '-1': must be >= 0 (a TCP port is 1 to 65535"),
        (["serve", "--controllers", "/nonexistent"], "--controllers = '/nonexistent': is not a"),
        (["run", "model", "--controller", "baseline"], "applies to scenarios, compare lessons"),
        (["run", "hover-step", "--controller", "pid"], "--controller = 'pid': unknown controller"),
        (["serve", "--max-browsers", "0"], "--max-browsers = '0': must be >= 1"),
        (["serve", "--allow-origin", "evil.example"], "--allow-origin = ['evil.example']: "),
        (["run", "a" * 5000], "target = 'aaaaaaaa"),
        (["run", "hover-step", "--series"], "--series = 'hover-step': needs --json PATH"),
        (["run", "hover-step", "--json", "r.x", "--csv", "r.x"], "--csv = 'r.x': is the path"),
    ],
)
def test_cli_refuses_options_that_do_not_apply(argv, words, capsys):
    from lab.cli import main

    assert main(argv) == 2
    assert words in capsys.readouterr().err


def test_cli_messages_are_one_short_line(capsys):
    """A 5000-character name is cut short in its message, not echoed whole."""
    from lab.cli import main

    assert main(["run", "a" * 5000]) == 2
    err = capsys.readouterr().err
    assert len(err) < 300 and err.count("\n") == 1 and "Traceback" not in err


def test_cli_reports_a_full_disk_during_a_lesson_in_one_line_and_keeps_the_old_results(
    tmp_path, capsys, monkeypatch
):
    import errno

    from lab.cli import main
    from lab.lessons import runner
    from lab.lessons.result import LessonResult

    out = tmp_path / "out"
    out.mkdir()
    (out / "result.json").write_text("the previous run's")
    monkeypatch.setattr(runner, "run_lesson", lambda *a, **k: LessonResult("step", "Step"))

    def no_space(*args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), "result.json")

    monkeypatch.setattr(Path, "write_text", no_space)
    assert main(["run", "step", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: --out = '{out}': cannot be written (result.json): No space")
    assert err.count("\n") == 1 and "Traceback" not in err
    monkeypatch.undo()
    assert [p.name for p in tmp_path.iterdir()] == ["out"]  # no temporary folder left
    assert [p.name for p in out.iterdir()] == ["result.json"]
    assert (out / "result.json").read_text() == "the previous run's"


def test_cli_checks_the_output_folder_before_running(tmp_path, capsys):
    from lab.cli import main

    a_file = tmp_path / "taken"
    a_file.write_text("")
    assert main(["run", "load-limits", "--quick", "--out", str(a_file)]) == 2
    assert "is a file, not a folder" in capsys.readouterr().err


def test_cli_prints_brackets_in_messages_as_text(tmp_path, capsys):
    """A message's [t0, t1] is text, not terminal markup."""
    from lab.cli import main

    path = tmp_path / "mine.md"
    path.write_text(LESSON.replace("[2.0, 22.0]", '"2-22"'))
    assert main(["run", str(path)]) == 2
    assert "must be [t0, t1], two times in s" in capsys.readouterr().err


def test_one_broken_lesson_file_leaves_the_others_available(tmp_path, monkeypatch):
    """A teacher's typo in one file of the lessons folder hides only that file, and says why."""
    import shutil

    from lab.lessons import lesson_file

    for f in lesson_file.LESSON_DIR.glob("*.md"):
        shutil.copy(f, tmp_path / f.name)
    broken = next(tmp_path.glob("05-*.md"))
    broken.write_text(broken.read_text().replace("variants", "varients", 1))
    monkeypatch.setattr(lesson_file, "LESSON_DIR", tmp_path)
    names = lesson_file.available_lessons()
    assert "step" not in names and "hover-disturbance" in names
    assert len(names) == len(lesson_file._course_files()) - 1
    assert "varients" in lesson_file.broken_lessons()[broken.name]
    assert lesson_file.load_lesson_by_name("ilc").name == "ilc"


def test_every_documented_option_of_a_lesson_is_accepted():
    """Keys the lesson sheets tell students to set in a copy (uncommented) are allowed."""
    text = (LESSON_DIR_FILES["04"]).read_text().replace("# plant_pole = 2.1", "plant_pole = 4.0")
    assert parse_lesson(text, "copy.md").settings["plant_pole"] == 4.0


def test_the_front_matter_check_knows_every_experiment():
    from lab.lessons.experiments import EXPERIMENTS
    from lab.lessons.lesson_file import EXPERIMENT_KEYS

    assert set(EXPERIMENT_KEYS) == set(EXPERIMENTS)
