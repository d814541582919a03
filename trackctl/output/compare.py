"""``trackctl compare RUN_DIR RUN_DIR ...``: runs side by side.

Reads each run directory (``metrics.json``, ``timeseries.parquet``, ``scenario.resolved.yaml``)
and writes into ``--out`` (default ``runs/compare-<timestamp>/``):

- ``compare.json`` and ``compare.md``: every metric of every run (per-joint ones flattened to
  ``rms_error_per_joint.<joint>``) with its unit, also printed as a table on stdout; the task-space
  error first when a run's controller tracks in task space;
- ``compare_error.png``: the tracking error of every run: for task-space runs the end effector's
  position and orientation error first, then e = q_d − q, one subplot per joint;
- ``compare.rrd``: one rerun recording holding every run under its own entity subtree
  (``/<run>/joints/<k>_<joint>/<signal>``, ``/<run>/task/...``, ``/<run>/world/...``, see
  :func:`trackctl.output.recording.log_run`) on the shared ``sim_time`` timeline, with a blueprint
  that puts the runs' arms side by side in 3D above tabs overlaying the runs (the task-space error
  of task-space runs first, then tracking error, q vs q_d, voltage, current per joint), one
  colour per run. The 3D playback is rebuilt from the ``q/<joint>`` columns and the model of
  the resolved scenario (joints that are not driven stay at their reference position).
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from trackctl.errors import ConfigError, TrackctlError
from trackctl.output.golden import flatten_metrics
from trackctl.output.stream import SPACE_KEY
from trackctl.output.style import PALETTE, hex_color
from trackctl.output.tables import TASK_METRICS, fmt, text_table
from trackctl.scenario.expect import METRICS, TIMING

__all__ = ["CompareTable", "RunData", "compare_table", "load_run", "run_compare", "write_compare"]

OUTPUT_FILES = ("compare.json", "compare.md", "compare_error.png", "compare.rrd")

# one colour per run (plots and recording alike): the recording's Tableau-10 palette
RUN_COLORS = PALETTE


@dataclass(frozen=True)
class RunData:
    """One run directory, loaded."""

    directory: Path
    name: str  # unique among the compared runs, safe as an entity-path part
    label: str  # legend text: "<dir name> (<controller>)"
    metrics: Mapping[str, Any]
    timeseries: Mapping[str, np.ndarray]
    joint_names: tuple[str, ...]
    color: tuple[int, int, int]
    model: Any = None  # mujoco.MjModel of scenario.resolved.yaml, None if it cannot be rebuilt
    space: str = "joint"  # the controller's declared space (Controller.space)

    @property
    def hex_color(self) -> str:
        """The run's colour as ``#rrggbb`` (matplotlib)."""
        return hex_color(self.color)


def load_run(directory: Path, *, name: str | None = None, index: int = 0) -> RunData:
    """Read a run directory written by ``trackctl run`` (ConfigError if it is not one)."""
    from trackctl.output.rundir import read_metrics, read_timeseries

    d = Path(directory)
    metrics = read_metrics(d)
    table = read_timeseries(d)
    series = {col: table[col].to_numpy() for col in table.column_names}
    joints = tuple(metrics.get("rms_error_per_joint") or ()) or tuple(
        c.removeprefix("q/") for c in series if c.startswith("q/")
    )
    from trackctl.output.recording import sanitize_entity_part

    base = d.resolve().name
    controller = str(metrics.get("controller", ""))
    label = base if not controller or controller == base else f"{base} ({controller})"
    meta = table.schema.metadata or {}
    space = meta.get(SPACE_KEY.encode(), b"joint").decode()  # the controller's space, as the run wrote it
    model = _load_model(d)
    return RunData(
        d, name or sanitize_entity_part(base), label, metrics, series, joints,
        RUN_COLORS[index % len(RUN_COLORS)], model, space,
    )  # fmt: skip


