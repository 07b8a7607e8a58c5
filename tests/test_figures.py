"""The figures: written as PNG files with the usual permissions, axes labelled with units,
legends outside the data, V of eq. (5) drawn only where it applies (and in coordinates
where its level sets close), the comparison on linear axes over both windows, the campaign
figures per level with the runs that went wrong marked, and no figure left open."""

from __future__ import annotations

import math
import os
import stat

import numpy as np
import pytest

import sfc_pin
from sfc_pin.campaign import summary
from sfc_pin.campaign.row import IDEAL, CampaignRow
from sfc_pin.campaign.spec import parse_campaign
from sfc_pin.fuzzy.lyapunov import LyapunovFunction
from sfc_pin.model.friction import Friction
from sfc_pin.model.trajectory import paper_trajectory
from sfc_pin.simulation.native_plant import PinocchioPlant
from sfc_pin.simulation.simulator import SimulationSettings, simulate

from .conftest import require

require("matplotlib")

from matplotlib.contour import ContourSet  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from sfc_pin.viz import plots  # noqa: E402
from sfc_pin.viz.bank_plot import plot_bank  # noqa: E402

PNG = b"\x89PNG\r\n\x1a\n"
plt = plots.pyplot()
pytestmark = pytest.mark.slow  # matplotlib draws a second or more per figure


@pytest.fixture(autouse=True)
def no_figure_left_open():
    """Every test starts and ends without an open figure (the tests close the ones they
    keep open on purpose)."""
    plt.close("all")
    yield
    assert plt.get_fignums() == []


@pytest.fixture(scope="module")
def runs(arm):
    """A 3 s SFC run with friction and a computed-torque run, for the figures."""
    bank = sfc_pin.SectorialFuzzyBank.paper()
    plant = PinocchioPlant(arm, Friction.of(arm))
    s = SimulationSettings(duration=3.0)
    sfc = simulate(plant, sfc_pin.SFCTrackingController(arm, bank), paper_trajectory(), s,
                   label="sfc", q0=np.zeros(2))
    ctc = simulate(plant, sfc_pin.ComputedTorqueController(arm, 30.0, 11.0),
                   paper_trajectory(), s, label="ctc", q0=np.zeros(2))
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


def test_phase_draws_v_only_when_asked(tmp_path, runs, ideal):
    """Without a Lyapunov function no contour is drawn (the CTC run, or a run with
    friction); with one (the ideal SFC loop) the level sets are there."""
    plain = plots.plot_phase(runs["ctc"], tmp_path / "p.png", caption="no V here")
    assert all(len(ax.collections) == 0 for ax in plain.axes)
    assert plain.axes[0].get_xlabel() == "e [deg]"
    assert plain.axes[0].get_ylabel() == "e' [deg/s]"
    bank = sfc_pin.SectorialFuzzyBank.paper()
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


def _panels(fig):
    """The figure's main panels: axes with a title (not twins, colour bars, legends)."""
    return [ax for ax in fig.axes if ax.get_title()]


def test_comparison_figure_is_linear_with_both_windows(tmp_path, runs):
    """The comparison: one panel per joint on linear axes, one row per run labelled with
    its controller, RMS and largest error in degrees over t >= 2 s and over the settled
    window (the second half, t >= 1.5 s of the 3 s runs), both windows named in the
    legend; the dots sit at the runs' metrics; saturation shares on the right."""
    fig = plots.plot_comparison(runs, tmp_path / "c.png", transient=2.0)
    _written(tmp_path / "c.png")
    panels = _panels(fig)
    assert [ax.get_title() for ax in panels] == ["shoulder", "elbow"]
    for ax in panels:
        assert ax.get_xscale() == ax.get_yscale() == "linear"
        assert "[deg]" in ax.get_xlabel()
        assert [t.get_text() for t in ax.get_yticklabels()] == ["sfc", "ctc"]
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert legend == ["RMS, t >= 2 s", "max, t >= 2 s",
                      "RMS, t >= 1.5 s (settled: second half)",
                      "max, t >= 1.5 s (settled: second half)"]
    elbow = panels[1]
    dots = {line.get_label(): line for line in elbow.lines}
    for start, label in ((2.0, "RMS, t >= 2 s"),
                         (1.5, "RMS, t >= 1.5 s (settled: second half)")):
        expected = [np.rad2deg(runs[k].metrics(start).rms_error[1]) for k in ("sfc", "ctc")]
        assert np.allclose(dots[label].get_xdata(), expected)
    right = [ax for ax in fig.axes if ax not in panels]
    assert all("%" in t.get_text() for t in right[0].get_yticklabels())
    assert "torque limit" in right[0].get_ylabel()


