"""The Analysis tab: closed-loop L1 analysis, the load-limit map, observability.

- Velocity-architecture analysis of thesis 6.3 for the session's tuning
  (:func:`lab.analysis.l1_closed_loop.analyze_velocity_l1`, a few ms): Bode plots of C, M,
  H, G and HCF (plotly), ||G||_L1, the L1-norm condition with its verdict and margin, rho_r
  and gamma_1 / gamma_0. The plant A(s) is identified once at start-up
  (:func:`lab.analysis.plant_id.default_plant_model`).
- The load-limit map of Fig. 4.2 (maximum hover mass over the horizontal CG offset) with the
  current true vehicle marked (:mod:`lab.analysis.load_limits`).
- The observability rank of the augmented system of Ch. 5 for the chosen sensors, at the
  current state and truth (:func:`lab.analysis.observability.observability_report`; the
  first call compiles the model for a few seconds, so it runs in a worker thread).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from concurrent.futures import Executor

import numpy as np
import plotly.graph_objects as go
import viser

from lab.analysis.l1_closed_loop import VelocityL1Analysis, VelocityL1Params, analyze_velocity_l1
from lab.analysis.load_limits import LoadLimitMap, hover_feasibility
from lab.analysis.observability import observability_report
from lab.control.architectures import L1Config
from lab.model.airframe import Airframe
from lab.model.errors import ParameterError
from lab.model.mass_properties import MassProperties

BODE_COLORS = {"C": "#1f77b4", "M": "#ff7f0e", "H": "#2ca02c", "G": "#d62728", "HCF": "#9467bd"}
ANALYSIS_AXES = {"x / y": 0, "z": 2}
SENSORS = ("position", "attitude", "velocity", "rates")
_PLOTLY_CONFIG = {"displayModeBar": False}


def _fmt(x: float) -> str:
    return "inf" if not math.isfinite(x) else f"{x:.4g}"


def bode_figure(analysis: VelocityL1Analysis) -> go.Figure:
    """Magnitude [dB] and phase [deg] of C, M, H, G, HCF against omega [rad/s] (log axis)."""
    traces = []
    for name, fr in analysis.bode.items():
        color = BODE_COLORS[name]
        w = np.round(fr.omega, 5)
        mag = np.round(np.clip(fr.magnitude_db, -120.0, 60.0), 3)
        traces.append(
            go.Scatter(x=w, y=mag, name=name, line={"color": color, "width": 2}, legendgroup=name)
        )
        traces.append(
            go.Scatter(
                x=w,
                y=np.round(fr.phase_deg, 2),
                name=name,
                line={"color": color, "width": 1.5},
                legendgroup=name,
                showlegend=False,
                xaxis="x2",
                yaxis="y2",
            )
        )
    layout = {
        "margin": {"l": 50, "r": 10, "t": 30, "b": 40},
        "height": 380,
        "legend": {"orientation": "h", "y": 1.0, "x": 0.0, "yanchor": "bottom"},
        "xaxis": {"type": "log", "domain": [0, 1], "anchor": "y", "showticklabels": False},
        "yaxis": {"title": {"text": "|.| [dB]"}, "domain": [0.55, 1.0], "range": [-60, 10]},
        "xaxis2": {
            "type": "log",
            "domain": [0, 1],
            "anchor": "y2",
            "matches": "x",
            "title": {"text": "omega [rad/s]"},
        },
        "yaxis2": {"title": {"text": "phase [deg]"}, "domain": [0.0, 0.45]},
    }
    return go.Figure(data=traces, layout=layout)


def analysis_markdown(a: VelocityL1Analysis, controller: str) -> str:
    """The L1 numbers of thesis 6.3 for a student."""
    ok = "holds" if a.condition_holds else "fails"
    p = a.params
    lines = [
        f"Bode plots below for omega_c = {p.omega_c:g} rad/s, m = {p.m:g} 1/s, K = {p.K:g} 1/s, "
        f"filter order {p.filter_order}.",
        "",
        f"**L1-norm condition {ok}** (eq. 6.30): ||G||_L1 L = {_fmt(a.condition_value)}, "
        f"margin {_fmt(a.margin)}",
        "",
        f"- ||G||_L1 = {_fmt(a.G_l1)} (G = H (1 - C) F, eq. 6.31)",
        f"- rho_r = {_fmt(a.rho_r)} m (eq. 6.36, ||r_2|| = {a.params.r2_inf:g} m)",
        f"- gamma_1 / gamma_0 = {_fmt(a.gamma_ratio)} (eq. 6.47)",
        f"- H {a.H.stability}; F {a.F.stability}",
        "",
        a.verdict,
    ]
    if controller != "l1_velocity":
        lines += ["", f"_(thesis 6.3 analyses the velocity architecture; you fly {controller})_"]
    return "\n".join(lines)


def load_map_figure(load_map: LoadLimitMap, truth: MassProperties, airframe: Airframe) -> go.Figure:
    """Contour of the maximum hover mass [kg] over (r_x, r_y) [m], the vehicle marked."""
    z = np.round(load_map.max_mass, 3)
    contour = go.Contour(
        x=np.round(load_map.rx, 4),
        y=np.round(load_map.ry, 4),
        z=np.where(np.isfinite(z), z, None),
        colorscale="Viridis",
        contours={"showlabels": True, "labelfont": {"size": 9, "color": "white"}},
        colorbar={"title": {"text": "max kg"}, "thickness": 12},
        hovertemplate="r_x %{x} m<br>r_y %{y} m<br>max %{z} kg<extra></extra>",
    )
    feas = hover_feasibility(truth, airframe.rotor)
    color = "#2a9d3a" if feas.feasible else "#d62828"
    marker = go.Scatter(
        x=[float(truth.r_off[0])],
        y=[float(truth.r_off[1])],
        mode="markers+text",
        marker={"size": 11, "color": color, "line": {"color": "white", "width": 2}},
        text=[f"{truth.m:.3f} kg"],
        textposition="top center",
        textfont={"color": "white"},
        name="vehicle",
        showlegend=False,
    )
    layout = {
        "title": {"text": "max hover mass vs CG offset (Fig. 4.2)"},
        "margin": {"l": 50, "r": 10, "t": 40, "b": 40},
        "height": 340,
        "xaxis": {"title": {"text": "r_x forward [m]"}},
        "yaxis": {"title": {"text": "r_y left [m]"}, "scaleanchor": "x"},
    }
    return go.Figure(data=[contour, marker], layout=layout)


class AnalysisPanel:
    """The Analysis tab of one browser.

    Args:
        gui: the browser's GUI API (inside the tab).
        airframe: the flown airframe.
        plants: A(s) by axis index (0: x/y, 2: z) as ``(num, den)`` or a transfer function.
        load_map: the airframe's load-limit map.
        jobs: where slow work (observability) runs.
        state: returns (x (12), truth) of the flight now, for the observability point.
    """

    def __init__(
        self,
        gui: viser.GuiApi,
        airframe: Airframe,
        plants: dict[int, object],
        load_map: LoadLimitMap,
        jobs: Executor,
        state: Callable[[], tuple[np.ndarray, MassProperties]],
    ) -> None:
        self.airframe = airframe
        self.plants = plants
        self.load_map = load_map
        self.jobs = jobs
        self.state = state
        self._last: tuple[object, ...] | None = None
        with gui.add_folder("L1 closed loop (velocity architecture, thesis 6.3)"):
            self.axis = gui.add_dropdown("analysis axis", tuple(ANALYSIS_AXES))
            self.L = gui.add_number("Lipschitz bound L [1/s]", 0.1, min=0.0, step=0.01)
            self.L0 = gui.add_number("offset bound L0 [m/s]", 0.0, min=0.0, step=0.01)
            self.numbers = gui.add_markdown("")
            self.bode = gui.add_plotly(go.Figure(), config=_PLOTLY_CONFIG, aspect=1.05)
        with gui.add_folder("Load limits (thesis 4.3.2)"):
            self.load = gui.add_plotly(go.Figure(), config=_PLOTLY_CONFIG, aspect=1.15)
            self.load_text = gui.add_markdown("")
        with gui.add_folder("Observability of the mass properties (thesis Ch. 5)"):
            self.sensors = {s: gui.add_checkbox(f"measure {s}", True) for s in SENSORS}
            self.use_inputs = gui.add_checkbox("use the rotor inputs f1..f4", True)
            self.observe = gui.add_button("Compute observability", icon=viser.Icon.CALCULATOR)
            self.obs_text = gui.add_markdown("Choose the sensors, then compute.")
        self._config: L1Config = L1Config("velocity")
        self._controller = "l1_velocity"
        self.axis.on_update(lambda _: self.recompute())
        self.L.on_update(lambda _: self.recompute())
        self.L0.on_update(lambda _: self.recompute())
        self.observe.on_click(lambda _: self.jobs.submit(self._observability))

    # ------------------------------------------------------------------ L1
    def set_tuning(self, config: L1Config, controller: str) -> None:
        """Recompute for the velocity tuning ``config`` (the vehicle flies ``controller``)."""
        self._config, self._controller = config, controller
        self.recompute()

    def recompute(self) -> None:
        """Analysis, numbers and Bode plot for the current tuning and axis."""
        a = ANALYSIS_AXES[self.axis.value]
        ax = self._config.axes[a]  # type: ignore[index]
        key = (ax, self._config.K[a], a, self.L.value, self.L0.value, self._controller)
        if key == self._last:
            return
        self._last = key
        try:
            params = VelocityL1Params(
                A=self.plants[a],
                m=ax.m,
                omega_c=ax.omega_c,
                K=self._config.K[a],
                L=float(self.L.value),
                L0=float(self.L0.value),
                filter_order=ax.filter_order,
            )
            result = analyze_velocity_l1(params)
        except (ValueError, ParameterError) as exc:
            self.numbers.content = f"**cannot analyse this tuning**: {exc}"
            return
        self.numbers.content = analysis_markdown(result, self._controller)
        self.bode.figure = bode_figure(result)

    # ------------------------------------------------------------------ load map
    def set_truth(self, truth: MassProperties) -> None:
        """Mark the true vehicle now on the load-limit map."""
        self.load.figure = load_map_figure(self.load_map, truth, self.airframe)
        self.load_text.content = hover_feasibility(truth, self.airframe.rotor).message

    # ------------------------------------------------------------------ observability
    def _observability(self) -> None:
        outputs = [s for s, h in self.sensors.items() if h.value]
        if not outputs:
            self.obs_text.content = "Measure at least one group of states."
            return
        self.obs_text.content = "computing (the first time compiles the model, a few s)..."
        x, truth = self.state()
        rot = self.airframe.rotor
        try:
            r = observability_report(
                x[:12],
                truth,
                rot.arm_length,
                rot.gamma,
                outputs=outputs,
                inputs=(1, 2, 3, 4) if self.use_inputs.value else (),
            )
        except ParameterError as exc:
            self.obs_text.content = f"**cannot evaluate here**: {exc}"
            return
        verdict = "observable" if r.observable else "not observable"
        weak = ", ".join(r.unobservable_parameters) or "none"
        self.obs_text.content = (
            f"**rank {r.rank} of {r.n_states}: {verdict}** at the current state "
            f"(measuring {', '.join(outputs)}).\n\n"
            f"Mass properties in an unobservable direction: {weak}.\n\n{r.message}"
        )
