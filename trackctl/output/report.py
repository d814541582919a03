"""``trackctl run --report``: one PNG summarising a run (matplotlib, Agg backend, no display).

Layout of ``report.png``, top to bottom:

- the title (scenario, robot, controller, status) and one legend for the whole figure;
- for a task-space controller (its declared ``space``), the end effector's error against time:
  X_d − x per axis and |X_d − x| [mm or µm], and the orientation error [mrad or µrad] when tracked;
- one row per joint: q vs q_d, the tracking error e = q_d − q, then the drive's signals: terminal
  voltage U_a and armature current i_a for voltage drives (limits dashed when within reach), the joint
  torque τ for torque drives;
- the end-effector path (3D, and on the plane it spans most) and the metrics table, with the
  ``expect:`` bounds and their verdicts.

Small signals are scaled into their unit label (:func:`trackctl.output.scale.si_scale`); the layout
passes :func:`trackctl.output.figures.layout_problems` for 1 to 7 joints. The time plots draw each
signal decimated to the plot's pixel columns (:func:`decimate`: each column's lowest and highest sample),
which shows every peak and costs the same for a long run as for a short one.
"""

from __future__ import annotations

import gc
import math
import textwrap
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib import rcParams
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.colors import to_rgba
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import FixedLocator, MaxNLocator, NullLocator
from matplotlib.transforms import Bbox

from trackctl.output.figures import plain_numbers
from trackctl.output.metrics import JOINT_METRICS, TASK_METRICS
from trackctl.output.scale import si_scale
from trackctl.output.style import TASK_AXES, hex_color
from trackctl.output.tables import fmt
from trackctl.scenario.expect import metric_value
from trackctl.sim.robot import combined_unit, joint_units

if TYPE_CHECKING:
    from trackctl.run import RunResult
    from trackctl.scenario.expect import ExpectReport
    from trackctl.sim.robot import Robot

__all__ = [
    "JointInfo",
    "decimate",
    "figure_for_result",
    "joint_infos",
    "report_figure",
    "report_for_result",
    "write_report",
]

DPI = 100
WIDTH = 17.0  # [in]
_Q_COLOR = "#1f77b4"
_Q_DES_COLOR = "#555555"
_ERR_COLOR = "#d62728"
_VOLT_COLOR = "#2ca02c"
_CURR_COLOR = "#9467bd"
_TORQUE_COLOR = "#8c564b"
_LIMIT_COLOR = "#ff7f0e"
_EVENT_COLOR = "#7f7f7f"
_AXIS_COLORS = tuple(hex_color(c) for c in TASK_AXES)  # e_x, e_y, e_z: as in the recording


@dataclass(frozen=True)
class JointInfo:
    """What a plot needs to know of a joint: its name, kind (units), drive mode and limits."""

    name: str
    linear: bool = False  # slide joint: m instead of rad
    voltage_limit: float | None = None
    current_limit: float | None = None
    voltage_drive: bool = True  # False: a torque drive (no U_a, i_a to show)

    @property
    def unit(self) -> str:
        """Unit of position and error."""
        return "m" if self.linear else "rad"


def joint_infos(robot: Robot) -> tuple[JointInfo, ...]:
    """The joints of a compiled robot, in order, with their drives' mode and limits."""
    units = joint_units(robot.model, robot.joint_names)
    return tuple(
        JointInfo(name, unit == "m", drive.voltage_limit, drive.current_limit, drive.mode == "voltage")
        for name, unit, drive in zip(robot.joint_names, units, robot.drives, strict=True)
    )


def report_for_result(result: RunResult, path: Path, expect: ExpectReport | None = None) -> Path:
    """Write the report of a finished run (diverged ones included) to ``path``."""
    with _gc_paused():
        return _save(figure_for_result(result, expect), path)


def figure_for_result(result: RunResult, expect: ExpectReport | None = None) -> Figure:
    """The report figure of a finished run (:func:`report_figure`); its layout follows the controller's
    declared space."""
    m = result.metrics
    title = f"{m['scenario']}  —  robot {m['robot']}, controller {m['controller']}, status {m['status']}"
    return report_figure(
        title=title,
        timeseries=result.timeseries,
        metrics=m,
        joints=joint_infos(result.robot),
        expect=expect,
        diverged_at=result.outcome.diverged_time if result.outcome.diverged else None,
        events=_disturbance_events(result.scenario.raw_disturbances),
        space=result.controller.space,
    )


