"""End-to-end tests of the browser lab in headless Chromium.

One lab server, one Chromium and one first tab per module (``conftest.py``); the tests run
in file order and share that tab's flight, each leaving it as a free hover flight. Every
check uses deadlines and polling, never rates: headless SwiftShader on 2 shared cores
applies only a few display updates per second (docs/viser-notes.md §11).
"""

from __future__ import annotations

import math
import re
import time

import numpy as np
import pytest
from PIL import Image
from playwright.sync_api import BrowserContext, expect

from lab.app.panels import PLOT_POINTS
from lab.app.server import LabApp
from lab.app.vehicle import with_mass
from tests.app.conftest import RENDERED_JS, Browser, open_lab, wait_until
from tests.app.pages import (
    SCREENSHOT_DIR,
    UPLOTS_JS,
    browser_pose,
    chart,
    choose,
    ensure_playing,
    scene_nodes,
    screenshot,
    slider_box,
    tab,
)
from tests.tolerance import roundoff

# numbers typed into the GUI or held constant: parsed to the nearest double on both sides, a
# slider step or an interpolation of equal values away at most a few roundings
TYPED = {"rel": roundoff(1.0, 4), "abs": 0}

pytestmark = [
    pytest.mark.browser,
    # a closing tab still gets the display thread's updates until viser reports it gone
    pytest.mark.filterwarnings("ignore:Queued a .* on a closed connection"),
]


# ---------------------------------------------------------------------------------- tests
def test_page_loads_and_scene_draws(browser: Browser, app: LabApp) -> None:
    page = browser.page
    for name in ("Fly", "Vehicle", "L1", "Lesson", "Plots", "Analysis"):
        expect(page.get_by_role("tab", name=name, exact=True)).to_be_visible()
    page.wait_for_function(RENDERED_JS, timeout=60_000)
    missing = set(app.node_names()) - scene_nodes(page)
    assert not missing, f"scene nodes missing in the browser: {sorted(missing)}"
    types = page.evaluate(
        "() => { const s = window.__viserSceneTree.getState();"
        " return Object.fromEntries(Object.entries(s).map(([k, v]) => [k, v.message?.type])); }"
    )
    assert types["/quad/body"] == "GlbMessage"
    assert types["/quad/inertia"] == "IcosphereMessage"
    assert types["/quad/thrust"] == "ArrowMessage"
    assert types["/trails/flown"] == "LineSegmentsMessage"
    # live: the pose streams and the rotors spin
    wait_until(lambda: browser_pose(page, "/quad") is not None, 30, "a /quad pose")
    first = browser_pose(page, "/quad")
    rotor = browser_pose(page, "/quad/rotor1")
    wait_until(lambda: browser_pose(page, "/quad") != first, 30, "the /quad pose to change")
    wait_until(lambda: browser_pose(page, "/quad/rotor1") != rotor, 30, "rotor 1 to spin")
    pose = browser_pose(page, "/quad")
    # a unit quaternion of a few sines and cosines, sent as float64: unit to round-off
    assert abs(np.linalg.norm(pose["wxyz"]) - 1.0) <= roundoff(1.0, 16)
    assert app.error is None


