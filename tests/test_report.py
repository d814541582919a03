"""``trackctl run --report``: report.png laid out by the controller's space and the drives' mode,
readable at 1 to 7 joints (trackctl.output.figures.layout_problems), named as metrics.json names."""

from __future__ import annotations

import gc
import json
import math

import numpy as np
import pytest
from matplotlib.collections import LineCollection
from matplotlib.image import imread

from trackctl.cli.main import main
from trackctl.output.figures import layout_problems
from trackctl.output.report import (
    JointInfo,
    _metrics_rows,
    decimate,
    figure_for_result,
    report_for_result,
    write_report,
)
from trackctl.output.tables import fmt
from trackctl.run import run_scenario


@pytest.fixture(scope="module")
def runs():
    """Shipped scenarios as users run them: torque and voltage drives, joint and task space, 1–7 joints."""
    names = (
        "ur5_circle_cartesian_decoupled",  # task space, torque drives, 6 joints
        "panda_line_cartesian_decoupled",  # task space, 7 joints
        "ur5_line_cartesian_pd",  # task space, the design card's JᵀF
        "ur5_quintic_pd",  # joint space, voltage drives with limits
        "single_joint_step",  # one joint, no ee site
    )
    return {name: run_scenario(name) for name in names}


def ylabels(fig) -> list[str]:
    return [ax.get_ylabel() for ax in fig.axes]


def kept(line, t, values) -> np.ndarray | None:
    """The indexes of the samples of ``(t, values)`` that ``line`` draws, in order, or None when it draws
    anything else (a point that is not one of the samples)."""
    x, y = np.asarray(line.get_xdata(), dtype=float), np.asarray(line.get_ydata(), dtype=float)
    index = np.searchsorted(t, x)
    if len(x) == 0 or index[-1] >= len(t) or np.any(np.diff(index) <= 0) or not np.array_equal(t[index], x):
        return None
    return index if np.allclose(y, values[index], rtol=1e-12, atol=0.0) else None


def shows(line, t, values) -> bool:
    """``line`` draws samples of ``(t, values)`` only, and all of its extremes and both ends."""
    index = kept(line, t, values)
    if index is None or index[0] != 0 or index[-1] != len(t) - 1:
        return False
    return values[index].max() == values.max() and values[index].min() == values.min()


def pixel_extremes(x, y, lo: float, hi: float, columns: int) -> tuple[np.ndarray, np.ndarray]:
    """Per pixel column of ``[lo, hi]`` (``columns`` of them): the lowest and highest y (NaN: empty)."""
    column = np.minimum(((np.asarray(x) - lo) / (hi - lo) * columns).astype(int), columns - 1)
    low, high = np.full(columns, np.nan), np.full(columns, np.nan)
    np.fmin.at(low, column, y)
    np.fmax.at(high, column, y)
    return low, high


@pytest.mark.parametrize(
    "name",
    ["ur5_circle_cartesian_decoupled", "panda_line_cartesian_decoupled", "ur5_line_cartesian_pd",
     "ur5_quintic_pd", "single_joint_step"],
)  # fmt: skip
def test_the_report_has_no_overlapping_clipped_or_unitless_text(runs, name):
    result = runs[name]
    expect = result.check_expectations() if result.scenario.expect else None
    fig = figure_for_result(result, expect)
    assert [str(p) for p in layout_problems(fig)] == []


def test_a_task_space_run_leads_with_the_cartesian_error(runs):
    result = runs["ur5_circle_cartesian_decoupled"]
    fig = figure_for_result(result)
    top = fig.axes[0]
    assert top.get_ylabel().startswith("task space") and top.get_ylabel().endswith("[µm]")
    t = result.timeseries["time"]
    norm = result.timeseries["ee_error/position"]
    assert any(shows(line, t, norm * 1e6) for line in top.get_lines()), "|X_d − x| in µm on the first plot"
    axis_x = result.timeseries["ee_error/x"]
    assert any(shows(line, t, axis_x * 1e6) for line in top.get_lines()), "X_d − x per axis on the same plot"
    assert "angle [µrad]" in ylabels(fig), "the orientation error beside it"
    # the metrics table starts with the task-space error, named as in metrics.json
    assert [r[0] for r in _metrics_rows(result.metrics, (), None, task=True)[1:4]] == [
        "ee_rms_error", "ee_max_error", "ee_rms_orientation_error",
    ]  # fmt: skip


def test_a_joint_space_run_has_no_task_row(runs):
    fig = figure_for_result(runs["ur5_quintic_pd"])
    assert not any(label.startswith("task space") for label in ylabels(fig))