def _disturbance_events(raw: Sequence[Mapping[str, Any]]) -> tuple[tuple[float, str], ...]:
    """(start time, text) of each disturbance that starts after t = 0 (marked on the time plots)."""
    events = []
    for d in raw:
        start = d.get("start")
        if isinstance(start, int | float) and not isinstance(start, bool) and start > 0:
            events.append((float(start), f"{d.get('type', 'disturbance')} on {d.get('joint', '')}".strip()))
    return tuple(events)


def write_report(path: Path, **kwargs: Any) -> Path:
    """Draw the report figure (:func:`report_figure`, same keywords) and save it to ``path`` (PNG, or PDF
    by the suffix)."""
    with _gc_paused():
        return _save(report_figure(**kwargs), path)


def _save(fig: Figure, path: Path) -> Path:
    """Save ``fig`` at :data:`DPI` with the Agg canvas, named rather than looked up; a PNG at zlib's level 3
    rather than 6: as fast as level 1, the file 7 % larger than at 6, the encoding 0.11 s instead of 0.18."""
    FigureCanvasAgg(fig)  # the figure's canvas: savefig draws with it, a PDF switches to its own
    png = Path(path).suffix.lower() == ".png"
    options: dict[str, Any] = {"pil_kwargs": {"compress_level": 3}} if png else {}
    fig.savefig(path, dpi=DPI, **options)
    return path


@contextmanager
def _gc_paused() -> Iterator[None]:
    """Pause the cyclic garbage collector while a report is drawn: the figure makes some 10⁵ objects, and
    each collection they trigger walks every object of the process (a run's result included); what the
    figure leaves is collected at the next collection after."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


# ---------------------------------------------------------------- the figure


class _Legend:
    """The figure's one legend: each style once, in the order first drawn."""

    def __init__(self) -> None:
        self.handles: dict[str, Any] = {}

    def add(self, label: str, **style: Any) -> None:
        self.handles.setdefault(label, Line2D([], [], **style))