def test_each_tab_has_its_elements(browser: Browser) -> None:
    page = browser.page
    tab(page, "Fly")
    for name in ("Play", "Pause", "Reset", "Fly this reference"):
        expect(page.get_by_role("button", name=name, exact=True)).to_be_visible()
    for label in ("speed", "controller", "reference", "camera follows"):
        expect(page.get_by_label(label, exact=True)).to_be_visible()
    tab(page, "Vehicle")
    expect(page.locator("label").filter(has_text=re.compile(r"^mass \[kg\]$"))).to_be_visible()
    expect(slider_box(page, "I3 [1e-3 kg m^2]")).to_have_value("4.8")
    for name in ("Attach payload", "Detach"):
        expect(page.get_by_role("button", name=name, exact=True)).to_be_visible()
    expect(page.get_by_text("hover is feasible").first).to_be_visible()
    page.get_by_text("Response to commands (estimates)").click()  # a folder, closed at first
    expect(slider_box(page, "command delay [s]")).to_have_value("0.1")
    expect(slider_box(page, "tilt lag [s]")).to_have_value("0.05")
    page.get_by_text("Battery, rotors, motion capture").click()  # a folder, closed at first
    expect(slider_box(page, "motion-capture latency [s]")).to_have_value("0")
    tab(page, "L1")
    expect(slider_box(page, "omega_c [rad/s]")).to_have_value("1.8")
    expect(slider_box(page, "predictor pole m [1/s]")).to_have_value("2.1")
    expect(page.get_by_role("button", name="Thesis defaults")).to_be_visible()
    tab(page, "Lesson")
    expect(page.get_by_label("lesson", exact=True)).to_be_visible()
    expect(page.get_by_role("button", name="Run lesson")).to_be_visible()
    # the plots: seven charts on a fixed 10 s window relative to now (docs/viser-notes.md §7, §8)
    tab(page, "Plots")
    wait_until(lambda: len(page.evaluate(UPLOTS_JS)) >= 7, 60, "seven uPlot charts mounted")
    charts = page.evaluate(UPLOTS_JS)
    titles = {c["title"] for c in charts}
    for t in ("x: position", "y: position", "z: position", "sigma_hat", "u per axis", "rotor",
              "commands"):  # fmt: skip
        assert any(title.startswith(t) for title in titles), (t, titles)
    for c in charts:
        assert c["len"] == PLOT_POINTS
        assert c["xmin"] <= -9.0 and c["xmax"] >= -0.5
        assert all(v is not None and math.isfinite(v) for v in c["last"])
    assert chart(page, "z: position")["last"][2] == pytest.approx(1.0, **TYPED)  # z_des = 1 m
    # the analysis: Bode (plotly), the L1 numbers, the load map, observability
    tab(page, "Analysis")
    page.wait_for_selector(".js-plotly-plot .main-svg", timeout=60_000)
    SCREENSHOT_DIR.mkdir(parents=True, exist_ok=True)
    page.locator(".js-plotly-plot").first.screenshot(path=str(SCREENSHOT_DIR / "bode.png"))
    expect(page.get_by_text("L1-norm condition holds").first).to_be_visible()
    expect(page.get_by_text("gamma_1 / gamma_0").first).to_be_visible()
    expect(page.get_by_text("max hover mass vs CG offset").first).to_be_visible(timeout=30_000)
    page.get_by_role("button", name="Compute observability").click()
    expect(page.get_by_text(re.compile(r"rank \d+ of 22")).first).to_be_visible(timeout=60_000)
    screenshot(page, "analysis.png")


def test_mass_slider_changes_the_flight(browser: Browser) -> None:
    page, s = browser.page, browser.session
    ensure_playing(browser)
    tab(page, "Plots")
    wait_until(lambda: chart(page, "rotor") is not None, 30, "the rotor-force chart")
    assert chart(page, "rotor")["last"][1] < 1.2  # about m g / 4 = 1.05 N in hover
    tab(page, "Vehicle")
    slider_box(page, "mass [kg]").fill("0.6")
    wait_until(lambda: s.base.m == pytest.approx(0.6, **TYPED), 30, "the mass change to arrive")
    assert s.flight.truth_now().m == pytest.approx(0.6, **TYPED)
    expect(page.get_by_text(re.compile(r"m = 0\.600 kg, r_off"))).to_be_visible()
    # the rotors carry the heavier vehicle: about 0.6 x 9.81 / 4 = 1.47 N each
    tab(page, "Plots")
    wait_until(lambda: chart(page, "rotor")["last"][1] > 1.35, 30, "F1 to rise in the plot")
    with s.lock:
        s.set_base(with_mass(s.base, 0.429))