def _load_model(directory: Path) -> Any:
    """The compiled model of a run's resolved scenario, or None (with a warning) if it cannot be built."""
    from trackctl.scenario.build import build_robot
    from trackctl.scenario.schema import load_scenario

    path = directory / "scenario.resolved.yaml"
    if not path.is_file():
        print(f"trackctl: warning: {directory}: no scenario.resolved.yaml, no 3D playback", file=sys.stderr)
        return None
    try:
        return build_robot(load_scenario(path)).model
    except TrackctlError as exc:
        print(f"trackctl: warning: {directory}: no 3D playback ({exc})", file=sys.stderr)
        return None


def load_runs(directories: Sequence[Path]) -> list[RunData]:
    """Load the runs, giving each a unique name (``pd``, ``pd_2`` for two dirs named ``pd``)."""
    from trackctl.output.recording import sanitize_entity_part

    runs: list[RunData] = []
    seen: set[str] = set()
    for k, directory in enumerate(directories):
        name = sanitize_entity_part(Path(directory).resolve().name)
        unique, n = name, 2
        while unique in seen:
            unique, n = f"{name}_{n}", n + 1
        seen.add(unique)
        runs.append(load_run(directory, name=unique, index=k))
    return runs


# ---------------------------------------------------------------- the table


@dataclass(frozen=True)
class CompareTable:
    """Metrics (rows) of runs (columns); None where a run lacks a metric."""

    runs: tuple[str, ...]  # run labels
    rows: tuple[tuple[str, tuple[Any, ...]], ...]
    units: Mapping[str, str] = field(default_factory=dict)  # metric -> unit, from the runs' metrics.json

    def value(self, metric: str, run: int) -> Any:
        """The value of ``metric`` in run number ``run``."""
        return dict(self.rows)[metric][run]

    def text(self) -> str:
        """A fixed-width table for the terminal: metric (its metrics.json name), unit, one column per run."""
        rows = [
            [metric, self.units.get(metric, ""), *(fmt(v) for v in values)] for metric, values in self.rows
        ]
        return text_table(["metric", "unit", *self.runs], rows, "ll" + "r" * len(self.runs))

    def markdown(self) -> str:
        """A Markdown table."""
        lines = ["| metric | unit | " + " | ".join(self.runs) + " |", "|---|---|" + "---:|" * len(self.runs)]
        lines += [
            f"| `{m}` | {self.units.get(m, '')} | " + " | ".join(fmt(v) for v in values) + " |"
            for m, values in self.rows
        ]
        return "\n".join(lines)

    def to_json(self, runs: Sequence[RunData]) -> dict[str, Any]:
        """The content of ``compare.json``."""
        return {
            "runs": [
                {"name": r.name, "label": r.label, "dir": str(r.directory), "metrics": dict(r.metrics)}
                for r in runs
            ],
            "table": [
                {"metric": m, "unit": self.units.get(m, ""), "values": dict(zip(self.runs, v, strict=True))}
                for m, v in self.rows
            ],
        }


def compare_table(runs: Sequence[RunData]) -> CompareTable:
    """Every metric of every run (the union, in the order they first appear; the task-space error first
    when a run's controller tracks in task space), with the units the runs' metrics.json give."""
    flat = [flatten_metrics({k: v for k, v in r.metrics.items() if k != "units"}, exclude=()) for r in runs]
    keys: dict[str, None] = {}
    for f in flat:
        keys.update(dict.fromkeys(f))
    if any(r.space == "task" for r in runs):  # what the user came for, right under the run's identity
        task = [k for k in TASK_METRICS if k in keys]
        head = [k for k in keys if k in ("scenario", "robot", "controller", "space", "status")]
        keys = dict.fromkeys([*head, *task, *keys])
    units: dict[str, str] = {}
    for r in runs:
        for key, unit in dict(r.metrics.get("units") or {}).items():
            units.setdefault(key, unit)
    for key in keys:  # per-joint entries carry their mapping's unit; the timing section, its own
        base, _, sub = key.partition(".")
        if key not in units and base in units:
            units[key] = units[base]
        elif base == TIMING and sub in METRICS:
            units[key] = METRICS[sub]
    rows = tuple((k, tuple(f.get(k) for f in flat)) for k in keys)
    return CompareTable(tuple(r.label for r in runs), rows, units)


# ---------------------------------------------------------------- the plot


