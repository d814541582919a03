"""Run a scenario: the one path shared by the CLI, notebooks and tests.

scenario → :func:`build_simulation` (plant, controller, hooks) → :meth:`Simulation.run` (the loop)
→ metrics, time series and the files of :func:`write_outputs`.

>>> from trackctl import run_scenario
>>> result = run_scenario("single_joint_step", overrides={"controller.kp": 50}, out_dir=None)
>>> result.metrics["rms_error"]            # doctest: +SKIP
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import json
import math
import sys
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from trackctl import plugins
from trackctl.chapter.lyapunov import make_monitors
from trackctl.controller import Controller, Plant
from trackctl.errors import TrackctlWarning, in_file
from trackctl.output.metrics import compute_metrics, timeseries_columns, timing_section, units_table
from trackctl.output.rundir import RunDirectory
from trackctl.output.stream import OVERVIEW_ROWS, RunFiles, body_poses
from trackctl.scenario.build import build_robot, compile_robot
from trackctl.scenario.expect import TIMING, ExpectReport
from trackctl.scenario.expect import check as check_expectations
from trackctl.scenario.expect import check_names as check_metric_names
from trackctl.scenario.hints import reference_hints, reference_range_violations
from trackctl.scenario.schema import Scenario, dump_yaml, load_scenario
from trackctl.sim.log import BLOCK_TICKS, Thinned
from trackctl.sim.loop import Outcome, Simulation
from trackctl.sim.robot import Robot
from trackctl.sim.robot import joint_units as robot_joint_units

if TYPE_CHECKING:
    from trackctl.output.live import LiveSpec, LiveView


@dataclass
class RunResult:
    """What a run produced: metrics, the time series (column -> array) and where files went."""

    scenario: Scenario
    metrics: dict[str, Any]
    timeseries: dict[str, np.ndarray]
    outcome: Outcome
    robot: Robot
    controller: Controller
    out_dir: Path | None = None
    files: list[Path] = field(default_factory=list)
    resolved_controller: dict[str, Any] = field(default_factory=dict)  # the resolved ``controller:``
    warnings: list[str] = field(default_factory=list)  # hints about the reference (TrackctlWarning)
    view: LiveView | None = None  # ``live`` in web mode: still serving the run (LiveView.hold, .close)
    stream: RunFiles | None = None  # the table and recording written as it ran, closed by write_outputs

    @property
    def ok(self) -> bool:
        """True unless the simulation diverged or the controller raised."""
        return self.metrics["status"] == "ok"

    def check_expectations(self) -> ExpectReport:
        """The scenario's ``expect:`` bounds checked against this run's metrics (trackctl.scenario.expect)."""
        return check_expectations(self.scenario.expect, self.metrics)


def make_controller(scenario: Scenario, robot: Robot, q0: np.ndarray | None = None) -> Controller:
    """The scenario's controller, found by its ``controller.type`` (:mod:`trackctl.plugins`), its
    parameters parsed and configured on the compiled plant (read-only: no live data yet)."""
    cls = plugins.resolve(scenario.controller.type, scenario.base_dir)
    plant = Plant(
        model=robot.model,
        spec=robot.spec,
        joint_names=robot.joint_names,
        joint_dofs=robot.dof_adr,
        qpos_adr=robot.qpos_adr,
        drives=robot.drives,
        control_period=scenario.sim.substeps * scenario.sim.timestep,
        q0=scenario.trajectory.initial() if q0 is None else q0,
        ee_site=robot.ee_site,
        base_dir=scenario.base_dir,
    )
    controller = plugins.build(cls, scenario.controller.params, plant)
    check_metric_names(scenario.expect, controller.metric_units())  # bounds on the controller's metrics
    return controller


def default_out_dir(name: str) -> Path:
    """``runs/<name>-<timestamp>/`` under the working directory."""
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    return Path("runs") / f"{name}-{stamp}"


#: The files' size per control tick [bytes]: the table's (8 signals of 8 bytes per joint and the ee
#: columns, before compression) and the recording's (per joint: its signals and a body's pose; measured
#: 1.09 kB a tick for the UR5), beyond the recording's fixed part (the arm's meshes).
TABLE_BYTES_FIXED, TABLE_BYTES_PER_JOINT, RECORDING_BYTES_PER_JOINT = 100, 70, 190
#: A recording larger than this [bytes] is announced before the run, with ``output.record_every``.
LARGE_RECORDING = 500e6


def recording_estimate(scenario: Scenario) -> int:
    """About how many bytes ``recording.rrd`` takes (every ``output.record_every``-th tick)."""
    ticks = scenario.sim.duration / scenario.sim.control_period / scenario.output.record_every
    return int(ticks * RECORDING_BYTES_PER_JOINT * len(scenario.joint_names))


def output_estimate(scenario: Scenario, recording: bool = True) -> int:
    """About how many bytes a run's files take (checked against the free space before simulating)."""
    ticks = scenario.sim.duration / scenario.sim.control_period
    table = ticks * (TABLE_BYTES_FIXED + TABLE_BYTES_PER_JOINT * len(scenario.joint_names))
    recorded = recording_estimate(scenario) if recording else 0
    return int(table if scenario.output.timeseries else 0) + recorded