def test_the_table_shows_the_real_time_factor_from_the_timing_section(runs):
    metrics = runs["ur5_quintic_pd"].metrics
    rows = {r[0]: r[1] for r in _metrics_rows(metrics, (), None)}
    assert rows["real_time_factor"] == fmt(metrics["timing"]["real_time_factor"])


def test_torque_drives_show_the_torque_and_voltage_drives_voltage_and_current(runs):
    torque = ylabels(figure_for_result(runs["ur5_circle_cartesian_decoupled"]))
    assert any(label.startswith("τ [") for label in torque)
    assert not any(label.startswith(("U_a", "i_a")) for label in torque)
    voltage = ylabels(figure_for_result(runs["ur5_quintic_pd"]))
    assert sum(label == "U_a [V]" for label in voltage) == 6
    assert sum(label.startswith("i_a [") for label in voltage) == 6
    assert not any(label.startswith("τ") for label in voltage)


def test_small_signals_are_scaled_into_the_unit_not_an_offset(runs):
    """Each column is read on one scale: the UR5's joint errors peak at ~60 µrad, so the whole error
    column is in µrad (wrist 2, far smaller, included), never a 1e−5 over an axis."""
    result = runs["ur5_circle_cartesian_decoupled"]
    fig = figure_for_result(result)
    labels = ylabels(fig)
    assert labels.count("e [µrad]") == 6
    assert "task space\ne [µm]" in labels and "angle [µrad]" in labels
    wrist = next(
        ax for ax in fig.axes if ax.get_ylabel() == "e [µrad]" and ax.get_subplotspec().rowspan.start == 5
    )
    ts = result.timeseries
    assert shows(wrist.get_lines()[0], ts["time"], ts["err/wrist_2_joint"] * 1e6)
    assert not [p for p in layout_problems(fig) if p.kind == "offset text"]


def test_time_plots_draw_every_peak_at_their_pixel_resolution(runs):
    """A run's 3000 samples are decimated to the pixel columns of their plot: per column the line drawn
    spans what the full line spans (its lowest and highest sample), its ends and extremes are kept."""
    result = runs["ur5_quintic_pd"]
    ts, t = result.timeseries, result.timeseries["time"]
    fig = figure_for_result(result)
    checked = 0
    for row, name in enumerate(result.robot.joint_names):
        ax_q, ax_e, ax_u, ax_i = fig.axes[4 * row : 4 * row + 4]
        for ax, key in ((ax_q, "q_des"), (ax_q, "q"), (ax_e, "err"), (ax_u, "voltage"), (ax_i, "current")):
            values = np.asarray(ts[f"{key}/{name}"])
            line, scaled = next(
                (line, values * f)
                for line in ax.get_lines()
                for f in (1.0, 1e3, 1e6)
                if kept(line, t, values * f) is not None
            )
            index = kept(line, t, scaled)
            assert shows(line, t, scaled), (name, key)
            columns = math.ceil(ax.get_position().width * fig.get_figwidth() * fig.dpi)
            assert len(index) <= 2 * columns + 2 < len(t) / 2, "decimated"
            full = pixel_extremes(t, scaled, t[0], t[-1], columns)
            drawn = pixel_extremes(t[index], scaled[index], t[0], t[-1], columns)
            np.testing.assert_array_equal(drawn, full)
            checked += 1
    assert checked == 6 * 5


def test_decimate_keeps_each_columns_lowest_and_highest_sample_in_order():
    rng = np.random.default_rng(0)
    x = np.linspace(0.0, 2.0, 20001)
    y = np.sin(2 * np.pi * 50 * x) * np.exp(-x) + 0.01 * rng.standard_normal(x.size)
    y[12345] = 3.0  # a one-sample spike
    xd, yd = decimate(x, y, 400)
    assert len(xd) <= 2 * 400 + 2 and np.all(np.diff(xd) > 0)
    assert (xd[0], yd[0], xd[-1], yd[-1]) == (x[0], y[0], x[-1], y[-1])
    assert yd.max() == 3.0 and yd.min() == y.min()
    index = np.searchsorted(x, xd)
    np.testing.assert_array_equal(yd, y[index])  # samples of the line, nothing made up
    for a, b in zip(pixel_extremes(xd, yd, 0.0, 2.0, 400), pixel_extremes(x, y, 0.0, 2.0, 400), strict=True):
        np.testing.assert_array_equal(a, b)
    # what it cannot decimate comes back whole: too few samples, gaps (NaN), an x that goes back
    with_gap = np.where((x > 1.0) & (x < 1.1), np.nan, y)
    for xs, ys in ((x[:801], y[:801]), (x, with_gap), (x[::-1], y)):
        xo, yo = decimate(xs, ys, 400)
        assert xo is xs and yo is ys