def report_figure(
    *,
    title: str,
    timeseries: Mapping[str, np.ndarray],
    metrics: Mapping[str, Any],
    joints: Sequence[JointInfo],
    expect: ExpectReport | None = None,
    diverged_at: float | None = None,
    events: Sequence[tuple[float, str]] = (),
    space: str = "joint",
) -> Figure:
    """The report figure (module docstring).

    ``events``: (time [s], text) marked as dotted vertical lines (disturbance onsets). A task-space
    run (``space``, the controller's declared one) leads with the end-effector error against time.
    """
    t = np.asarray(timeseries["time"], dtype=np.float64)
    task = space == "task" and "ee_error/position" in timeseries
    columns = ["q", "e"]
    if any(j.voltage_drive for j in joints):
        columns += ["voltage", "current"]
    if not all(j.voltage_drive for j in joints) or not joints:
        columns.append("torque")
    ee, ee_des = _xyz(timeseries, "ee"), _xyz(timeseries, "ee_des")
    rows = _metrics_rows(metrics, joints, expect, task=task)
    scales = _column_scales(timeseries, joints)

    n_rows = len(joints) + (1 if task else 0)
    # the legend's entries, counted before drawing: its rows set the height of the head
    entries = 3 + 4 * task + 3 * ("voltage" in columns) + ("torque" in columns) + len(events)
    entries += (diverged_at is not None) + 2 * (ee is not None)
    row_h, head_h, foot_h = 2.2, 0.95 + 0.22 * math.ceil(entries / _LEGEND_COLUMNS), 0.55  # [in]
    table_h = 0.24 * (len(rows) + 1) + 0.5
    bottom_h = max(4.4, table_h)
    gap = 1.0  # [in] between the time plots' t axis and the bottom row's titles
    height = head_h + row_h * n_rows + gap + bottom_h + foot_h
    fig = Figure(figsize=(WIDTH, height), dpi=DPI)
    fig.suptitle(title, fontsize=14, fontweight="bold", y=1 - 0.12 / height, va="top")
    legend = _Legend()

    # fixed margins [in] rather than constrained layout, which costs seconds with 28 axes; for the same
    # reason the titles are set at y=1.0 (matplotlib would otherwise look at each draw for what lies above
    # the axes: nothing does) and the time plots' limits and ticks are fixed (_freeze_ticks)
    top, plots_bottom = 1 - head_h / height, 1 - (head_h + row_h * n_rows) / height
    grid = fig.add_gridspec(
        n_rows, len(columns), left=0.065, right=0.99, top=top, bottom=plots_bottom, hspace=0.42, wspace=0.26
    )
    if task:
        orientation = "ee_error/orientation" in timeseries and bool(
            np.any(np.isfinite(timeseries["ee_error/orientation"]))
        )
        split = (len(columns) + 1) // 2 if orientation else len(columns)  # the position error: the wider half
        ax_p = fig.add_subplot(grid[0, :split])
        ax_r = fig.add_subplot(grid[0, split:]) if orientation else None
        _task_row(ax_p, ax_r, t, timeseries, legend)
    offset = 1 if task else 0
    for row, joint in enumerate(joints):
        axes = [fig.add_subplot(grid[row + offset, col]) for col in range(len(columns))]
        _joint_row(
            dict(zip(columns, axes, strict=True)), t, timeseries, joint, legend, scales, header=row == 0
        )
    time_axes = list(fig.axes)
    for ax in time_axes:
        _mark(ax, events, diverged_at, legend)
        ax.grid(True, alpha=0.3)
        ax.tick_params(labelsize=8)
        plain_numbers(ax)
    marks = [time for time, _text in events] + ([diverged_at] if diverged_at is not None else [])
    _freeze_ticks(time_axes, _time_limits(t, marks))

    bottom = fig.add_gridspec(
        1, 3, width_ratios=[1.0, 1.0, 1.55], left=0.045, right=0.99, top=(foot_h + bottom_h) / height,
        bottom=foot_h / height, wspace=0.22,
    )  # fmt: skip
    if ee is not None:
        a, b = _main_plane(ee, ee_des)
        _ee_3d(fig.add_subplot(bottom[0, 0], projection="3d"), ee, ee_des)
        _ee_projection(fig.add_subplot(bottom[0, 1]), ee, ee_des, a, b, legend)
        table_ax = fig.add_subplot(bottom[0, 2])
    else:
        table_ax = fig.add_subplot(bottom[0, :])
    _metrics_table(table_ax, rows, table_h / bottom_h)
    if legend.handles:
        fig.legend(
            list(legend.handles.values()), list(legend.handles), loc="upper center",
            bbox_to_anchor=(0.5, 1 - 0.5 / height), ncols=min(len(legend.handles), _LEGEND_COLUMNS),
            fontsize=9, frameon=False,
        )  # fmt: skip
    return fig


_LEGEND_COLUMNS = 7


def _time_limits(t: np.ndarray, marks: Sequence[float]) -> tuple[float, float]:
    """The time plots' t axis: the run's span and the marked times, with matplotlib's 5 % margins."""
    finite = np.concatenate([t[np.isfinite(t)], np.asarray(marks, dtype=np.float64)])
    lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    if hi - lo <= 0.0:
        lo, hi = lo - 0.5, hi + 0.5
    pad = 0.05 * (hi - lo)
    return lo - pad, hi + pad


def _freeze_ticks(axes: Sequence[Axes], t_limits: tuple[float, float]) -> None:
    """The time plots' view limits and ticks, fixed once: t on ``t_limits`` for all (the t ticks the
    default locator gives the bottom row), each y on its autoscaled limits with 3 to about 6 round ticks
    (:data:`_Y_TICKS`).

    The picture is that of autoscaling and a shared t axis; the draw is cheaper. A locator returns
    locations out of view too (each a tick of five artists to make and lay out) and runs again at every
    layout pass; and the rows above the bottom one, whose t ticks have no labels, draw their t grid as one
    collection of lines instead of ticks.
    """
    if not axes:
        return
    bottom = [ax for ax in axes if ax.get_subplotspec().is_last_row()]  # type: ignore[union-attr]
    reference = bottom[0] if bottom else axes[0]
    reference.set_xlim(t_limits)
    t_ticks = _in_view(reference.xaxis.get_major_locator()(), t_limits)
    for ax in axes:
        ax.set_xlim(t_limits)
        if ax in bottom:
            ax.xaxis.set_major_locator(FixedLocator(t_ticks))
            ax.set_xlabel("t [s]")
        else:
            ax.xaxis.set_major_locator(NullLocator())
            _t_grid(ax, t_ticks)
        ax.autoscale_view(scalex=False)
        y_limits = ax.get_ylim()
        ax.set_ylim(y_limits)
        ax.yaxis.set_major_locator(FixedLocator(_in_view(_Y_TICKS.tick_values(*y_limits), y_limits)))