def build_simulation(scenario: Scenario, *, block_ticks: int = BLOCK_TICKS) -> Simulation:
    """The scenario's compiled plant at its initial state, its controller (configured, then its spec
    edit compiled), the disturbances and analysis monitors, in a :class:`Simulation` ready to ``run``
    (what :func:`run_scenario` runs). ``block_ticks``: the ticks of a block of the reference and the law
    (:class:`~trackctl.sim.loop.Simulation`; smaller only to test the blocks' seams)."""
    with in_file(scenario.file):
        robot = build_robot(scenario)
        q0 = scenario.trajectory.initial()
        controller = make_controller(scenario, robot, q0)
        if controller.edit_spec(robot.spec):  # engine-side setup: the plant is compiled again
            robot = compile_robot(robot.spec, scenario)
    data = mujoco.MjData(robot.model)
    data.qpos[robot.qpos_adr] = q0
    mujoco.mj_forward(robot.model, data)
    monitors = make_monitors(scenario.analysis, robot, controller)
    return Simulation(
        robot,
        controller,
        scenario.trajectory,
        control_period=scenario.sim.control_period,
        duration=scenario.sim.duration,
        data=data,
        hooks=(*scenario.disturbances, *monitors),
        block_ticks=block_ticks,
    )


#: The tracking metrics whose integrator share :func:`integration_error` estimates.
STEP_CHECKED = ("rms_error", "max_abs_error", "ee_rms_error", "ee_max_error")


def _errors(columns: Mapping[str, np.ndarray], joints: Sequence[str]) -> dict[str, np.ndarray]:
    """The error signals behind :data:`STEP_CHECKED`: joints (N, n) [rad or m], ee position (N, 3) [m]."""
    out = {"joint": np.stack([columns[f"q_des/{j}"] - columns[f"q/{j}"] for j in joints], axis=1)}
    keys = [f"{p}/{a}" for p in ("ee", "ee_des") for a in "xyz"]
    if all(k in columns for k in keys):
        out["ee"] = np.stack([columns[f"ee_des/{a}"] - columns[f"ee/{a}"] for a in "xyz"], axis=1)
    return out