def test_the_time_plots_share_one_t_axis_labelled_on_the_bottom_row(runs):
    """All time plots show the same t span; the bottom row has the t ticks and labels, the rows above
    the same grid lines and tick marks (drawn as one collection); every y tick is in view."""
    fig = figure_for_result(runs["ur5_quintic_pd"])
    time_axes, bottom, above = fig.axes[:24], fig.axes[20:24], fig.axes[:20]
    expected = [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0]
    lo, hi = time_axes[0].get_xlim()
    assert lo < 0.0 and hi > 3.0 and all(ax.get_xlim() == (lo, hi) for ax in time_axes)
    for ax in bottom:
        assert list(ax.get_xticks()) == expected and ax.get_xlabel() == "t [s]"
    for ax in above:
        assert len(ax.get_xticks()) == 0 and ax.get_xlabel() == ""
        (grid,) = [c for c in ax.collections if isinstance(c, LineCollection)]
        segments = grid.get_segments()
        assert sorted({s[0][0] for s in segments}) == expected
        assert sum(s[0][1] == 0.0 and s[1][1] == 1.0 for s in segments) == len(expected)  # across the plot
    for ax in time_axes:
        y_lo, y_hi = ax.get_ylim()
        ticks = ax.get_yticks()
        assert len(ticks) >= 3 and all(y_lo <= v <= y_hi for v in ticks)
        for line in ax.get_lines():
            assert y_lo <= np.min(line.get_ydata()) and np.max(line.get_ydata()) <= y_hi


def test_writing_a_report_leaves_the_garbage_collector_as_it_was(tmp_path):
    joints = (JointInfo("a"),)
    kwargs = dict(title="gc", timeseries=synthetic(joints), metrics={"status": "ok"}, joints=joints)
    assert gc.isenabled()
    write_report(tmp_path / "on.png", **kwargs)
    assert gc.isenabled()
    gc.disable()
    try:
        write_report(tmp_path / "off.png", **kwargs)
        assert not gc.isenabled()
    finally:
        gc.enable()


def test_run_with_report_writes_the_png(tmp_path, capsys):
    out = tmp_path / "run"
    code = main(["run", "planar2_quintic_pd", "--set", "sim.duration=0.3", "--out", str(out), "--report",
                 "--no-rerun"])  # fmt: skip
    assert code == 0
    assert "report.png" in capsys.readouterr().out
    image = imread(out / "report.png")[..., :3]
    assert image.shape[1] == 1700  # 17 in at 100 dpi
    assert np.std(image) > 0.05, "the figure is not blank"
    assert json.loads((out / "metrics.json").read_text())["status"] == "ok"


def test_report_height_follows_the_joint_count(runs, tmp_path):
    a = imread(report_for_result(runs["single_joint_step"], tmp_path / "one.png"))
    b = imread(report_for_result(runs["ur5_quintic_pd"], tmp_path / "six.png"))
    assert b.shape[0] > a.shape[0] + 5 * 200  # five more rows of 2.2 in


def test_report_without_ee_and_with_divergence(tmp_path):
    t = np.linspace(0.0, 1.0, 50)
    series = {
        "time": t,
        "q/slider": t,
        "q_des/slider": t + 0.01,
        "err/slider": np.full(50, 0.01),
        "voltage/slider": np.sin(t),
        "current/slider": np.cos(t),
    }
    metrics = {"status": "diverged", "rms_error": 0.01, "rms_error_per_joint": {"slider": 0.01},
               "diverged_at_s": 0.5, "diverged_joint": "slider"}  # fmt: skip
    joints = (JointInfo("slider", linear=True, voltage_limit=1.0, current_limit=100.0),)
    kwargs = dict(title="t", timeseries=series, metrics=metrics, joints=joints, diverged_at=0.5)
    assert np.std(imread(write_report(tmp_path / "r.png", **kwargs))) > 0.05
    rows = _metrics_rows(metrics, joints, None)
    assert ("rms_error", "0.01", "m", "") in rows  # a slide's error in m
    assert ("diverged_at_s", "0.5 (slider)", "s", "") in rows
    from trackctl.output.report import report_figure

    fig = report_figure(**kwargs)  # type: ignore[arg-type]
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "diverged at 0.500 s" in legend and "drive limit" in legend  # U_a reaches ±1 V: drawn


def test_report_as_pdf(runs, tmp_path):
    path = report_for_result(runs["single_joint_step"], tmp_path / "report.pdf")
    assert path.read_bytes()[:4] == b"%PDF"