def test_comparison_of_one_window_when_both_coincide(runs):
    """When the settled window starts where the first one does, it is drawn once."""
    fig = plots.plot_comparison(runs, None, transient=1.5)
    try:
        legend = [t.get_text() for t in fig.legends[0].get_texts()]
        assert legend == ["RMS, t >= 1.5 s (settled: second half)",
                          "max, t >= 1.5 s (settled: second half)"]
    finally:
        plt.close(fig)


@pytest.fixture(scope="module")
def ideal(arm):
    """The SFC on the ideal closed loop (no friction, no clipping), 2 s."""
    bank = sfc_pin.SectorialFuzzyBank.paper()
    return simulate(PinocchioPlant(arm), sfc_pin.SFCTrackingController(arm, bank),
                    paper_trajectory(), SimulationSettings(duration=2.0, saturate=False),
                        q0=np.zeros(2))


def test_ideal_phase_level_sets_are_closed_circles(tmp_path, ideal):
    """phase_sfc_ideal.png: in the energy coordinates (x = sign(e) sqrt(2 P(e)), e') every
    level set of each joint's part of V is a closed curve (first and last vertex of each
    contour piece coincide), in fact a circle about the origin (V_i = (x^2 + e'^2)/2
    evaluated from V itself); the run starts on the outermost one; the top axis reads the
    error in degrees, the axes are equally scaled."""
    lyap = LyapunovFunction(sfc_pin.SectorialFuzzyBank.paper())
    fig = plots.plot_phase(ideal, tmp_path / "v.png", lyapunov=lyap, caption="energy axes")
    _written(tmp_path / "v.png")
    panels = _panels(fig)
    assert len(panels) == 2
    for i, ax in enumerate(panels):
        (levels,) = [c for c in ax.collections if isinstance(c, ContourSet)]
        assert len(levels.levels) == plots.LEVEL_SETS
        radii = []
        for path in levels.get_paths():
            pieces = path.to_polygons(closed_only=False)
            assert len(pieces) == 1  # one closed curve per level
            (piece,) = pieces
            assert np.allclose(piece[0], piece[-1])
            r = np.hypot(piece[:, 0], piece[:, 1])
            assert np.ptp(r) < 0.02 * r.mean()  # a circle
            radii.append(r.mean())
        run = next(line for line in ax.lines if line.get_label() == "run")
        x0, y0 = run.get_xydata()[0]
        assert math.hypot(x0, y0) == pytest.approx(radii[-1], rel=0.02)
        assert x0 == pytest.approx(
            np.rad2deg(plots.EnergyCoordinate(lyap, i, 1.0).of(ideal.error[:1, i]))[0])
        assert ax.get_aspect() == 1.0
        assert "sqrt(2 P(e))" in ax.get_xlabel() and "[deg/s]" in ax.get_xlabel()
        assert ax.get_ylabel() == "e' [deg/s]"
        (top,) = [c for c in ax.child_axes]
        assert top.get_xlabel().startswith("e [deg]")


def test_energy_coordinate_inverts_and_is_odd_for_the_paper_bank():
    """x(e) is increasing, e(x(e)) = e, and (the paper's tables being symmetric)
    x(-e) = -x(e); near zero x ~ sqrt(y1 / p1) e."""
    lyap = LyapunovFunction(sfc_pin.SectorialFuzzyBank.paper())
    coord = plots.EnergyCoordinate(lyap, 0, 30.0)
    e = np.linspace(-2.0, 2.0, 81)
    x = coord.of(e)
    assert np.all(np.diff(x) > 0)
    assert np.allclose(coord.error(x), e, atol=1e-6)
    assert np.allclose(coord.of(-e), -x)
    part = lyap.bank.partitions[0]
    small = 0.01 * part.error[0]
    assert coord.of(np.array([small]))[0] == pytest.approx(
        math.sqrt(part.output[0] / part.error[0]) * small, rel=1e-3)