def _union_joints(runs: Sequence[RunData]) -> list[str]:
    joints: dict[str, None] = {}
    for r in runs:
        joints.update(dict.fromkeys(r.joint_names))
    return list(joints)


def _joint_unit(runs: Sequence[RunData], joint: str) -> str:
    """rad, or m for a slide joint (read from the first run's model that has the joint)."""
    from trackctl.sim.robot import joint_units

    for r in runs:
        model = _run_model(r)
        if model is not None and joint in r.joint_names:
            return joint_units(model, [joint])[0]
    return "rad"


#: The task-space error columns compare plots for task-space runs: (column, title, SI unit, symbol).
_TASK_ERRORS = (
    ("ee_error/position", "end effector: position error", "m", "|X_d − x| "),
    ("ee_error/orientation", "end effector: orientation error", "rad", "angle "),
)

_STYLES = ("-", "--", "-.", ":")  # solid, dashed, dash-dot, dotted: runs that coincide stay visible


def write_error_plot(runs: Sequence[RunData], path: Path) -> Path:
    """``compare_error.png``: the tracking error over time, one line per run: for task-space runs (their
    controllers' declared space) the end-effector position and orientation error first, then e = q_d − q
    per joint; each plot scaled into its unit (mm, µrad, ...); one legend under the plots."""
    from matplotlib.figure import Figure

    from trackctl.output.figures import plain_numbers
    from trackctl.output.scale import si_scale

    joints = _union_joints(runs)
    task = [
        (key, title, unit, symbol)
        for key, title, unit, symbol in _TASK_ERRORS
        if any(
            r.space == "task" and key in r.timeseries and np.any(np.isfinite(r.timeseries[key])) for r in runs
        )
    ]
    n = max(len(joints), 1)
    cols = n if n <= 3 else (2 if n == 4 else 3)
    offset = math.ceil(len(task) / cols) * cols if task else 0
    rows = math.ceil((n + offset) / cols)
    fig = Figure(figsize=(5.5 * cols, 3.3 * rows + 1.4), dpi=100, layout="constrained")
    title = (
        "Tracking error: end effector, then e = q_d − q per joint"
        if task
        else "Tracking error e = q_d − q per joint"
    )
    fig.suptitle(title, fontsize=13, fontweight="bold")
    panels = list(task)
    panels += [
        (f"err/{joint}", f"{joint}: tracking error", _joint_unit(runs, joint), "e ") for joint in joints
    ]
    first = None
    handles: dict[str, Any] = {}
    for k, (key, name, unit, symbol) in enumerate(panels):
        ax = fig.add_subplot(
            rows, cols, (k + 1) if k < len(task) else offset + k - len(task) + 1, sharex=first
        )
        first = first or ax
        shown = [r for r in runs if key in r.timeseries]
        factor, scaled = si_scale(
            np.concatenate([np.asarray(r.timeseries[key]) for r in shown]) if shown else [], unit
        )
        for i, r in enumerate(runs):
            if key in r.timeseries:
                (line,) = ax.plot(
                    r.timeseries["time"], np.asarray(r.timeseries[key]) * factor, color=r.hex_color,
                    label=r.label, linestyle=_STYLES[i % 4], linewidth=2.2 if i == 0 else 1.5,
                )  # fmt: skip
                handles.setdefault(r.label, line)
        ax.axhline(0.0, color="black", linewidth=0.6)
        ax.set_title(name, fontsize=10)
        ax.set_xlabel("t [s]")
        ax.set_ylabel(f"{symbol}[{scaled}]")
        ax.grid(True, alpha=0.3)
        ax.tick_params(labelsize=8)
        plain_numbers(ax)
    if handles:  # one legend for all subplots, under them, as many per row as fit the width
        widest = max(len(label) for label in handles)
        fit = max(1, int(fig.get_figwidth() * 72 * 0.9 // (widest * 6.5 + 45)))  # ~6.5 pt a character
        fig.legend(
            list(handles.values()), list(handles), loc="outside lower center", ncols=min(len(handles), fit),
            frameon=False,
        )  # fmt: skip
    fig.savefig(path, dpi=100)
    return path


# ---------------------------------------------------------------- the merged recording


def _run_model(run: RunData) -> Any:
    """The compiled model of the run's resolved scenario (None if it could not be rebuilt)."""
    return run.model


def _playback(run: RunData) -> tuple[Any, np.ndarray]:
    """(model, qpos rows) for the 3D playback: the run's model posed by its q/<joint> columns."""
    import mujoco

    model = _run_model(run)
    n = len(run.timeseries["time"])
    if model is None:
        empty = mujoco.MjModel.from_xml_string("<mujoco/>")
        return empty, np.zeros((n, 0))
    qpos = np.tile(np.asarray(model.qpos0, dtype=np.float64), (n, 1))
    for joint in run.joint_names:
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, joint)
        if jid >= 0 and f"q/{joint}" in run.timeseries:
            qpos[:, model.jnt_qposadr[jid]] = run.timeseries[f"q/{joint}"]
    return model, qpos


def write_merged_recording(runs: Sequence[RunData], path: Path) -> Path:
    """``compare.rrd``: every run under ``/<run>/...`` in one recording, with a comparison blueprint."""
    import rerun as rr

    from trackctl.output.recording import application_id, log_run, task_scales

    rec = rr.RecordingStream(application_id("trackctl-compare"))
    rec.save(path)
    logged = []
    # one display scale for the runs' task-space error, so that their curves overlay
    everything = {
        key: np.concatenate([np.asarray(r.timeseries[key]) for r in runs if key in r.timeseries])
        for key in {k for r in runs for k in r.timeseries if k.startswith("ee_error/")}
    }
    scales = task_scales(everything)
    try:
        rec.send_recording_name("trackctl compare: " + ", ".join(r.label for r in runs))
        for r in runs:
            model, qpos = _playback(r)
            events = []
            if r.metrics.get("status") == "diverged" and r.metrics.get("diverged_at_s") is not None:
                events.append((float(r.metrics["diverged_at_s"]), f"{r.label} diverged"))
            columns = {k: np.asarray(v, dtype=np.float64) for k, v in r.timeseries.items() if k != "time"}
            info = log_run(
                rec,
                model=model,
                times=np.asarray(r.timeseries["time"], dtype=np.float64),
                columns=columns,
                joint_names=r.joint_names,
                qpos=qpos,
                events=events,
                root=f"/{r.name}",
                scales=scales,
            )
            _restyle(rec, r, info.series)
            logged.append(info)
        rec.send_blueprint(_blueprint(runs, logged), make_active=True, make_default=True)
        rec.flush()
    finally:
        rec.disconnect()
    return path


def _restyle(rec: Any, run: RunData, series: Mapping[str, str]) -> None:
    """One colour per run and the run's label in the legends (replaces the per-joint styles)."""
    from trackctl.output.recording import SeriesStyle, log_series_styles

    r, g, b = (int(c + (255 - c) * 0.55) for c in run.color)
    styles: dict[str, SeriesStyle] = {}
    for entity, key in series.items():
        signal = key.partition("/")[0]
        if signal.endswith("_des"):
            styles[entity] = SeriesStyle(f"{signal} {run.label}", (r, g, b), 1.0)
        else:
            styles[entity] = SeriesStyle(run.label, run.color, 1.8)
    log_series_styles(rec, styles)


def _blueprint(runs: Sequence[RunData], logged: Sequence[Any]) -> Any:
    """The runs' arms side by side on top; tabs of per-joint plots overlaying the runs below."""
    import rerun.blueprint as rrb

    from trackctl.output.recording import TIMELINE

    legend = rrb.PlotLegend(corner=rrb.components.Corner2D.RightTop)
    joints = _union_joints(runs)

    def grid(title: str, signals: Sequence[str]) -> Any:
        views = []
        for joint in joints:
            contents = [
                info.joint_path(joint, s)
                for info in logged
                if joint in info.joint_names
                for s in signals
                if info.joint_path(joint, s) in info.series
            ]
            if contents:
                owner = next(info for info in logged if joint in info.joint_names)
                unit = owner.unit(joint, signals[0])
                views.append(
                    rrb.TimeSeriesView(
                        name=f"{joint}: {title} [{unit}]", contents=contents, plot_legend=legend
                    )
                )
        if not views:
            return None
        columns = len(views) if len(views) <= 3 else math.ceil(len(views) / 2)
        return rrb.Grid(*views, grid_columns=columns, name=title)

    task_views = []  # task-space runs: their end-effector errors overlaid, the first tab
    units = logged[0].task_units if logged else {}
    position, angle = units.get("position", "m"), units.get("orientation", "rad")
    titled = (
        ("position_error/norm", f"end effector: |X_d − x| [{position}]"),
        ("orientation_error/angle", f"end effector: orientation error [{angle}]"),
    )
    for part, title in titled:
        contents = [
            f"{info.root}/task/{part}"
            for r, info in zip(runs, logged, strict=True)
            if r.space == "task" and f"{info.root}/task/{part}" in info.series
        ]
        if contents:
            task_views.append(rrb.TimeSeriesView(name=title, contents=contents, plot_legend=legend))
    tabs = [
        rrb.Grid(*task_views, grid_columns=len(task_views), name="task-space error") if task_views else None,
        grid("tracking error", ("err",)),
        grid("q vs q_des", ("q", "q_des")),
        grid("voltage", ("voltage",)),
        grid("current", ("current",)),
    ]
    worlds = [
        rrb.Spatial3DView(name=r.label, origin=f"{info.root}/world", eye_controls=info.eye)
        for r, info in zip(runs, logged, strict=True)
    ]
    plots = [t for t in tabs if t is not None]
    body: list[rrb.Container] = [rrb.Horizontal(*worlds, name="arms")]
    if plots:
        body.append(rrb.Tabs(*plots, name="comparison"))
    return rrb.Blueprint(
        rrb.Vertical(*body, row_shares=[2, 3][: len(body)]),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(timeline=TIMELINE, state="collapsed"),
    )


# ---------------------------------------------------------------- the command


def default_out_dir() -> Path:
    """``runs/compare-<timestamp>/``."""
    return Path("runs") / f"compare-{_dt.datetime.now().strftime('%Y%m%d-%H%M%S')}"


def write_compare(
    runs: Sequence[RunData], out: Path, *, rerun: bool = True
) -> tuple[CompareTable, list[Path]]:
    """Write compare.json, compare.md, compare_error.png (and compare.rrd) into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    table = compare_table(runs)
    files = []
    path = out / "compare.json"
    path.write_text(json.dumps(table.to_json(runs), indent=2, allow_nan=True) + "\n", encoding="utf-8")
    files.append(path)
    path = out / "compare.md"
    path.write_text(table.markdown() + "\n", encoding="utf-8")
    files.append(path)
    files.append(write_error_plot(runs, out / "compare_error.png"))
    if rerun:
        files.append(write_merged_recording(runs, out / "compare.rrd"))
    return table, files


def run_compare(
    directories: Sequence[Path], *, out: Path | None = None, rerun: bool = True, overwrite: bool = False
) -> int:
    """``trackctl compare``: load, tabulate, plot, merge; returns the exit code."""
    if len(directories) < 2:
        raise ConfigError("RUN_DIR", "give at least two run directories to compare")
    runs = load_runs(directories)
    target = out if out is not None else default_out_dir()
    existing = [f for f in OUTPUT_FILES if (target / f).exists()]
    if existing and not overwrite:
        raise ConfigError(
            "--out", f"{target} already holds a comparison ({', '.join(existing)}); pass --overwrite"
        )
    durations = {r.label: float(r.metrics.get("sim_time_s", math.nan)) for r in runs}
    if len({round(d, 9) for d in durations.values()}) > 1:
        listed = ", ".join(f"{label} {d:g} s" for label, d in durations.items())
        print(f"trackctl: warning: the runs last different times ({listed}): their RMS errors average "
              "over different motions", file=sys.stderr)  # fmt: skip
    table, files = write_compare(runs, target, rerun=rerun)
    print(table.text())
    print(f"wrote {', '.join(p.name for p in files)} to {target}")
    return 0