def integration_error(scenario: Scenario, columns: Mapping[str, np.ndarray]) -> dict[str, Any]:
    """How much of a run's tracking error is MuJoCo's integrator's, not the controller's.

    The scenario runs again at half the physics step h, with the same control period (so the controller
    and its sampling are unchanged) and so on the same control ticks. MuJoCo's integrators (Euler,
    implicit, implicitfast: the ones the split step mj_step1 → law → mj_step2 allows) are first order in
    h, so at every tick e(h) ≈ e* + h c(t), and (Richardson, sample by sample) e* ≈ 2 e(h/2) − e(h) is
    the step-free error and e(h) − e* = 2 (e(h) − e(h/2)) the integrator's. Returned per metric of
    :data:`STEP_CHECKED` the run has: ``value`` (at h), ``half_step``, ``extrapolated`` (of e*) and
    ``share`` = the metric of the integrator's error signal / the metric at h [-] (> 0.1: the step is
    too coarse for what is measured; the parts add like vectors, so the shares of two comparable parts
    need not sum to 1). ``columns``: the run's time series at h.
    """
    sim = scenario.sim
    half = dataclasses.replace(scenario, sim=dataclasses.replace(sim, timestep=sim.timestep / 2.0))
    simulation = build_simulation(half)
    outcome = simulation.run(sink=Thinned(OVERVIEW_ROWS))  # a long run: on the overview's ticks
    joints = simulation.robot.joint_names
    fine = timeseries_columns(outcome.log, joints)
    out: dict[str, Any] = {"timestep_s": sim.timestep, "metrics": {}}
    if outcome.status != "ok":
        out["half_step_status"] = outcome.status
        return out
    # the ticks both runs kept (all of them, unless the run is longer than the overview)
    period = simulation.control_period
    _, here, there = np.intersect1d(
        np.rint(np.asarray(columns["time"]) / period), np.rint(fine["time"] / period), return_indices=True
    )
    columns = {k: np.asarray(v)[here] for k, v in columns.items()}
    fine = {k: v[there] for k, v in fine.items()}
    coarse_e, fine_e = _errors(columns, joints), _errors(fine, joints)
    pairs = (("joint", ("rms_error", "max_abs_error")), ("ee", ("ee_rms_error", "ee_max_error")))
    for kind, (rms_key, max_key) in pairs:
        if kind not in coarse_e or kind not in fine_e or coarse_e[kind].shape != fine_e[kind].shape:
            continue
        e_h, e_half = coarse_e[kind], fine_e[kind]
        e_star, e_int = 2.0 * e_half - e_h, 2.0 * (e_h - e_half)
        # joints: over all joints and samples; ee: the position error's norm per sample
        size = (lambda e: np.abs(e)) if kind == "joint" else (lambda e: np.linalg.norm(e, axis=1))
        for key, reduce in ((rms_key, _rms_of), (max_key, _max_of)):
            value = reduce(size(e_h))
            out["metrics"][key] = {
                "value": value,
                "half_step": reduce(size(e_half)),
                "extrapolated": reduce(size(e_star)),
                "share": reduce(size(e_int)) / value if value > 0 else 0.0,
            }
    return out