def test_tracking_figure_shows_desired_and_actual_positions(tmp_path, runs):
    """track --plot: per joint desired and actual positions, the error and the torque with
    its unit; the title names robot, law, plant, imperfections and the metrics' window,
    which is shaded in the error panels."""
    fig = plots.plot_tracking(runs["sfc"], tmp_path / "k.png",
                              imperfections={"payload_kg": 0.5, "payload_frame": "tool",
                                             "mass_scale": 1.0, "encoder_cpr": 4096,
                                             "velocity_cutoff_hz": 50.0, "delay_samples": 2},
                              window_start=1.25)
    _written(tmp_path / "k.png")
    pos, err, tau = fig.axes[:3]
    labels = [line.get_label() for line in pos.lines]
    assert labels == ["desired", "actual"]
    assert np.allclose(pos.lines[0].get_ydata(), np.rad2deg(runs["sfc"].q_d[:, 0]))
    assert "position [deg]" in pos.get_ylabel() and err.get_ylabel() == "error [deg]"
    assert tau.get_ylabel() == "torque [N m]"
    title = fig.get_suptitle()
    assert title.startswith(f"{runs['sfc'].robot}: sfc on the native plant")
    assert "payload 0.5 kg at tool, encoder 4096 counts/rev, delay 2 samples" in title
    assert "metrics over t >= 1.25 s" in title
    (window,) = err.patches
    assert window.get_x() == pytest.approx(1.25)


def test_imperfections_in_words():
    """Only what differs from none is named, with units; none at all says so."""
    assert plots.describe_imperfections(
        sfc_pin.Imperfections().to_dict()) == "no imperfections"
    record = sfc_pin.Imperfections(mass_scale=1.1, friction_scale=0.5).to_dict()
    assert plots.describe_imperfections(record) == "mass x 1.1, friction x 0.5"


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


def test_plot_functions_return_open_figures_without_a_path(tmp_path, runs, ideal):
    """Without a path every plot function returns its Figure still open (nothing written);
    with one it writes the PNG and leaves no figure open, still returning the Figure."""
    bank = sfc_pin.SectorialFuzzyBank.paper()
    lyap = LyapunovFunction(bank)
    calls = {"errors": lambda p: plots.plot_errors(runs["sfc"], p, transient=2.0),
             "torque": lambda p: plots.plot_torque(runs["sfc"], 0, p),
             "phase": lambda p: plots.plot_phase(runs["ctc"], p),
             "ideal": lambda p: plots.plot_phase(ideal, p, lyapunov=lyap),
             "lyapunov": lambda p: plots.plot_lyapunov([runs["sfc"]], lyap, p),
             "comparison": lambda p: plots.plot_comparison(runs, p, 2.0),
             "tracking": lambda p: plots.plot_tracking(runs["sfc"], p),
             "bank": lambda p: plot_bank(bank, p)}
    for name, draw in calls.items():
        fig = draw(None)
        assert isinstance(fig, Figure), name
        assert plt.get_fignums() == [fig.number], name
        plt.close(fig)
        written = draw(tmp_path / f"{name}.png")
        assert isinstance(written, Figure) and written.axes, name
        assert plt.get_fignums() == [], name
        _written(tmp_path / f"{name}.png")
    assert sorted(os.listdir(tmp_path)) == sorted(f"{n}.png" for n in calls)


def test_reproduce_figures_leave_no_figure_open(paper_outcome, tmp_path):
    """reproduce's figure step draws every PAPER_FIGURES file of the shared paper run (eleven
    figures: slow) and closes every figure it made."""
    from sfc_pin.app.commands.reproduce import PAPER_FIGURES, _figures

    _figures(paper_outcome, {name: tmp_path / name for name in PAPER_FIGURES})
    assert plt.get_fignums() == []
    for name in PAPER_FIGURES:
        _written(tmp_path / name)


def test_track_plot_names_the_run_and_leaves_no_figure_open(tmp_path, monkeypatch):
    """`track --plot` passes the imperfections and the metrics' window to the figure (its
    title names them) and leaves no figure open."""
    from sfc_pin.app.cli import main

    made = []
    real = plots.plot_tracking

    def keep(*args, **kwargs):
        made.append(real(*args, **kwargs))
        return made[-1]

    monkeypatch.setattr(plots, "plot_tracking", keep)
    path = tmp_path / "t.png"
    assert main(["track", "cicese_arm2", "--duration", "1", "--payload", "0.5",
                 "--plot", str(path), "--quiet"]) == 0
    _written(path)
    (fig,) = made
    title = fig.get_suptitle()
    assert title.startswith("cicese_arm2: ")
    assert "payload 0.5 kg at " in title and "metrics over t >= 0.5 s" in title
    assert plt.get_fignums() == []