def synthetic(joints, *, n: int = 200) -> dict:
    """The time series of ``joints`` (JointInfo): a smooth move with small errors."""
    t = np.linspace(0.0, 1.0, n)
    series = {"time": t}
    for k, j in enumerate(joints):
        series |= {f"q/{j.name}": np.sin(t + k), f"q_des/{j.name}": np.sin(t + k) + 1e-3,
                   f"err/{j.name}": 1e-3 * np.cos(3 * t + k), f"torque/{j.name}": 5.0 * np.cos(t),
                   f"voltage/{j.name}": 12.0 * np.sin(2 * t), f"current/{j.name}": np.cos(2 * t)}  # fmt: skip
    return series


def test_mixed_drives_show_each_joint_its_own_drive_signals():
    joints = (JointInfo("volt", voltage_limit=24.0), JointInfo("torq", voltage_drive=False))
    fig = write_figure(joints)
    by_label = {ax.get_ylabel(): ax for ax in fig.axes}
    assert {"U_a [V]", "i_a [A]", "τ [N·m]"} <= set(by_label)  # four columns: q, e, U_a, i_a, τ
    torque_row_voltage = [ax for ax in fig.axes if ax.get_ylabel() == "U_a [V]"][1]
    assert not torque_row_voltage.get_lines() and "torque drive" in [
        t.get_text() for t in torque_row_voltage.texts
    ]
    assert [str(p) for p in layout_problems(fig)] == []


def write_figure(joints, **kwargs):
    from trackctl.output.report import report_figure

    metrics = {"status": "ok", "rms_error": 1e-3, "rms_error_per_joint": {j.name: 1e-3 for j in joints}}
    return report_figure(
        title="mixed", timeseries=synthetic(joints), metrics=metrics, joints=joints, **kwargs
    )


def test_a_diverged_report_is_readable():
    """A diverged run's signals reach 1e10: they are scaled (GV, MA), not printed in 11 digits."""
    joints = (JointInfo("a"), JointInfo("b"))
    series = synthetic(joints)
    for j in joints:
        series[f"voltage/{j.name}"] = np.linspace(0.0, 3e10, 200)
        series[f"current/{j.name}"] = np.linspace(0.0, -1e7, 200)
    from trackctl.output.report import report_figure

    metrics = {"status": "diverged", "diverged_at_s": 0.9, "diverged_joint": "a", "rms_error": 2.0}
    events = [(0.2, "step_torque on a"), (0.4, "payload on b"), (0.5, "x"), (0.6, "y")]
    fig = report_figure(title="diverged", timeseries=series, metrics=metrics, joints=joints, diverged_at=0.9,
                        events=events)  # fmt: skip
    labels = {ax.get_ylabel() for ax in fig.axes}
    assert "U_a [GV]" in labels and "i_a [MA]" in labels
    assert [str(p) for p in layout_problems(fig)] == []  # the legend's extra rows get room


def test_every_shipped_scenarios_expect_bounds_fit_the_table():
    """The table's expect column holds every shipped scenario's bounds (a min and a max in one cell)."""
    from matplotlib.figure import Figure

    from trackctl.output.report import _metrics_table
    from trackctl.scenario.expect import BoundResult, ExpectReport
    from trackctl.scenario.schema import builtin_scenarios_dir, load_scenario

    checked = 0
    for path in sorted(builtin_scenarios_dir().glob("*.yaml")):
        bounds = load_scenario(path).expect.bounds
        if not bounds:
            continue
        report = ExpectReport(tuple(BoundResult(b, b.limit * 0.5, True) for b in bounds))
        metrics = {"status": "ok", **{b.metric: 0.5 * b.limit for b in bounds}}
        rows = _metrics_rows(metrics, (JointInfo("joint"),), report)
        assert sum(bool(r[3]) for r in rows) == len({b.metric for b in bounds})  # one cell per metric
        height = 0.24 * (len(rows) + 1) + 0.5  # as the report sizes it, in the report's column width
        fig = Figure(figsize=(17.0 * 1.55 / 3.55, height + 0.6), dpi=100)
        _metrics_table(fig.add_axes((0.01, 0.01, 0.98, height / (height + 0.6))), rows, 1.0)
        assert [str(p) for p in layout_problems(fig)] == [], path.stem
        checked += 1
    assert checked >= 10
    both = _metrics_rows({"rms_error": 0.015}, (JointInfo("j"),), ExpectReport((
        BoundResult(_bound("rms_error", "min", 0.01), 0.015, True),
        BoundResult(_bound("rms_error", "max", 0.02), 0.015, True),
    )))  # fmt: skip
    assert ("rms_error", "0.015", "rad", "[0.01, 0.02]: pass") in both


def _bound(metric: str, kind: str, limit: float):
    from trackctl.scenario.expect import Bound

    return Bound(metric, kind, limit)  # type: ignore[arg-type]