#: The y ticks of a time plot: 3 to about 6, on steps of 1, 2 or 5 (matplotlib's default gives 7–9 on these
#: small axes). Each tick is artists to make and text to lay out: a fresh process's report, matplotlib's
#: import included, takes 1.48 s instead of 1.55 s (UR5) and 1.50 s instead of 1.66 s (Panda).
_Y_TICKS = MaxNLocator(nbins=5, steps=[1, 2, 5, 10], min_n_ticks=3)


def _t_grid(ax: Axes, ticks: Sequence[float]) -> None:
    """What ticks without labels show on the t axis (a grid line and a tick mark at each of ``ticks``,
    as matplotlib's defaults draw them), as one collection of lines."""
    mark = rcParams["xtick.major.size"] / 72.0 / _size(ax)[1]
    grid = to_rgba(rcParams["grid.color"], 0.3)  # ax.grid(True, alpha=0.3)
    tick = to_rgba(rcParams["xtick.color"])
    segments = [((v, 0.0), (v, 1.0)) for v in ticks] + [((v, 0.0), (v, -mark)) for v in ticks]
    lines = LineCollection(
        segments, colors=[grid] * len(ticks) + [tick] * len(ticks), transform=ax.get_xaxis_transform(),
        linewidths=[rcParams["grid.linewidth"]] * len(ticks) + [rcParams["xtick.major.width"]] * len(ticks),
        zorder=1.5, clip_on=False,
    )  # fmt: skip
    ax.add_collection(lines, autolim=False)


def _size(ax: Axes) -> tuple[float, float]:
    """The axes' width and height [in], known before a draw (the layout is fixed)."""
    fig = ax.get_figure(root=True)
    assert fig is not None
    box = ax.get_position()
    return box.width * fig.get_figwidth(), box.height * fig.get_figheight()


def _in_view(locations: Sequence[float], limits: tuple[float, float]) -> list[float]:
    lo, hi = sorted(limits)
    slack = 1e-9 * (hi - lo)
    return [float(v) for v in locations if lo - slack <= v <= hi + slack]


#: The drive signals a report may show: (column key, symbol, quantity, SI unit).
_DRIVE_SIGNALS = (
    ("voltage", "U_a", "terminal voltage", "V"),
    ("current", "i_a", "armature current", "A"),
    ("torque", "τ", "joint torque", "N·m"),
)


def _column_scales(
    ts: Mapping[str, np.ndarray], joints: Sequence[JointInfo]
) -> dict[tuple[str, str], tuple[float, str]]:
    """One display scale per column and unit, over every joint shown in it (``(column, SI unit)`` ->
    (factor, unit)): the joints of a column are read on the same scale."""
    groups: dict[tuple[str, str], list[np.ndarray]] = {}
    for joint in joints:
        if f"err/{joint.name}" in ts:
            groups.setdefault(("e", joint.unit), []).append(np.asarray(ts[f"err/{joint.name}"]))
        for key, _symbol, _quantity, si in _DRIVE_SIGNALS:
            if f"{key}/{joint.name}" in ts and (key == "torque" or joint.voltage_drive):
                groups.setdefault((key, si), []).append(np.asarray(ts[f"{key}/{joint.name}"]))
    return {key: si_scale(np.concatenate(values), key[1]) for key, values in groups.items()}


def _xyz(series: Mapping[str, np.ndarray], prefix: str) -> np.ndarray | None:
    keys = [f"{prefix}/{axis}" for axis in "xyz"]
    if not all(k in series for k in keys):
        return None
    return np.stack([np.asarray(series[k], dtype=np.float64) for k in keys], axis=1)