SPEC = parse_campaign({"name": "figs", "runs": 4, "robots": ["cicese_arm2"],
                       "controllers": ["sfc", "ctc"],
                       "vary": {"payload": [0.0, 0.5, 1.0], "mass_scale": [0.9, 1.1]}})


def _row(controller, sample, payload, rel, status="ok", saturated=0.0, mass_scale=1.0,
         friction_scale=1.0, robot="cicese_arm2"):
    metrics = {} if rel is None else {
        "rms_error_rel": float(rel), "rms_error": float(10.0 * rel), "error_unit": "rad",
        "peak_torque_ratio": 0.5, "saturated_fraction": float(saturated)}
    return CampaignRow(run_id=f"{robot}/{controller}/{sample:06d}", robot=robot,
                       controller=controller, sample=sample, payload=float(payload),
                       mass_scale=float(mass_scale), friction_scale=float(friction_scale),
                       initial_error=0.0, encoder=IDEAL, delay=0, status=status, **metrics)


ROWS = [_row("sfc", 0, 0.0, 0.01), _row("sfc", 1, 0.5, 0.02),
        _row("sfc", 2, 1.0, None, status="diverged"), _row("sfc", 3, 1.0, 0.3, status="lost"),
        _row("ctc", 0, 0.0, 0.03), _row("ctc", 1, 0.5, 0.01, saturated=0.1),
        _row("ctc", 2, 1.0, 0.05, saturated=0.2, status="degraded"),
        _row("ctc", 3, 1.0, None, status="failed")]


def _texts(ax):
    return " ".join(t.get_text() for t in ax.texts)


def test_campaign_errors_figure_per_level_marks_runs_that_went_wrong():
    """errors.png: for a factor given as levels one box group per level (ticks the
    levels, axis in words and units); the saturated, degraded and lost runs are marked at
    their error (one marker each), and the counts above each box and in the title name
    the lost, saturated, degraded, diverged and failed runs."""
    fig = summary._errors_figure(SPEC, ROWS)
    try:
        (ax,) = _panels(fig)
        assert [t.get_text() for t in ax.get_xticklabels()] == ["0.0", "0.5", "1.0"]
        assert ax.get_xlabel() == "payload [kg]"
        assert ax.get_ylabel() == "RMS error / joint range (largest joint)"
        marks = {c.get_label(): c for c in ax.collections if c.get_label() in
                 {s["label"] for s in summary._MARKS.values()}}
        assert len(marks) == 3
        lost = marks[summary._MARKS["lost"]["label"]].get_offsets()
        assert lost[:, 1].tolist() == [0.3]
        saturated = marks[summary._MARKS["saturated"]["label"]].get_offsets()
        assert sorted(saturated[:, 1].tolist()) == [0.01, 0.05]
        text = _texts(ax)
        for word in ("1 lost", "1 div.", "1 fail.", "1 sat.", "1 degr."):
            assert word in text
        assert "8 runs" in ax.get_title() and "2 sat." in ax.get_title()
    finally:
        plt.close(fig)


def test_campaign_errors_figure_without_levels_has_one_group():
    """With no factor given as levels, one group over all samples, still marked."""
    spec = parse_campaign({"name": "r", "runs": 4, "robots": ["cicese_arm2"],
                           "controllers": ["sfc", "ctc"], "vary": {"mass_scale": [0.9, 1.1]}})
    fig = summary._errors_figure(spec, ROWS)
    try:
        (ax,) = _panels(fig)
        assert [t.get_text() for t in ax.get_xticklabels()] == ["all samples"]
        assert "1 lost" in _texts(ax)
    finally:
        plt.close(fig)


