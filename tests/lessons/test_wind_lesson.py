"""The wind lesson: a quick run's files and metrics, and on the full run the claims its
sheet and notes make about the flights (each one a number the run produced)."""

from __future__ import annotations

import json

import pytest

from lab.lessons.runner import run_lesson

CONTROLLERS = {"baseline", "l1_position", "l1_velocity", "l1_attitude"}


def test_quick_run_writes_its_files_and_the_required_metrics(tmp_path):
    res = run_lesson("wind", quick=True)
    files = res.write(tmp_path)
    data = json.loads((tmp_path / "result.json").read_text())
    assert data["quick"] is True and data["metrics"]["n_seeds"] == 1
    err = data["metrics"]["mean_error_m"]
    assert {"light", "moderate"} <= set(err)
    for level in ("light", "moderate"):
        assert set(err[level]) == CONTROLLERS
        assert all(v > 0 for v in err[level].values())
    assert {f.name for f in files} >= {"errors.png", "wind.png", "result.json", "sheet.md"}
    assert "(after the run)" not in (tmp_path / "sheet.md").read_text()


@pytest.fixture(scope="module")
def wind():
    return run_lesson("wind")


def test_in_a_steady_wind_the_position_and_velocity_l1_hold_the_hover(wind):
    """A constant push: the baseline's PD loop leaves an offset, the L1 loops cancel it."""
    hover = wind.metrics["mean_error_m_by_path"]["hover"]["none"]
    for k in ("l1_position", "l1_velocity"):
        assert hover[k] < 0.2 * hover["baseline"], hover
    # the estimate points where the wind blows (the hover and the path pooled)
    wind_dir = wind.metrics["wind"]["direction_deg"]
    for k in ("l1_position", "l1_velocity"):
        assert abs(wind.metrics["sigma_hat_direction_deg"]["none"][k] - wind_dir) < 5.0


def test_the_attitude_l1_does_not_see_the_wind(wind):
    """The notes' explanation: the drag acts at the CG, the attitude loop is undisturbed."""
    m = wind.metrics
    sigma = m["sigma_hat_mean"]["none"]["l1_attitude"]
    assert abs(sigma["phi"]) < 1e-3 and abs(sigma["theta"]) < 1e-3  # rad
    assert abs(m["ratio_to_baseline"]["none"]["l1_attitude"] - 1.0) < 0.1


def test_at_the_tilt_limit_every_l1_estimate_winds_up(wind):
    """The notes' explanation of what the tilt limit costs the L1 variants."""
    m = wind.metrics
    for k in ("l1_position", "l1_velocity", "l1_attitude"):
        assert m["sigma_hat_at_limit"]["light"][k] > 5 * m["sigma_hat_free"]["light"][k]
        assert m["tilt_saturated"]["light"][k] > m["tilt_saturated"]["light"]["baseline"]
    assert m["difference_to_baseline_m"]["light"]["l1_attitude"] > 0.0


def test_on_the_path_the_wind_costs_the_baseline_more(wind):
    """The sheet: the L1 variants track the path worse in calm air, the wind adds more to
    the baseline's error."""
    m = wind.metrics
    calm, light = m["calm_error_m_by_path"]["path"], m["mean_error_m_by_path"]["path"]["light"]
    for k in ("l1_position", "l1_velocity"):
        assert calm[k] > calm["baseline"]
    assert light["baseline"] - calm["baseline"] > 2 * (light["l1_velocity"] - calm["l1_velocity"])


def test_light_turbulence_the_position_and_velocity_l1_beat_the_baseline(wind):
    m = wind.metrics
    assert set(m["below_baseline"]["light"]) == {"l1_position", "l1_velocity"}
    for k in ("l1_position", "l1_velocity"):
        # paired over the seeds, and larger than the seeds' luck
        assert m["difference_to_baseline_m"]["light"][k] < -2 * m["difference_se_m"]["light"][k]


def test_moderate_turbulence_exceeds_the_vehicle(wind):
    """The notes' claims: the wind is often above the hold limit, every controller is at
    its tilt limit much of the time, the errors are metres and vary with the seed by about
    their mean."""
    m = wind.metrics
    assert m["wind"]["over_limit"]["moderate"] > 0.2 > m["wind"]["over_limit"]["light"]
    assert min(m["tilt_saturated"]["moderate"].values()) > 0.3
    assert min(m["mean_error_m"]["moderate"].values()) > 1.0
    for k, err in m["mean_error_m"]["moderate"].items():
        assert 0.5 * err < m["seed_spread_m"]["moderate"][k] < 2.0 * err
    assert not all(m["expectation_holds"].values())
    assert any("Where the lab disagrees" in n for n in wind.notes)
    # every level's verdict is in the notes, with standard errors where there are seeds
    assert sum("8.2 expect" in n for n in wind.notes) == 3
    assert any(n.startswith("light") and "standard errors" in n for n in wind.notes)


def test_the_table_stands_beside_the_expectation(wind):
    main = wind.tables[0]
    assert "8.2 expects" in main.columns
    rows = {r[0]: r for r in main.rows}
    assert rows["position-based L1"][main.columns.index("8.2 expects")] == "below the baseline"