def _mark(ax: Axes, events: Sequence[tuple[float, str]], diverged_at: float | None, legend: _Legend) -> None:
    """Disturbance onsets and the divergence time on a time plot (3D and path axes excepted)."""
    if ax.name == "3d":
        return
    for time, text in events:
        ax.axvline(time, color=_EVENT_COLOR, linestyle=":", linewidth=1.2)
        legend.add(f"{text} at {time:g} s", color=_EVENT_COLOR, linestyle=":", linewidth=1.2)
    if diverged_at is not None:
        ax.axvline(diverged_at, color="red", linestyle=":", linewidth=1.4)
        legend.add(f"diverged at {diverged_at:.3f} s", color="red", linestyle=":", linewidth=1.4)


def _limits(ax: Axes, values: np.ndarray | None, limit: float | None, unit: str, factor: float) -> str:
    """Draw ±limit when the signal comes within half of it; the title's note on the limit."""
    if limit is None or not math.isfinite(limit):
        return ""
    finite = values[np.isfinite(values)] if values is not None else np.zeros(0)
    peak = float(np.max(np.abs(finite))) if finite.size else 0.0
    if peak < 0.5 * limit:  # far from it: not drawn, not named (scenario.resolved.yaml has it)
        return ""
    for sign in (1.0, -1.0):
        ax.axhline(sign * limit * factor, color=_LIMIT_COLOR, linestyle="--", linewidth=1.0)
    return f"  (limit ±{limit:.3g} {unit})"


def _joint_row(
    axes: Mapping[str, Axes],
    t: np.ndarray,
    ts: Mapping[str, np.ndarray],
    joint: JointInfo,
    legend: _Legend,
    scales: Mapping[tuple[str, str], tuple[float, str]],
    *,
    header: bool,
) -> None:
    """q vs q_d, error, and the drive's signals of one joint (``axes`` by column; ``scales``: each
    column's display scale, :func:`_column_scales`)."""
    name, unit = joint.name, joint.unit
    ax_q = axes["q"]
    q_des, q = ts.get(f"q_des/{name}"), ts.get(f"q/{name}")
    if q_des is not None:
        _plot_t(ax_q, t, q_des, color=_Q_DES_COLOR, linestyle="--", linewidth=1.3)
        legend.add("desired (q_d, X_d)", color=_Q_DES_COLOR, linestyle="--", linewidth=1.3)
    if q is not None:
        _plot_t(ax_q, t, q, color=_Q_COLOR, linewidth=1.5)
        legend.add("measured (q, x)", color=_Q_COLOR, linewidth=1.5)
    ax_q.set_ylabel(f"{textwrap.fill(name, 20)}\nq [{unit}]", fontweight="bold", fontsize=9)
    ax_q.set_title("position q vs q_d" if header else "", fontsize=10, y=1.0)

    ax_e = axes["e"]
    err = ts.get(f"err/{name}")
    factor, err_unit = scales.get(("e", unit), (1.0, unit))
    if err is not None:
        _plot_t(ax_e, t, np.asarray(err) * factor, color=_ERR_COLOR, linewidth=1.3)
        ax_e.axhline(0.0, color="black", linewidth=0.6)
        legend.add("tracking error e = q_d − q", color=_ERR_COLOR, linewidth=1.3)
    ax_e.set_ylabel(f"e [{err_unit}]", fontsize=9)
    ax_e.set_title("tracking error e = q_d − q" if header else "", fontsize=10, y=1.0)

    colors = {"voltage": _VOLT_COLOR, "current": _CURR_COLOR, "torque": _TORQUE_COLOR}
    limits = {"voltage": joint.voltage_limit, "current": joint.current_limit, "torque": None}
    for key, symbol, quantity, si in _DRIVE_SIGNALS:
        ax = axes.get(key)
        if ax is None:
            continue
        color, limit = colors[key], limits[key]
        values = ts.get(f"{key}/{name}")
        shown = values is not None and (key == "torque" or joint.voltage_drive)
        factor, shown_unit = scales.get((key, si), (1.0, si))
        note = ""
        if shown and values is not None:
            _plot_t(ax, t, np.asarray(values) * factor, color=color, linewidth=1.3)
            legend.add(f"{symbol}: {quantity}", color=color, linewidth=1.3)
            note = _limits(ax, values, limit, si, factor)
            if note:
                legend.add("drive limit", color=_LIMIT_COLOR, linestyle="--", linewidth=1.0)
        else:
            ax.text(0.5, 0.5, "torque drive" if key != "torque" else "voltage drive", ha="center",
                    va="center", transform=ax.transAxes, color="#777777", fontsize=9)  # fmt: skip
        ax.set_ylabel(f"{symbol} [{shown_unit}]", fontsize=9)
        head = f"{quantity} {symbol}" if header else ""
        ax.set_title(head + note, fontsize=10 if header else 8.5, y=1.0)