def test_payload_makes_sigma_hat_move(browser: Browser) -> None:
    page, s = browser.page, browser.session
    ensure_playing(browser)
    assert s.controller == "l1_velocity"
    tab(page, "Plots")
    wait_until(lambda: chart(page, "sigma_hat") is not None, 30, "the sigma_hat chart")
    # sigma_hat chatters (Gamma = 1000 against sensor noise, lab.control.l1): compare the
    # mean over the last 5 s of x and y (the clamp sits off-centre, aft and right)
    before = max(abs(v) for v in chart(page, "sigma_hat")["mean"][:2])
    tab(page, "Vehicle")
    expect(page.get_by_label("payload", exact=True)).to_have_value("clamp")
    page.get_by_role("button", name="Attach payload").click()
    wait_until(lambda: "clamp" in s.flight.payloads, 30, "the clamp to be attached")
    assert s.flight.truth_now().m == pytest.approx(0.429 + 0.063)
    wait_until(
        lambda: "/quad/payload/clamp" in scene_nodes(page), 30, "the clamp drawn on the vehicle"
    )
    # the L1 blocks estimate the disturbance: sigma_hat moves, in the server and the plot
    wait_until(
        lambda: np.max(np.abs(s.flight.controller.kernel.l1_state.sigma_hat)) > 0.1,
        30,
        "sigma_hat in the flight",
    )
    tab(page, "Plots")
    wait_until(
        lambda: max(abs(v) for v in chart(page, "sigma_hat")["mean"][:2]) > max(0.08, 2 * before),
        30,
        f"sigma_hat x or y to move in the plot (from {before:.3g})",
    )
    tab(page, "Vehicle")
    page.get_by_role("button", name="Detach").click()
    wait_until(lambda: s.flight.payloads == (), 30, "the clamp to be dropped")
    wait_until(lambda: "/quad/payload/clamp" not in scene_nodes(page), 30, "the clamp removed")


def test_impossible_values_notify_and_the_flight_continues(browser: Browser) -> None:
    page, s = browser.page, browser.session
    ensure_playing(browser)
    J_before = s.base.J.copy()
    tab(page, "Vehicle")
    slider_box(page, "I3 [1e-3 kg m^2]").fill("10")
    slider_box(page, "I3 [1e-3 kg m^2]").press("Enter")  # committed: refused, with the reason
    expect(page.get_by_text("triangle inequality").first).to_be_visible(timeout=30_000)
    expect(page.get_by_text("Nothing changed").first).to_be_visible()
    expect(slider_box(page, "I3 [1e-3 kg m^2]")).to_have_value("4.8")  # the box as it was
    assert np.array_equal(s.base.J, J_before)
    assert np.array_equal(s.flight.truth_now().J, J_before)
    t0 = s.flight.t
    wait_until(lambda: s.flight.t > t0 + 0.5, 30, "the flight to go on")
    assert s.flight.running
    # an impossible tuning: omega_c <= 0
    tab(page, "L1")
    slider_box(page, "omega_c [rad/s]").fill("-1")
    slider_box(page, "omega_c [rad/s]").press("Enter")
    expect(page.get_by_text("the filter cutoff must be > 0").first).to_be_visible(timeout=30_000)
    assert s.l1_configs["velocity"].axes[0].omega_c == pytest.approx(1.8, **TYPED)
    # a possible one is applied, and the analysis follows
    slider_box(page, "omega_c [rad/s]").fill("1.5")
    wait_until(
        lambda: s.l1_configs["velocity"].axes[0].omega_c == pytest.approx(1.5, **TYPED),
        30,
        "the new cutoff",
    )
    assert s.flight.scenario.l1.axes[1].omega_c == pytest.approx(1.5, **TYPED)  # x and y
    choose(page, "adaptation law", "piecewise")
    wait_until(
        lambda: s.flight.scenario.l1.axes[0].law == "piecewise", 30, "the piecewise law live"
    )
    tab(page, "Analysis")
    expect(page.get_by_text("omega_c = 1.5 rad/s").first).to_be_visible(timeout=30_000)
    tab(page, "L1")
    page.get_by_role("button", name="Thesis defaults").click()
    wait_until(
        lambda: s.l1_configs["velocity"].axes[0].omega_c == pytest.approx(1.8, **TYPED),
        30,
        "defaults",
    )
    assert s.flight.scenario.l1.axes[0].law == "projection"


