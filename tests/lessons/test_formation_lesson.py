"""The formation lesson (lessons/23-formation.md): a quick run's files and metrics, and what
they must say of the flights (the downwash adds error; the L1 estimate follows the push)."""

from __future__ import annotations

import json

import pytest

from lab.lessons.lesson_file import load_lesson
from lab.lessons.runner import run_lesson
from lab.model.downwash import ACCURACY
from lab.model.errors import ParameterError
from lab.sim.scenario_file import SCENARIO_DIR

VARIANTS = {"baseline", "l1_position", "l1_velocity", "l1_attitude"}


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    res = run_lesson("formation", quick=True)
    out = tmp_path_factory.mktemp("formation")
    res.write(out)
    return json.loads((out / "result.json").read_text()), out


def test_a_quick_run_writes_its_files_and_the_required_metrics(quick):
    data, out = quick
    m = data["metrics"]
    assert data["quick"] is True and m["separations_m"] == [0.6]
    assert set(m["mean_error_m"]) == VARIANTS
    assert set(m["sigma_hat_peak"]) == VARIANTS - {"baseline"}
    assert all(len(v) == 1 for v in m["mean_error_m"].values())
    assert {p.name for p in out.iterdir()} >= {
        "error_vs_separation.png", "sigma_hat.png", "positions.png", "sheet.md", "result.json",
    }  # fmt: skip
    sheet = (out / "sheet.md").read_text()
    assert "{{" not in sheet and "(after the run)" not in sheet


def test_the_downwash_adds_error_and_the_l1_estimates_follow_it(quick):
    m = quick[0]["metrics"]
    assert m["downwash_peak_N"][0] > 0.3  # the upper vehicle passed over
    for v in VARIANTS:
        assert m["completed"][v] == [1]
        assert m["mean_error_m"][v][0] > 5 * m["mean_error_alone_m"][v], v
    for v, r in m["sigma_hat_correlation"].items():
        assert abs(r[0]) > 0.3, v  # the estimate moves with the push, whichever its sign
    # the stack's bottom vehicle sits in the middle one's jet all along
    for v, (middle, bottom) in m["stack"]["mean_error_m"].items():
        assert bottom > middle, v


def test_a_separation_that_puts_the_lower_vehicle_in_the_ground_is_refused(tmp_path):
    src = load_lesson("formation").path.read_text()
    path = tmp_path / "f.md"
    path.write_text(src.replace("separations = [0.4,", "separations = [2.5,", 1))
    with pytest.raises(ParameterError, match=r"separations\[0\].*ground"):
        load_lesson(str(path))


def test_two_crazyflies_feel_neural_swarm2s_push_and_it_adds_error(quick):
    """The Crazyflie pair (issue 26, with [4/6]'s Crazyflie): directly under the upper one's
    path, the flight's peak downwash is Neural-Swarm2's published force within the model's
    stated accuracy at each separation, falls with the separation, and adds error."""
    data, out = quick
    cf = data["metrics"]["crazyflie"]
    assert cf["separations_m"] == [0.3, 0.5, 1.0]
    assert cf["published_g"] == [8.0, 5.9, 2.2]
    for peak, published in zip(cf["downwash_peak_g"], cf["published_g"], strict=True):
        assert abs(peak - published) <= ACCURACY * published, (peak, published)
    assert cf["downwash_peak_g"] == sorted(cf["downwash_peak_g"], reverse=True)
    for v in VARIANTS:
        assert cf["completed"][v] == [1, 1, 1], v
        assert cf["mean_error_m"][v][0] > cf["mean_error_alone_m"][v], v
    assert set(cf["sigma_hat_peak"]) == VARIANTS - {"baseline"}
    assert "crazyflie.png" in {p.name for p in out.iterdir()}
    assert any(n.startswith("Two Crazyflies: ") for n in data["notes"])


@pytest.mark.parametrize(
    ("old", "new", "match"),
    [
        ("crazyflie_separations = [0.3,", "crazyflie_separations = [1.5,",
         r"crazyflie_separations\[0\].*ground"),
        ('crazyflie = "crazyflie-formation"', 'crazyflie = "no-such-scenario"', r"crazyflie\b"),
    ],
)  # fmt: skip
def test_a_crazyflie_pair_it_cannot_fly_is_refused(tmp_path, old, new, match):
    src = load_lesson("formation").path.read_text()
    assert old in src
    path = tmp_path / "f.md"
    path.write_text(src.replace(old, new, 1))
    with pytest.raises(ParameterError, match=match):
        load_lesson(str(path))


def test_a_crazyflie_pair_too_long_to_fly_is_refused_at_its_separations(tmp_path):
    """The run's budget counts the Crazyflie pair's flights, at its own scenario's length."""
    shipped = (SCENARIO_DIR / "crazyflie-formation.toml").read_text()
    long = shipped.replace("duration = 8.0", "duration = 3600.0", 1)
    assert long != shipped
    (tmp_path / "long.toml").write_text(long)
    src = load_lesson("formation").path.read_text()
    src = src.replace('crazyflie = "crazyflie-formation"', 'crazyflie = "long.toml"', 1)
    src = src.replace("crazyflie_separations = [0.3, 0.5, 1.0]",
                      "crazyflie_separations = [0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 1.0]", 1)  # fmt: skip
    path = tmp_path / "f.md"
    path.write_text(src)
    with pytest.raises(ParameterError, match=r"crazyflie_separations.*hours of flight"):
        load_lesson(str(path))