def _task_row(
    ax_p: Axes,
    ax_r: Axes | None,
    t: np.ndarray,
    ts: Mapping[str, np.ndarray],
    legend: _Legend,
) -> None:
    """The task-space error of a task-space controller: position (per axis and its norm), orientation."""
    norm = np.asarray(ts["ee_error/position"], dtype=np.float64)
    per_axis = [ts.get(f"ee_error/{a}") for a in "xyz"]  # X_d − x (timeseries_columns)
    factor, unit = si_scale(np.concatenate([norm, *[p for p in per_axis if p is not None]]), "m")
    for a, (values, color) in enumerate(zip(per_axis, _AXIS_COLORS, strict=True)):
        if values is not None:
            _plot_t(ax_p, t, np.asarray(values) * factor, color=color, linewidth=1.0)
            legend.add(f"e_{'xyz'[a]} (task axis)", color=color, linewidth=1.0)
    _plot_t(ax_p, t, norm * factor, color=_ERR_COLOR, linewidth=1.8)
    legend.add("|X_d − x|", color=_ERR_COLOR, linewidth=1.8)
    ax_p.axhline(0.0, color="black", linewidth=0.6)
    ax_p.set_title("end effector (task space): position error X_d − x", fontsize=10, y=1.0)
    ax_p.set_ylabel(f"task space\ne [{unit}]", fontweight="bold", fontsize=9)
    if ax_r is not None:
        rot = np.asarray(ts["ee_error/orientation"], dtype=np.float64)
        rfactor, runit = si_scale(rot, "rad")
        _plot_t(ax_r, t, rot * rfactor, color=_ERR_COLOR, linewidth=1.8)
        legend.add("orientation error: angle between R_d and R", color=_ERR_COLOR, linewidth=1.8)
        ax_r.set_title("end effector: orientation error, the angle between R_d and R", fontsize=10, y=1.0)
        ax_r.set_ylabel(f"angle [{runit}]", fontsize=9)


def _plot_t(ax: Axes, t: np.ndarray, values: np.ndarray, **style: Any) -> None:
    """Plot ``values`` against time, decimated to the axes' pixel columns (:func:`decimate`)."""
    columns = math.ceil(_size(ax)[0] * DPI)
    ax.plot(*decimate(t, np.asarray(values, dtype=np.float64), columns), **style)


def decimate(x: np.ndarray, y: np.ndarray, columns: int) -> tuple[np.ndarray, np.ndarray]:
    """The samples of the line ``(x, y)`` (``x`` non-decreasing) that show at ``columns`` columns across
    its span: in each column the lowest and the highest sample, in their order, and the two ends.

    What is drawn is what the full line draws at that resolution, within a pixel: every peak and the
    envelope of a fast oscillation stay. A line with fewer than 2 samples per column, or non-finite
    samples (their gaps), or an ``x`` that goes back, is returned whole.
    """
    x, y = np.asarray(x), np.asarray(y)
    n = len(x)
    if columns < 1 or n <= 2 * columns + 2 or len(y) != n:
        return x, y
    span = float(x[-1] - x[0])
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y)) and span > 0.0):
        return x, y
    column = np.minimum(((x - x[0]) * (columns / span)).astype(np.intp), columns - 1)
    if np.any(np.diff(column) < 0):
        return x, y
    starts = np.flatnonzero(np.diff(column, prepend=-1))
    ends = np.append(starts[1:], n)
    by_value = np.lexsort((y, column))  # column by column (they are contiguous), each by value
    keep = np.unique(np.concatenate([by_value[starts], by_value[ends - 1], [0, n - 1]]))
    return x[keep], y[keep]


