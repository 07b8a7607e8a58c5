"""The figures: written as PNG files with the usual permissions, axes labelled with units,
legends outside the data, V of eq. (5) drawn only where it applies."""

from __future__ import annotations

import os
import stat

import numpy as np
import pytest

import sfc_pin
from sfc_pin.fuzzy.lyapunov import LyapunovFunction
from sfc_pin.model.friction import Friction
from sfc_pin.model.trajectory import paper_trajectory
from sfc_pin.simulation.native_plant import PinocchioPlant
from sfc_pin.simulation.simulator import SimulationSettings, simulate

from .conftest import require

require("matplotlib")

from sfc_pin.viz import plots  # noqa: E402
from sfc_pin.viz.bank_plot import plot_bank  # noqa: E402

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def runs(arm):
    """A 3 s SFC run with friction and a computed-torque run, for the figures."""
    bank = sfc_pin.SectorialFuzzyBank.paper()
    plant = PinocchioPlant(arm, Friction.of(arm))
    s = SimulationSettings(duration=3.0)
    sfc = simulate(plant, sfc_pin.SFCTrackingController(arm, bank), paper_trajectory(), s,
                   label="sfc")
    ctc = simulate(plant, sfc_pin.ComputedTorqueController(arm, 30.0, 11.0),
                   paper_trajectory(), s, label="ctc")
    return {"sfc": sfc, "ctc": ctc}


def _written(path):
    assert path.read_bytes()[:8] == PNG
    mode = stat.S_IMODE(path.stat().st_mode)
    umask = os.umask(0)
    os.umask(umask)
    assert mode == 0o666 & ~umask  # not mkstemp's 0600


def _legend_outside(ax):
    """The legend's box lies outside the axes' box (so it covers no data)."""
    legend = ax.get_legend()
    assert legend is not None
    fig = ax.figure
    fig.canvas.draw()
    box = legend.get_window_extent()
    axes_box = ax.get_window_extent()
    assert box.x0 >= axes_box.x1 - 1 or box.y0 >= axes_box.y1 - 1


def test_error_figure_has_the_window_after_the_transient(tmp_path, runs):
    """Figs. 4 / 7: two panels, y labels in degrees, the second one only t >= 2 s, with
    a data range that shows the small late errors; legends outside the axes."""
    path = tmp_path / "e.png"
    fig = plots.plot_errors(runs["sfc"], path, transient=2.0)
    _written(path)
    full, late = fig.axes[:2]
    assert full.get_ylabel() == "error q_d - q [deg]"
    assert "t >= 2 s" in late.get_ylabel() and "[deg]" in late.get_ylabel()
    assert full.get_xlabel() == late.get_xlabel() == "time [s]"
    t = late.lines[0].get_xdata()
    assert t.min() >= 2.0
    late_span = np.ptp(late.get_ylim())
    assert late_span < 0.2 * np.ptp(full.get_ylim())
    _legend_outside(full)
    _legend_outside(late)


def test_torque_figure_has_units_and_limit_lines_clear_of_the_legend(tmp_path, runs):
    """Figs. 5, 6, 8, 9: torque in N m, both limits drawn inside the y range, legend
    outside the axes."""
    path = tmp_path / "t.png"
    fig = plots.plot_torque(runs["ctc"], 1, path)
    _written(path)
    ax = fig.axes[0]
    assert ax.get_ylabel() == "torque [N m]" and ax.get_xlabel() == "time [s]"
    lo, hi = ax.get_ylim()
    assert lo < -15.0 and hi > 15.0
    _legend_outside(ax)


def test_phase_draws_v_only_when_asked(tmp_path, runs, arm):
    """Without a Lyapunov function no contour is drawn (the CTC run, or a run with
    friction); with one (the ideal SFC loop) the level sets are there."""
    plain = plots.plot_phase(runs["ctc"], tmp_path / "p.png", caption="no V here")
    assert all(len(ax.collections) == 0 for ax in plain.axes)
    assert plain.axes[0].get_xlabel() == "e [deg]"
    assert plain.axes[0].get_ylabel() == "e' [deg/s]"
    bank = sfc_pin.SectorialFuzzyBank.paper()
    ideal = simulate(PinocchioPlant(arm), sfc_pin.SFCTrackingController(arm, bank),
                     paper_trajectory(), SimulationSettings(duration=2.0, saturate=False))
    with_v = plots.plot_phase(ideal, tmp_path / "v.png", lyapunov=LyapunovFunction(bank))
    assert any(len(ax.collections) > 0 for ax in with_v.axes)
    _written(tmp_path / "v.png")


def test_lyapunov_figure_is_log_v_against_time(tmp_path, runs):
    """V(t) along the runs: log y axis labelled with eq. (5) and its unit, the caption
    written under the figure."""
    bank = sfc_pin.SectorialFuzzyBank.paper()
    fig = plots.plot_lyapunov([runs["sfc"]], LyapunovFunction(bank), tmp_path / "l.png",
                              caption="what the reader sees")
    ax = fig.axes[0]
    assert ax.get_yscale() == "log" and "eq. (5)" in ax.get_ylabel()
    assert "[rad^2/s^2]" in ax.get_ylabel()
    assert "what the reader sees" in fig.get_supxlabel()


def test_comparison_figure_one_bar_per_run(tmp_path, runs):
    """The comparison: per joint, RMS and max error bars (degrees, log) and saturation
    shares, one tick per run labelled with its controller."""
    fig = plots.plot_comparison(runs, tmp_path / "c.png", transient=2.0)
    _written(tmp_path / "c.png")
    top = fig.axes[0]
    assert top.get_yscale() == "log" and top.get_ylabel() == "error, t >= 2 s [deg]"
    bottom = fig.axes[2]
    assert [t.get_text() for t in bottom.get_xticklabels()] == ["sfc", "ctc"]
    assert "[%]" in bottom.get_ylabel()


def test_tracking_figure_shows_desired_and_actual_positions(tmp_path, runs):
    """track --plot: per joint desired and actual positions, the error and the torque with
    its unit."""
    fig = plots.plot_tracking(runs["sfc"], tmp_path / "k.png")
    _written(tmp_path / "k.png")
    pos, err, tau = fig.axes[:3]
    labels = [line.get_label() for line in pos.lines]
    assert labels == ["desired", "actual"]
    assert np.allclose(pos.lines[0].get_ydata(), np.rad2deg(runs["sfc"].q_d[:, 0]))
    assert "position [deg]" in pos.get_ylabel() and err.get_ylabel() == "error [deg]"
    assert tau.get_ylabel() == "torque [N m]"


def test_bank_plot_marks_breakpoints_and_failures(tmp_path):
    """check --plot: a heat map per joint, ticks at the breakpoints (degrees), and the
    P3a failure regions the check reports drawn as patches."""
    fig = plot_bank(sfc_pin.SectorialFuzzyBank.paper(), tmp_path / "b.png")
    _written(tmp_path / "b.png")
    shoulder = fig.axes[0]
    ticks = sorted(float(t) for t in shoulder.get_xticks())
    assert ticks == pytest.approx([-180.0, -7.0, 0.0, 7.0, 180.0])
    assert "P3a fails" in [t.get_text() for t in shoulder.get_legend().get_texts()]
    assert len(shoulder.patches) == 2  # the two P3a regions of the shoulder
    assert "[deg]" in shoulder.get_xlabel() and "[deg/s]" in shoulder.get_ylabel()
    assert "fails: P3a" in shoulder.get_title()