def _rms_of(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if x.size else math.nan


def _max_of(x: np.ndarray) -> float:
    return float(np.max(x)) if x.size else math.nan


def run_scenario(
    source: str | Path | Mapping[str, Any] | Scenario,
    overrides: Mapping[str, Any] | None = None,
    *,
    out_dir: str | Path | None = None,
    rerun: bool | None = None,
    overwrite: bool = False,
    progress: Callable[[float], None] | None = None,
    step: Callable[[str], None] | None = None,
    live: LiveSpec | None = None,
    check_step: bool = False,
) -> RunResult:
    """Validate, simulate and (if ``out_dir``) write a scenario's outputs.

    ``source``: a scenario path, a shipped scenario name, a raw mapping or a loaded
    :class:`Scenario`; ``overrides``: dotted paths -> values (as ``--set``);
    ``rerun``: write the recording (default: the scenario's ``output.rerun``);
    ``progress``: called with the fraction of the loop done; ``step``: called with the name of each
    step before and after the loop (``building the model``, ``writing recording.rrd`` ...); ``live``:
    stream the run to a viewer while it is computed (:mod:`trackctl.output.live`); ``check_step``: also
    estimate the integrator's share of the tracking metrics (:func:`integration_error`, a second run
    at half the step) into ``metrics["integration_error"]``.
    A diverged run returns normally with ``metrics["status"] == "diverged"``.
    """
    step = step or _no_step
    scenario = source if isinstance(source, Scenario) else load_scenario(source, overrides)
    out = Path(out_dir) if out_dir is not None else None
    record = scenario.output.rerun if rerun is None else rerun
    directory = None
    if out is not None:  # checked, locked and cleared before anything is simulated
        estimate = output_estimate(scenario, record)
        directory = RunDirectory(out, overwrite=overwrite, estimate_bytes=estimate)
        directory.claim()
        size = recording_estimate(scenario)
        if record and size > LARGE_RECORDING:
            every = scenario.output.record_every * math.ceil(size / (LARGE_RECORDING / 5))
            warnings.warn(
                f"recording.rrd will take about {size / 1e6:.0f} MB ({scenario.sim.duration:g} s, every "
                f"{scenario.output.record_every} tick(s)): output.record_every: {every} (--set) logs every "
                f"{every}th tick, --no-rerun none; the table and the metrics keep every tick",
                TrackctlWarning,
                stacklevel=2,
            )
    try:
        result = _run(scenario, progress, step, out, live, check_step, directory, record)
    except BaseException:
        if directory is not None:  # found before anything was written: leave no empty run directory
            directory.release(abandon=True)
        raise
    try:
        if directory is not None:
            write_outputs(result, rerun=record, step=step, directory=directory)
    finally:
        if directory is not None:
            directory.release()
    return result


def _run(
    scenario: Scenario,
    progress: Callable[[float], None] | None,
    step: Callable[[str], None],
    out: Path | None,
    live: LiveSpec | None,
    check_step: bool,
    directory: RunDirectory | None = None,
    record: bool = False,
) -> RunResult:
    """Build, simulate and measure (the body of :func:`run_scenario` between the directory's claim and
    the last files); with ``directory``, the table and (``record``) the recording are written as the
    loop goes (:class:`~trackctl.output.stream.RunFiles`)."""
    step(f"building {Path(scenario.robot.model).name} and the reference")
    sim = build_simulation(scenario)
    # every body's pose in the log for what draws them (the recording, a live view) and for an
    # in-memory result; a run that writes its files without the recording logs the ee site's body only
    sim.log_bodies = record or live is not None or directory is None
    robot, controller = sim.robot, sim.controller
    violations = reference_range_violations(robot.model, robot.joint_names, sim.reference)
    with in_file(scenario.file):
        hints = reference_hints(scenario.trajectory.end_time, sim.n_ticks * sim.control_period,
                                violations, scenario.sim.joint_range)  # fmt: skip
    for hint in hints:
        warnings.warn(hint, TrackctlWarning, stacklevel=2)
    view = None
    if live is not None:
        from trackctl.output.live import LiveView

        step("starting the viewer")
        view = LiveView(sim, scenario.name, live, space=controller.space)
        view.open()
    try:
        result = _simulate(scenario, sim, progress, step, hints, out, view, directory, record)
    finally:
        if view is not None and (view.spec.mode != "web" or sys.exc_info()[0] is not None):
            view.close()  # a web view keeps serving the finished run until the caller closes it
    if check_step and result.ok:
        step("checking the step: the run at half the timestep")
        with in_file(scenario.file):
            result.metrics["integration_error"] = integration_error(scenario, result.timeseries)
    return result


def _simulate(
    scenario: Scenario,
    sim: Simulation,
    progress: Callable[[float], None] | None,
    step: Callable[[str], None],
    hints: list[str],
    out: Path | None,
    view: LiveView | None,
    directory: RunDirectory | None = None,
    record: bool = False,
) -> RunResult:
    """The loop and what is computed from it: metrics, columns, the live view's last rows; with
    ``directory``, the files as the loop goes (a run with hooks: after it)."""
    robot, controller = sim.robot, sim.controller
    files = None
    if directory is not None:
        files = RunFiles(directory, robot, name=scenario.name, table=scenario.output.timeseries,
                         recording=record, space=controller.space,
                         record_every=scenario.output.record_every)  # fmt: skip
        files.open()
    try:
        result = _measure(scenario, sim, progress, step, hints, out, view, files)
    except BaseException as exc:
        if files is not None:
            files.abort(exc)  # an OSError: the one-line error naming the file
        raise
    return result


def _measure(
    scenario: Scenario,
    sim: Simulation,
    progress: Callable[[float], None] | None,
    step: Callable[[str], None],
    hints: list[str],
    out: Path | None,
    view: LiveView | None,
    files: RunFiles | None,
) -> RunResult:
    robot, controller = sim.robot, sim.controller
    # the hooks' columns and metrics come at the end, over the whole run: such a run is written after it
    streamed = files is not None and not sim.hooks
    step("simulating" if not streamed else "simulating and writing the files")
    outcome = sim.run(progress, watch=view.watch if view is not None else None,
                      sink=files if streamed else None)  # fmt: skip
    step("computing the metrics")
    log, ticks = outcome.log, outcome.sim_steps // sim.substeps
    # the controller's own answers after the run: a plug-in failing here fails the run, nothing is lost
    extra = _ask(outcome, "metrics", controller.metrics, {})
    section = {"type": plugins.absolute(scenario.controller.type, scenario.base_dir)}
    section.update(_ask(outcome, "describe", controller.describe, dict(scenario.controller.params)))
    metrics: dict[str, Any] = {
        "scenario": scenario.name,
        "robot": robot.name,
        "controller": scenario.controller.type,
        "space": controller.space,
        "status": outcome.status,
    }
    if streamed:
        assert files is not None
        metrics.update(files.summary())  # of every tick: the log is the overview (RunFiles)
    else:
        metrics.update(compute_metrics(log, robot.joint_names, robot.drives))
    metrics.update(sim.extra_metrics(ticks))  # loop hooks, e.g. lyapunov_nonincreasing (9.7)
    metrics.update(sim.reference_metrics)  # notes on the 9.6.1 conversion, e.g. ik_max_position_residual
    metrics.update(extra)  # the controller's own, e.g. singular_fraction
    sim_time = outcome.sim_steps * robot.model.opt.timestep
    metrics.update({"sim_steps": outcome.sim_steps, "sim_time_s": sim_time})
    if outcome.interrupted_time is not None:
        metrics["interrupted_at_s"] = outcome.interrupted_time
    elif outcome.failure:
        metrics["failed_at_s"] = outcome.failed_time
        who = f"controller {scenario.controller.type!r}" if outcome.failed_in == "controller" else "a hook"
        metrics["failure"] = f"{who} raised: {outcome.failure}"
    elif outcome.diverged:
        metrics["diverged_at_s"] = outcome.diverged_time
        metrics["diverged_joint"] = outcome.diverged_joint
        metrics["diverged_reason"] = outcome.reason
    joint_units = robot_joint_units(robot.model, robot.joint_names)
    declared = {
        "failed_at_s": "s",
        "diverged_at_s": "s",
        "interrupted_at_s": "s",
        **controller.metric_units(),
    }
    metrics["units"] = units_table(metrics, joint_units, declared)  # the unit of every numeric metric
    metrics[TIMING] = timing_section(sim_time, outcome.wall_time_s)  # the only part that varies
    columns = timeseries_columns(log, robot.joint_names)
    columns.update(sim.extra_columns(ticks))  # disturbance/<joint>, q_meas/<joint>, lyapunov/V, ...
    if files is not None and not streamed:  # the whole run as one block
        step("writing the files")
        files.write(columns, log.qpos, body_poses(log))
    if view is not None:  # the rest of the run, and what only the end knows (the whole ee path)
        view.finish(columns, log.qpos)
    return RunResult(
        scenario,
        metrics,
        columns,
        outcome,
        robot,
        controller,
        out,
        resolved_controller=section,
        warnings=hints,
        view=view if view is not None and view.spec.mode == "web" and view.rec is not None else None,
        stream=files,
    )


def _no_step(name: str) -> None:
    """The default ``step`` callback: nothing to show."""


def _ask(
    outcome: Outcome, name: str, question: Callable[[], dict[str, Any]], fallback: dict[str, Any]
) -> dict[str, Any]:
    """``question()`` (a controller's ``metrics`` or ``describe``); if it raises, the run is failed
    (unless it already was) and ``fallback`` answers."""
    try:
        return dict(question())
    except Exception as exc:
        if not outcome.failure:
            text = str(exc).strip().splitlines()
            outcome.failure = f"{type(exc).__name__} in {name}(): {text[0] if text else ''}"
            outcome.failed_in = "controller"
            outcome.failed_time = float(outcome.log.time[-1]) if outcome.log.rows else 0.0
        return fallback


def resolved_mapping(result: RunResult) -> dict[str, Any]:
    """The scenario with every default filled in, the controller's resolved gains included (a plug-in
    file named by its absolute path, so that the run directory runs again)."""
    mapping = result.scenario.to_mapping()
    mapping["controller"] = dict(result.resolved_controller)
    return mapping


def write_outputs(
    result: RunResult,
    *,
    rerun: bool,
    step: Callable[[str], None] = _no_step,
    directory: RunDirectory | None = None,
) -> None:
    """Write scenario.resolved.yaml, timeseries.parquet, recording.rrd and, last, metrics.json, each under a
    temporary name renamed when complete (``directory``: the claimed run directory, else it is claimed
    here). A result of :func:`run_scenario` with ``out_dir`` had its table and recording written as it
    ran (``result.stream``): they are finished here; otherwise they are written now."""
    out = result.out_dir
    if out is None:
        raise ValueError("write_outputs needs a result with out_dir set")
    if directory is None:
        with RunDirectory(out, overwrite=True) as claimed:
            write_outputs(result, rerun=rerun, step=step, directory=claimed)
        return
    files = []
    path = out / "scenario.resolved.yaml"
    with directory.write(path.name) as part:
        part.write_text(dump_yaml(resolved_mapping(result)), encoding="utf-8")
    files.append(path)
    stream = result.stream
    if stream is None:  # a result simulated without its directory: the files from its columns
        stream = RunFiles(directory, result.robot, name=result.scenario.name,
                          table=result.scenario.output.timeseries, recording=rerun,
                          space=result.controller.space,
                          record_every=result.scenario.output.record_every)  # fmt: skip
        stream.open()
        try:
            stream.write(result.timeseries, result.outcome.log.qpos, body_poses(result.outcome.log))
        except BaseException as exc:
            stream.abort(exc)
            raise
    events = []
    if result.outcome.status != "ok":
        o = result.outcome
        events.append(
            (float((o.failed_time if o.failure else o.diverged_time) or 0.0), divergence_message(result))
        )
    step("finishing the files")
    files += stream.close(events)
    result.stream = None
    path = out / "metrics.json"
    with directory.write(path.name) as part:  # last: it marks the run complete
        part.write_text(
            json.dumps(result.metrics, indent=2, allow_nan=True, ensure_ascii=False) + "\n", encoding="utf-8"
        )
    files.append(path)
    result.files = files


def divergence_message(result: RunResult) -> str:
    """One line: how the run stopped early (diverged: when and which joint; a law raised: when, what)."""
    o = result.outcome
    if o.interrupted_time is not None:
        return f"interrupted at t = {o.interrupted_time:.4f} s"
    if o.failure:
        failure = result.metrics["failure"]
        return f"controller.type: {failure} at t = {o.failed_time:.4f} s; the run stopped there"
    return f"simulation diverged at t = {o.diverged_time:.4f} s, joint {o.diverged_joint}: {o.reason}"