def _driven(by, samples=120, seed=0):
    """Rows of two laws over three varied factors where factor ``by`` alone sets the
    error (times a 2 % noise)."""
    rng = np.random.default_rng(seed)
    payloads = [0.0, 0.5, 1.0, 2.0]
    rows = []
    for c, gain in (("sfc", 1.0), ("ctc", 3.0)):
        for k in range(samples):
            f = {"payload": payloads[k % 4], "mass_scale": rng.uniform(0.8, 1.2),
                 "friction_scale": rng.uniform(0.5, 1.5)}
            drive = {"payload": 1 + f["payload"], "mass_scale": 10 * f["mass_scale"] - 7,
                     "friction_scale": 4 * f["friction_scale"] - 1.5}[by]
            rel = 0.001 * gain * math.exp(drive) * rng.lognormal(0, 0.02)
            rows.append(_row(c, k, rel=rel, **f))
    spec = parse_campaign({"name": "d", "runs": samples, "robots": ["cicese_arm2"],
                           "controllers": ["sfc", "ctc"],
                           "vary": {"payload": payloads, "mass_scale": [0.8, 1.2],
                                    "friction_scale": [0.5, 1.5]}})
    return spec, rows


@pytest.mark.parametrize("by", ["payload", "mass_scale", "friction_scale"])
def test_scatter_colour_is_the_factor_that_explains_the_error(by):
    """error_vs_<factor>.png on rows where one factor drives the error: that factor has by
    far the largest explained share, and every other factor's scatter is coloured by it
    (its colour bar says so), axes in words and units."""
    spec, rows = _driven(by)
    shares = summary._explained(spec, rows)
    assert max(shares, key=shares.__getitem__) == by
    assert shares[by] > 0.9 and all(v < 0.1 for k, v in shares.items() if k != by)
    words = {"payload": "payload [kg]", "mass_scale": "mass scale",
             "friction_scale": "friction scale"}
    for factor in spec.factors:
        if factor.name == by:
            continue
        fig = summary._factor_figure(spec, rows, factor)
        try:
            panels = _panels(fig)
            assert len(panels) == 2  # one per law
            bar = next(ax for ax in fig.axes if ax not in panels)
            assert bar.get_ylabel() == f"colour: {words[by]}"
            assert {ax.get_xlabel() for ax in panels} == {words[factor.name]}
            assert panels[0].get_ylabel() == "RMS error / joint range (largest joint)"
            assert f"colour: {words[by]}" in fig.get_suptitle()
        finally:
            plt.close(fig)


def test_scatter_marks_saturated_runs_and_counts_the_rest():
    """The scatter draws a red ring on each saturated run and counts the runs that went
    wrong in each panel."""
    fig = summary._factor_figure(SPEC, ROWS, SPEC.factors[0])
    try:
        ctc = next(ax for ax in _panels(fig) if ax.get_title().endswith("ctc"))
        rings = [c for c in ctc.collections if len(c.get_facecolors()) == 0]
        assert sum(len(c.get_offsets()) for c in rings) == 2
        assert "4 runs: 2 sat., 1 degr., 1 fail." in _texts(ctc)
    finally:
        plt.close(fig)


def test_ten_thousand_levels_are_binned(tmp_path):
    """A factor of 10,000 levels (one run each) still gives every figure, its levels
    binned into at most a dozen groups on errors.png, and closes every figure."""
    levels = [round(0.0002 * k, 4) for k in range(10_000)]
    spec = parse_campaign({"name": "many", "runs": 10_000, "robots": ["cicese_arm2"],
                           "controllers": ["sfc"],
                           "vary": {"payload": levels, "mass_scale": [0.9, 1.1]}})
    rng = np.random.default_rng(1)
    rows = [_row("sfc", k, p, 0.01 * (1 + p) * rng.lognormal(0, 0.1),
                 mass_scale=rng.uniform(0.9, 1.1), saturated=0.1 * (p > 1.5),
                 status="lost" if k % 97 == 0 else "ok") for k, p in enumerate(levels)]
    written = summary.write_figures(spec, rows, tmp_path)
    assert [p.name for p in written] == ["errors.png", "error_vs_payload.png",
                                         "error_vs_mass_scale.png"]
    for p in written:
        _written(p)
    fig = summary._errors_figure(spec, rows)
    try:
        (ax,) = _panels(fig)
        ticks = [t.get_text() for t in ax.get_xticklabels()]
        assert 2 <= len(ticks) <= summary._MAX_GROUPS
        assert ticks[0].startswith("0–") and ticks[-1].endswith("2")
    finally:
        plt.close(fig)