def _main_plane(ee: np.ndarray, ee_des: np.ndarray | None) -> tuple[int, int]:
    """The two axes along which the ee paths extend the most (in x, y, z order)."""
    points = ee if ee_des is None else np.concatenate([ee, ee_des])
    points = points[np.all(np.isfinite(points), axis=1)]
    extent = np.ptp(points, axis=0) if len(points) else np.ones(3)
    first, second = sorted(int(i) for i in np.argsort(-extent, kind="stable")[:2])
    return first, second


def _ee_3d(ax: Any, ee: np.ndarray, ee_des: np.ndarray | None) -> None:
    """The ee path (and the desired one) in 3D, equal axis scales."""
    if ee_des is not None:
        ax.plot(*ee_des.T, color=_Q_DES_COLOR, linestyle="--", linewidth=1.3)
    ax.plot(*ee.T, color=_Q_COLOR, linewidth=1.5)
    finite = ee[np.all(np.isfinite(ee), axis=1)]
    if len(finite):
        ax.scatter(*finite[-1], color=_ERR_COLOR, marker="s", s=25)
        ax.scatter(*finite[0], facecolors="none", edgecolors="black", linewidths=1.6, s=80)
        lo, hi = finite.min(axis=0), finite.max(axis=0)
        half = max(float(np.max(hi - lo)) / 2.0, 1e-3)
        centre = (lo + hi) / 2.0
        ax.set_xlim(centre[0] - half, centre[0] + half)
        ax.set_ylim(centre[1] - half, centre[1] + half)
        ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_title("end-effector path, 3D", fontsize=10)  # placed by matplotlib: above the 3D axes' labels
    for axis, letter in ((ax.xaxis, "x"), (ax.yaxis, "y"), (ax.zaxis, "z")):
        axis.set_major_locator(MaxNLocator(4))
        axis.set_label_text(f"{letter} [m]", fontsize=8)
        axis.labelpad = 10
    ax.tick_params(labelsize=7, pad=2)
    ax.set_box_aspect(None, zoom=0.82)