def test_a_lesson_runs_to_its_table(browser: Browser) -> None:
    page, s = browser.page, browser.session
    ensure_playing(browser)
    tab(page, "Fly")
    choose(page, "speed", "x4")
    wait_until(lambda: s.speed == 4.0, 30, "speed x4")
    tab(page, "Lesson")
    choose(page, "lesson", "hover-disturbance")
    expect(page.get_by_text("A mass clamped on in hover").first).to_be_visible()
    expect(page.get_by_text("What you will learn").first).to_be_visible()  # the sheet
    # before a run the sheet's numbers wait for it
    expect(page.get_by_text("The baseline settles (after the run) m away").first).to_be_visible()
    page.get_by_label("quick run (short flights)").check()
    page.get_by_role("button", name="Run lesson").click()
    wait_until(lambda: s.lesson is not None, 30, "the lesson to start")
    assert set(s.ghosts) == {"baseline", "l1_position", "l1_attitude"}
    wait_until(
        lambda: {"/ghosts/baseline", "/ghosts/l1_attitude"} <= scene_nodes(page),
        30,
        "the ghosts drawn",
    )
    time.sleep(0.5)
    screenshot(page, "lesson-flying.png")
    wait_until(lambda: s.lesson is not None and s.lesson.done, 90, "the lesson to end")
    expect(page.get_by_text("mean position error over").first).to_be_visible(timeout=30_000)
    for name in ("baseline nonlinear", "velocity-based L1", "attitude-based L1"):
        expect(page.get_by_role("cell", name=name, exact=True)).to_be_visible()
    expect(page.get_by_role("cell", name="0.233", exact=True)).to_be_visible()  # the thesis's
    assert "thesis [m]" in s.lesson.results
    # ...and after it the sheet shows this run's numbers
    steady = (
        s.lesson.flights["baseline"].result().mean_position_error(5.0, 6.0)
    )  # 2-6 s: the last quarter
    expect(page.get_by_text(f"The baseline settles {steady:.2f} m away").first).to_be_visible()
    screenshot(page, "lesson-table.png")
    page.get_by_role("button", name="End lesson").click()
    wait_until(lambda: s.lesson is None and not s.ghosts, 30, "back to the free flight")
    wait_until(lambda: "/ghosts/baseline" not in scene_nodes(page), 30, "the ghosts removed")
    tab(page, "Fly")
    choose(page, "speed", "x1")
    wait_until(lambda: s.speed == 1.0, 30, "speed x1")


# the quick ILC lesson and its replay (about 50 s); tests/app/test_transitions.py replays headless
# in every run
@pytest.mark.slow
def test_ilc_iterations_replay_one_after_another(browser: Browser) -> None:
    """The ILC lesson runs headless with a progress bar fed by its batches; then its
    iterations play as flights, PD-ILC and L1-ILC side by side, while the error per
    iteration is plotted up to the one playing."""
    page, s, lessons = browser.page, browser.session, browser.view.lessons
    ensure_playing(browser)
    tab(page, "Lesson")
    choose(page, "lesson", "ilc")
    page.get_by_label("quick run (short flights)").check()
    page.get_by_role("button", name="Run lesson").click()
    replay = page.get_by_role("button", name="Replay its flights")
    expect(replay).to_be_visible(timeout=180_000)
    expect(page.get_by_text("Replay: ILC iterations").first).to_be_visible()  # wraps, not cut
    assert lessons.last_progress == ("ilc: sets", 8, 8)  # 2 frameworks x 2 modes x 2 sets
    curve = "error, eq. 7.8 [m] per step"
    wait_until(lambda: (chart(page, curve) or {}).get("len") == 6, 30, "the whole learning curve")
    replay.click()
    wait_until(lambda: s.replay is not None, 30, "the replay to start")
    wait_until(
        lambda: {"/ghosts/pd_ilc", "/ghosts/l1_ilc"} <= scene_nodes(page), 30, "both frameworks"
    )
    wait_until(lambda: chart(page, curve)["len"] == 1, 30, "the curve cut at iteration 1")
    time.sleep(0.5)
    screenshot(page, "ilc-replay.png")
    tab(page, "Fly")
    status = page.get_by_text(re.compile(r"iteration 1 of 6 \(nominal vehicle\)")).first
    expect(status).to_be_visible(timeout=30_000)  # a loaded machine: a tab shows late
    choose(page, "speed", "x4")
    wait_until(lambda: s.replay_index >= 1, 60, "the next iteration")
    wait_until(lambda: chart(page, curve)["len"] >= 2, 30, "the curve to grow with the replay")
    tab(page, "Lesson")
    page.get_by_role("button", name="Stop replay").click()
    wait_until(lambda: s.replay is None, 30, "the replay to stop")
    wait_until(lambda: "/ghosts/l1_ilc" not in scene_nodes(page), 30, "the ghosts removed")
    tab(page, "Fly")
    choose(page, "speed", "x1")
    wait_until(lambda: s.speed == 1.0, 30, "speed x1")


