"""Plot: a run's log becomes the paper-style figures; figures without data are skipped, not faked; what is
drawn is checked on the figures' artists (lines, shaded spans, event lines), not by file size."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from uuvtransport.analysis import RECONFIG_GRACE_S
from uuvtransport.io.log import RunRecord, read_run
from uuvtransport.viz.plot import FIGURES, SENSING_FIGURES, available_figures, make_figure, plot, time_marks

DURATION_S = 14.0  # longer than analysis.SETTLE_HOLD_S: the zoomed panel follows the settled errors
EVENT_AT_S = 2.0
PKG = Path(__file__).resolve().parent.parent / "uuvtransport"
TIME_FIGURES = ("edge_errors", "control_inputs", "nn_weights", "phi_hat", "disturbance", "tensions")


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict[str, Path]:
    from uuvtransport.config.schema import EventConfig, load_scenario
    from uuvtransport.sim.loop import run

    # the baseline PD law logs no ϕ̂, Ŵ or estimate, whatever the shipped scenario's default law is
    sc = load_scenario("single_lift")
    sc = dataclasses.replace(sc, controller=dataclasses.replace(sc.controller, kind="baseline"))
    base = tmp_path_factory.mktemp("plot_runs")
    run(sc, base / "baseline", duration=DURATION_S, progress=False)
    # the paper's law logs ϕ̂, ‖Ŵ‖ and its disturbance estimate; one scenario event to mark
    paper = dataclasses.replace(
        sc,
        controller=dataclasses.replace(sc.controller, kind="paper_tuned"),
        events=(EventConfig(type="payload_mass_step", time_s=EVENT_AT_S, value=2.0),),
    )
    run(paper, base / "adaptive", duration=DURATION_S, progress=False)
    return {"baseline": base / "baseline" / "run.mcap", "adaptive": base / "adaptive" / "run.mcap"}


def _with_scale_step(record: RunRecord, at_s: float) -> RunRecord:
    """The record with its formation scale stepped down by 10 % from at_s on (a reconfiguration)."""
    scale = record.scale.copy()
    scale[record.t[: len(scale)] >= at_s] *= 0.9
    return dataclasses.replace(record, scale=scale)


def _spans(ax, gid: str) -> list:
    return [p for p in ax.patches if p.get_gid() == gid]


def _vlines(ax, gid: str) -> list[float]:
    return [float(ln.get_xdata()[0]) for ln in ax.get_lines() if ln.get_gid() == gid]


def test_all_figures_written_when_the_log_has_their_data(runs, tmp_path):
    out = tmp_path / "figs"
    paths = plot(runs["adaptive"], out, verbose=False)
    # a run with sensing off has no navigation or links to draw
    assert [p.stem for p in paths] == [f for f in FIGURES if f not in SENSING_FIGURES]
    for p in paths:
        assert p.parent == out and p.suffix == ".png"
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(("fmt", "magic"), [("svg", b"<?xml"), ("pdf", b"%PDF")])
def test_vector_formats(runs, tmp_path, fmt, magic):
    paths = plot(runs["baseline"], tmp_path, verbose=False, fmt=fmt)
    assert paths and all(p.suffix == f".{fmt}" and p.read_bytes()[: len(magic)] == magic for p in paths)
    with pytest.raises(ValueError, match="format"):
        plot(runs["baseline"], tmp_path, fmt="gif")


def test_reconfiguration_windows_are_the_sims(runs):
    # the figures shade the windows the summary leaves out of its settling figures
    record = _with_scale_step(read_run(runs["adaptive"]), 1.0)
    (a, b), *rest = time_marks(record).reconfig
    t = record.t
    dt = float(t[1] - t[0])
    # from the first tick at the new scale, for the grace time (to within a log period) or to the end
    assert not rest and a == t[np.argmax(t >= 1.0)]
    assert b == pytest.approx(min(a + RECONFIG_GRACE_S, t[-1] + dt), abs=dt + 1e-9)


@pytest.mark.parametrize("stem", TIME_FIGURES)
def test_every_time_plot_shades_reconfiguration_and_marks_events(runs, stem):
    record = _with_scale_step(read_run(runs["adaptive"]), 1.0)
    marks = time_marks(record)
    assert [round(t, 6) for t, _ in marks.events] == [EVENT_AT_S]
    assert marks.events[0][1] == "payload_mass_step"
    fig = make_figure(record, stem)
    axes = [ax for ax in fig.axes if ax.get_lines()]  # the time axes (no colour bars)
    assert axes
    for ax in axes:
        spans = _spans(ax, "reconfig")
        assert len(spans) == len(marks.reconfig) == 1
        x0, x1 = spans[0].get_x(), spans[0].get_x() + spans[0].get_width()
        assert (x0, x1) == pytest.approx(marks.reconfig[0])
        assert _vlines(ax, "event") == pytest.approx([EVENT_AT_S])
    # the event is named on the top axes
    assert any(tx.get_text() == "payload_mass_step" for tx in axes[0].texts)


def test_no_marks_without_reconfiguration_or_events(runs):
    record = read_run(runs["baseline"])
    marks = time_marks(record)
    assert not marks.events  # the routine slack/taut lines and run start/end are not marked
    fig = make_figure(record, "edge_errors")
    assert len(_spans(fig.axes[0], "reconfig")) == len(marks.reconfig)
    assert not _vlines(fig.axes[0], "event")


def test_edge_errors_have_every_edge_and_a_readable_tolerance_band(runs):
    record = read_run(runs["adaptive"])
    fig = make_figure(record, "edge_errors")
    full, zoom = fig.axes[:2]
    from uuvtransport.viz.plot import _scenario

    tol = _scenario(record, "x").formation.tolerance_m
    n = len(record.t)
    for ax in (full, zoom):
        data = [ln for ln in ax.get_lines() if len(ln.get_xdata()) == n]
        assert len(data) == len(record.edges)  # one line per edge, every tick
        for j, ln in enumerate(data):
            np.testing.assert_array_equal(ln.get_ydata(), record.error[:, j])
        band = _spans(ax, "tolerance")
        assert len(band) == 1
    lo, hi = zoom.get_ylim()
    # the band fills a readable share of the zoomed panel: at least a quarter of its height
    assert lo <= -tol and hi >= tol and (2 * tol) / (hi - lo) >= 0.25
    assert (hi - lo) < np.ptp(full.get_ylim())


def test_tensions_use_the_full_rate_peaks_when_logged(runs):
    record = read_run(runs["adaptive"])
    assert record.peak_tension is not None  # the log carries them
    fig = make_figure(record, "tensions")
    for i, ax in enumerate(fig.axes):
        np.testing.assert_array_equal(ax.get_lines()[0].get_ydata(), record.peak_tension[:, i])
    assert "peak per tick" in fig.axes[0].get_title()
    # an older log without them: the sampled tension, said so
    sampled = dataclasses.replace(record, peak_tension=None)
    fig = make_figure(sampled, "tensions")
    for i, ax in enumerate(fig.axes):
        np.testing.assert_array_equal(ax.get_lines()[0].get_ydata(), record.tension[:, i])
    assert "sampled" in fig.axes[0].get_title()


def test_trajectory_figures_draw_every_path(runs):
    record = read_run(runs["adaptive"])
    fig = make_figure(record, "trajectory_xy")
    ax = fig.axes[0]
    labels = [ln.get_label() for ln in ax.get_lines()]
    for want in ["UUV 1", "UUV 2", "UUV 3", "UUV 4", "payload", "planned path", "start", "goal"]:
        assert want in labels
    pay = next(ln for ln in ax.get_lines() if ln.get_label() == "payload")
    np.testing.assert_array_equal(pay.get_xdata(), record.payload[:, 0])
    # one filled section per obstacle
    assert len(ax.patches) == len(record.obstacle_names)


def test_plan_figure_one_title_and_movers_labelled(tmp_path):
    import matplotlib.pyplot as plt

    from uuvtransport.config.schema import load_scenario
    from uuvtransport.sim.build import plan_offline, planner_obstacle
    from uuvtransport.viz import plan_figure

    sc = load_scenario("dynamic_obstacles")
    path, scales, shapes = plan_offline(sc)
    obstacles = [planner_obstacle(o) for o in sc.obstacles]
    movers = [o.name for o in obstacles if not o.is_static]
    assert movers
    out = plan_figure.draw_plan(path, obstacles, tmp_path / "plan.pdf", scales, shapes, title=sc.name)
    assert out.read_bytes()[:4] == b"%PDF"
    fig = plan_figure.make_plan_figure(path, obstacles, scales, shapes, title=sc.name)
    title = fig._suptitle.get_text()
    assert "\n" not in title and title.count(sc.name) == 1 and path.status in title
    ax2 = fig.axes[1]
    for name in movers:
        assert any(ln.get_gid() == f"mover:{name}" for ln in ax2.get_lines()), name
        assert any(tx.get_text() == f"{name} (moving)" for tx in ax2.texts), name
    plt.close(fig)


def test_figures_without_data_are_skipped_and_reported(runs, tmp_path, capsys):
    record = read_run(runs["baseline"])
    why = available_figures(record)
    absent = {k for k, v in why.items() if v is not None}
    # the baseline PD law has no NN weights, parameters or disturbance estimate; sensing is off
    assert absent == {"nn_weights", "phi_hat", "disturbance", *SENSING_FIGURES}
    paths = plot(runs["baseline"], tmp_path, verbose=True)
    assert {p.stem for p in paths} == set(FIGURES) - absent
    assert not any((tmp_path / f"{k}.png").exists() for k in absent)
    err = capsys.readouterr().err
    for k in absent - set(SENSING_FIGURES):
        assert f"skipped {k}.png" in err
    # a run with sensing off is not told, figure by figure, that it has none
    assert not any(f"skipped {k}" in err for k in SENSING_FIGURES)
    with pytest.raises(ValueError, match="nn_weights"):
        make_figure(record, "nn_weights")