def _ee_projection(
    ax: Axes, ee: np.ndarray, ee_des: np.ndarray | None, a: int, b: int, legend: _Legend
) -> None:
    """The ee path (and the desired one) on the plane of axes ``a``, ``b``."""
    names = "xyz"
    if ee_des is not None:
        ax.plot(ee_des[:, a], ee_des[:, b], color=_Q_DES_COLOR, linestyle="--", linewidth=1.3)
    ax.plot(ee[:, a], ee[:, b], color=_Q_COLOR, linewidth=1.5)
    finite = np.all(np.isfinite(ee), axis=1)
    if finite.any():
        start, end = ee[finite][0], ee[finite][-1]
        # the end under the start: a closed path (a circle) shows both, a ring around a square
        ax.plot(end[a], end[b], "s", color=_ERR_COLOR, markersize=6, zorder=4)
        ax.plot(start[a], start[b], "o", color="black", mfc="none", mew=1.6, markersize=10, zorder=5)
        legend.add(
            "path start", marker="o", color="black", mfc="none", mew=1.6, linestyle="none", markersize=10
        )
        legend.add("path end", marker="s", color=_ERR_COLOR, linestyle="none", markersize=6)
    ax.set_title(f"end-effector path, {names[a]}–{names[b]} plane", fontsize=10, y=1.0)
    ax.set_xlabel(f"{names[a]} [m]")
    ax.set_ylabel(f"{names[b]} [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.tick_params(labelsize=8)
    ax.xaxis.set_major_locator(MaxNLocator(5))
    plain_numbers(ax)


# ---------------------------------------------------------------- the metrics table


def _verdicts(expect: ExpectReport | None) -> dict[str, str]:
    """Per bounded metric, its bounds and verdict in a few characters: ``≤ 0.0002: pass``,
    ``[0.01, 0.02]: pass`` (a min and a max), ``≥ 6000: FAIL``."""
    if expect is None:
        return {}
    by_metric: dict[str, list[Any]] = {}
    for r in expect.results:
        by_metric.setdefault(r.bound.metric, []).append(r)
    out = {}
    for metric, results in by_metric.items():
        limits = {r.bound.kind: r.bound.limit for r in results}
        if "min" in limits and "max" in limits:
            bound = f"[{limits['min']:.4g}, {limits['max']:.4g}]"
        else:
            kind, limit = next(iter(limits.items()))
            bound = f"{'≤' if kind == 'max' else '≥'} {limit:.4g}"
        measured = all(r.value is not None for r in results)
        verdict = "pass" if all(r.passed for r in results) else ("FAIL" if measured else "not measured")
        out[metric] = f"{bound}: {verdict}"
    return out


def _metrics_rows(
    metrics: Mapping[str, Any],
    joints: Sequence[JointInfo],
    expect: ExpectReport | None,
    *,
    task: bool = False,
) -> list[tuple[str, str, str, str]]:
    """(metric, value, unit, expect verdict) rows: the names and units of ``metrics.json``; the task-space
    error first for a task-space run."""
    units: Mapping[str, str] = metrics.get("units") or {}
    joint_unit = combined_unit([j.unit for j in joints])
    verdicts = _verdicts(expect)

    def row(key: str, value: str | None = None) -> tuple[str, str, str, str]:
        fallback = joint_unit if key in JOINT_METRICS else "s" if key.endswith("_s") else ""
        shown = fmt(metric_value(metrics, key)) if value is None else value
        return (key, shown, units.get(key, fallback), verdicts.pop(key, ""))

    rows: list[tuple[str, str, str, str]] = [("status", str(metrics.get("status", "")), "", "")]
    ee = [k for k in TASK_METRICS if k in metrics]
    keys = [*ee, *JOINT_METRICS] if task else [*JOINT_METRICS, *ee]
    info = {j.name: j for j in joints}
    for key in keys:
        rows.append(row(key))
        if key == "rms_error":
            for joint, value in dict(metrics.get("rms_error_per_joint") or {}).items():
                joint_u = info[joint].unit if joint in info else joint_unit
                rows.append((f"  rms_error_per_joint.{joint}", fmt(value), joint_u, ""))
    drive_keys = ["peak_torque", "saturated_fraction"]
    if any(j.voltage_drive for j in joints):
        drive_keys = ["peak_voltage", "peak_current", *drive_keys]
    rows += [
        row(key)
        for key in [*drive_keys, "sim_steps", "sim_time_s", "real_time_factor"]
        if metric_value(metrics, key) is not None  # real_time_factor: in the timing section
    ]
    if metrics.get("status") == "diverged":
        rows.append(
            row("diverged_at_s", f"{fmt(metrics.get('diverged_at_s'))} ({metrics.get('diverged_joint')})")
        )
    if metrics.get("status") == "failed":
        rows.append(row("failed_at_s"))
    rows += [
        row(key) for key in list(verdicts)
    ]  # bounds on metrics not listed above (a controller's own ...)
    return rows


def _metrics_table(ax: Axes, rows: Sequence[tuple[str, str, str, str]], fill: float) -> None:
    """The metrics as a table across the top ``fill`` of ``ax`` (a row height the fonts fit)."""
    ax.axis("off")
    ax.set_title("metrics (names and units of metrics.json)", fontweight="bold", fontsize=10, y=1.0)
    with_expect = any(r[3] for r in rows)
    cells = [list(r) if with_expect else list(r[:3]) for r in rows]
    labels = ["metric", "value", "unit", "expect"] if with_expect else ["metric", "value", "unit"]
    widths = [0.5, 0.17, 0.1, 0.23] if with_expect else [0.62, 0.24, 0.14]
    height = min(1.0, fill)
    box = Bbox.from_bounds(0.0, 1.0 - height, 1.0, height)  # axes fraction: the rows share this height
    table = ax.table(cellText=cells, colLabels=labels, colWidths=widths, cellLoc="left", bbox=box)
    table.auto_set_font_size(False)
    table.set_fontsize(8.5)
    for (row, _col), cell in table.get_celld().items():
        if row == 0:
            cell.set_text_props(fontweight="bold")
            cell.set_facecolor("#e8e8e8")
        elif "FAIL" in rows[row - 1][3] or rows[row - 1][1] in ("diverged", "failed"):
            cell.set_facecolor("#f8d0d0")