# the auto-tune lesson in the browser (about 30 s); its metrics are
# tests/lessons/test_auto_tune.py
@pytest.mark.slow
def test_auto_tune_runs_for_my_vehicle_and_shows_its_search_as_it_flies(
    browser: Browser, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The auto-tune lesson "with my vehicle" (the clamp attached): its progress bar goes
    through the grid, SafeOpt's flights and the landscape; while SafeOpt flies, the Lesson
    figures show its flights and safe set over the grid's contour, one update per flight;
    then the run's own figures replace that one."""
    from lab.lessons.experiments.auto_tune.run import LIVE_FIGURE

    page, s, lessons = browser.page, browser.session, browser.view.lessons
    ensure_playing(browser)
    tab(page, "Vehicle")
    expect(page.get_by_label("payload", exact=True)).to_have_value("clamp")
    page.get_by_role("button", name="Attach payload").click()
    wait_until(lambda: "clamp" in s.flight.payloads, 30, "the clamp to be attached")
    heard: list[tuple[str, int, int]] = []
    shown: list[str] = []
    # listen to what the tab is told (as well as showing it)
    progress, live = lessons._progress, lessons._live_figure
    monkeypatch.setattr(
        lessons, "_progress", lambda lesson, *a: (heard.append(a), progress(lesson, *a))
    )
    monkeypatch.setattr(
        lessons, "_live_figure", lambda name, fig: (shown.append(name), live(name, fig))
    )
    tab(page, "Lesson")
    choose(page, "lesson", "auto-tune")
    page.get_by_label("quick run (short flights)").check()
    page.get_by_label("with my vehicle").check()
    page.get_by_role("button", name="Run lesson").click()
    expect(page.get_by_text(LIVE_FIGURE).first).to_be_visible(timeout=180_000)
    wait_until(lambda: not lessons._busy, 240, "the lesson to end")
    expect(page.get_by_role("cell", name="flights flown", exact=True)).to_be_visible()
    assert shown == [LIVE_FIGURE] * 10  # the seed and nine more: quick_flights
    steps = [h for h in heard if h[0] == "auto-tune: SafeOpt flights"]
    assert steps == [("auto-tune: SafeOpt flights", k, 10) for k in range(11)]
    assert heard[-1] == ("auto-tune: landscape", 50, 50)
    assert [img.label for img in lessons._images] == ["safe_set", "flights"]
    expect(page.get_by_text(LIVE_FIGURE)).to_have_count(0)
    screenshot(page, "auto-tune-my-vehicle.png")
    page.get_by_label("with my vehicle").uncheck()
    page.get_by_label("quick run (short flights)").uncheck()
    tab(page, "Vehicle")
    page.get_by_role("button", name="Detach").click()
    wait_until(lambda: s.flight.payloads == (), 30, "the clamp to be dropped")


# two pages drawing at once (about 40 s); tests/app/test_many_clients.py and the headless sessions
# cover the separation
@pytest.mark.slow
def test_two_browsers_fly_independently(
    browser: Browser, app: LabApp, context: BrowserContext
) -> None:
    one = browser
    ensure_playing(one)
    two = open_lab(context, app)
    try:
        assert len(app.views) == 2
        s1, s2 = one.session, two.session
        assert s1 is not s2
        # a different controller in the second browser only
        tab(two.page, "Fly")
        choose(two.page, "controller", "baseline")
        wait_until(lambda: s2.controller == "baseline", 30, "browser 2's controller")
        assert s1.controller == "l1_velocity"
        # pausing the first browser leaves the second flying
        tab(one.page, "Fly")
        one.page.get_by_role("button", name="Pause").click()
        wait_until(lambda: not s1.playing, 30, "browser 1 paused")
        t1, t2 = s1.flight.t, s2.flight.t
        wait_until(lambda: s2.flight.t > t2 + 0.5, 30, "browser 2 to keep flying")
        assert s1.flight.t == t1
        screenshot(two.page, "second-browser.png")
        # presenter mode: the second browser follows the first one's flight, then its own
        tab(one.page, "Fly")
        one.page.get_by_text("Classroom", exact=True).click()
        one.page.get_by_role("button", name="Present my flight to everyone").click()
        wait_until(lambda: two.view.session is s1, 30, "browser 2 to follow the presenter")
        tab(two.page, "Fly")
        two.page.get_by_text("Classroom", exact=True).click()
        expect(two.page.get_by_text("Following").first).to_be_visible(timeout=30_000)
        tab(one.page, "Fly")
        one.page.get_by_role("button", name="Stop presenting").click()
        wait_until(lambda: two.view.session is s2, 30, "browser 2 back to its own flight")
        one.page.get_by_role("button", name="Play").click()
        wait_until(lambda: s1.playing, 30, "browser 1 playing again")
    finally:
        two.page.close()
    # a closed tab takes its view and its flight with it
    wait_until(lambda: len(app.views) == 1, 30, "the closed tab's view to go")
    assert two.client_id not in app.sessions


def test_screenshot(browser: Browser, app: LabApp) -> None:
    page, s = browser.page, browser.session
    ensure_playing(browser)
    tab(page, "Vehicle")
    page.get_by_role("button", name="Attach payload").click()
    wait_until(lambda: "clamp" in s.flight.payloads, 30, "the clamp")
    tab(page, "Fly")
    choose(page, "reference", "step")
    page.get_by_role("button", name="Fly this reference").click()
    wait_until(lambda: s.reference_kind == "step", 30, "the step reference")
    t0 = s.flight.t
    wait_until(lambda: s.flight.t > t0 + 4.0, 60, "the step to be flown")
    tab(page, "Plots")
    time.sleep(1.0)
    path = screenshot(page, "lab.png")
    with Image.open(path) as img:
        scene = img.convert("RGB").crop((400, 100, 920, 700))
        colors = scene.getcolors(maxcolors=1 << 20)
    assert colors is not None and len(colors) > 50, "the 3D view looks blank"
    assert app.error is None


def test_the_estimator_shows_its_bands_and_draws_its_cg(browser: Browser) -> None:
    """The Vehicle tab's estimator: switched on from the browser, its table of estimates
    with +-2 sigma beside the truth, and the estimated CG in the 3D view."""
    page, s = browser.page, browser.session
    ensure_playing(browser)
    tab(page, "Vehicle")
    expect(page.get_by_text("Estimated mass properties (UKF)").first).to_be_visible()  # open
    page.get_by_label("estimate beside the flight", exact=True).click()
    wait_until(lambda: s.estimates.on, 30, "the estimator to start")
    expect(page.get_by_text(re.compile(r"estimated \(t = [\d.]+ s\)")).first).to_be_visible(
        timeout=30_000
    )
    expect(page.get_by_text("m [kg]: 0.4").first).to_be_visible(timeout=30_000)
    wait_until(
        lambda: "/quad/cg_estimate" in scene_nodes(page), 30, "the estimated CG in the scene"
    )
    page.get_by_label("estimate beside the flight", exact=True).click()
    wait_until(lambda: not s.estimates.on, 30, "the estimator to stop")
    expect(page.get_by_text("estimator off").first).to_be_visible(timeout=30_000)


#: every cone the browser has: its scale (radius, radius, length) and whether it is shown
CONES_JS = """names => { const s = window.__viserSceneTree.getState();
  return names.map(n => s[n] ? {scale: s[n].message.props.scale, shown: s[n].effectiveVisibility,
                                type: s[n].message.type} : null); }"""


@pytest.mark.slow  # a stack of three flies at a fraction of real time on 2 shared cores
def test_the_formation_preset_draws_every_vehicle_and_its_downwash(browser: Browser) -> None:
    """Fly tab, Formation: a stack of three drawn whole (each vehicle its own meshes), a cone
    below each one sized by its thrust, a controller per vehicle, the plotted one chosen;
    back to one vehicle, the other vehicles and the cones go."""
    page, s = browser.page, browser.session
    ensure_playing(browser)
    tab(page, "Fly")
    page.get_by_text("Formation", exact=True).click()  # a folder, closed at first
    choose(page, "formation", "stack of three")
    wait_until(lambda: s.formation is not None, 30, "the formation to fly")
    mates = ["/formation/top", "/formation/middle"]
    cones = ["/formation/top/downwash", "/formation/middle/downwash", "/quad/downwash"]
    wanted = {*mates, *(f"{m}/body" for m in mates), *(f"{m}/rotor1/blades" for m in mates)}
    wait_until(lambda: wanted | set(cones) <= scene_nodes(page), 60, "the vehicles and cones")
    types = page.evaluate(
        "() => { const s = window.__viserSceneTree.getState();"
        " return Object.fromEntries(Object.entries(s).map(([k, v]) => [k, v.message?.type])); }"
    )
    assert types["/formation/top/body"] == types["/quad/body"] == "GlbMessage"

    def cones_drawn() -> bool:  # each cone shown, as long and wide as its vehicle's jet
        drawn = page.evaluate(CONES_JS, cones)
        want = {v.name: v.cone for v in s.snapshot().formation}
        sizes = [want["top"], want["middle"], want["bottom"]]
        return all(
            d is not None and d["shown"] and d["type"] == "MeshMessage"
            and d["scale"][2] == pytest.approx(length, rel=0.05)
            and d["scale"][0] == pytest.approx(radius, rel=0.05)
            for d, (length, radius) in zip(drawn, sizes, strict=True)
        )  # fmt: skip

    wait_until(cones_drawn, 60, "every cone sized by its vehicle's thrust")
    top = s.formation.fleet.flights[0]
    wait_until(
        lambda: np.allclose(browser_pose(page, "/formation/top")["position"], top.x[:3], atol=0.1),
        30, "the top vehicle where it flies",
    )  # fmt: skip
    choose(page, "top controller", "l1_position")
    wait_until(lambda: top.scenario.controller == "l1_position", 30, "the top's controller")
    choose(page, "plots for", "top")
    wait_until(lambda: s.settings.plotted == 0, 30, "the top vehicle plotted")
    wait_until(
        lambda: (c := chart(page, "z: position")) is not None and abs(c["last"][1] - 2.6) < 0.2,
        60, "the z chart to show the top vehicle",
    )  # fmt: skip
    choose(page, "formation", "single vehicle")
    wait_until(lambda: s.formation is None, 30, "one vehicle again")
    wait_until(lambda: not (wanted | set(cones)) & scene_nodes(page), 60, "the others to go")
    s.set_reference("hover", (0.0, 0.0, 1.0), (1.0, 0.0, 0.0))  # the free hover at 1 m again
