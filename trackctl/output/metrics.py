"""Run metrics computed from the logged time series, and their units.

``metrics.json`` holds the joint-space metrics (``rms_error`` ... [rad], [m] on slides) and, where the
robot has an ``ee`` site, the task-space ones (``ee_rms_error`` ... [m], [rad]), whatever the
controller's space; ``space`` says which one the controller tracks and ``units`` gives the unit of
every numeric metric (:func:`units_table`). What measures the machine rather than the physics,
``wall_time_s`` and ``real_time_factor``, is in its own section, ``timing`` (:func:`timing_section`):
identical inputs give identical metrics outside it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from trackctl.scenario.expect import METRICS
from trackctl.scenario.rotation import orientation_error_angle
from trackctl.sim.drive import DriveConfig
from trackctl.sim.loop import Log
from trackctl.sim.robot import combined_unit


def timing_section(sim_time_s: float, wall_time_s: float) -> dict[str, float]:
    """``metrics["timing"]``: the loop's wall time [s] and the real-time factor (simulated / wall time)."""
    factor = sim_time_s / wall_time_s if wall_time_s > 0 else float("inf")
    return {"wall_time_s": wall_time_s, "real_time_factor": factor}


def saturation_mask(log: Log, drives: Sequence[DriveConfig]) -> np.ndarray:
    """(rows, joints) True where a drive sits at its voltage or current limit."""
    mask = np.zeros_like(log.voltage, dtype=bool)
    for j, drive in enumerate(drives):
        if drive.voltage_limit is not None:
            mask[:, j] |= np.abs(log.voltage[:, j]) >= drive.voltage_limit * (1 - 1e-9)
        if drive.current_limit is not None:
            mask[:, j] |= np.abs(log.current[:, j]) >= drive.current_limit * (1 - 1e-9)
    return mask


def compute_metrics(log: Log, joint_names: Sequence[str], drives: Sequence[DriveConfig]) -> dict[str, Any]:
    """Tracking and drive metrics: errors in [rad] ([m] for slides), peaks in [V], [A], [N·m]."""
    metrics = MetricsAccumulator(joint_names, drives)
    metrics.add(log)
    return metrics.result()


class MetricsAccumulator:
    """The metrics of :func:`compute_metrics` over a log given block by block, in order (a streamed
    run, :mod:`trackctl.output.stream`): sums of squares, maxima and the last row, never the rows."""

    def __init__(self, joint_names: Sequence[str], drives: Sequence[DriveConfig]) -> None:
        self.joint_names, self.drives = tuple(joint_names), tuple(drives)
        nj = len(self.joint_names)
        self.rows = 0
        self.square = np.zeros(nj)  # Σ e² per joint
        self.max_abs = np.zeros(nj)
        self.final = np.full(nj, np.nan)
        self.peaks = np.zeros(3)  # |U|, |i|, |τ|
        self.saturated = 0
        self.task: list[float] | None = None  # Σ |ΔX|², max |ΔX|, Σ angle², rows

    def add(self, log: Log) -> None:
        """One more block of the log."""
        if not log.rows:
            return
        err = log.q_des - log.q
        self.rows += log.rows
        self.square += np.sum(np.square(err), axis=0)
        np.maximum(self.max_abs, np.max(np.abs(err), axis=0), out=self.max_abs)
        self.final = err[-1].copy()
        for k, signal in enumerate((log.voltage, log.current, log.torque)):
            self.peaks[k] = max(self.peaks[k], float(np.max(np.abs(signal))))
        self.saturated += int(np.count_nonzero(saturation_mask(log, self.drives)))
        errors = ee_errors(log)
        if errors is not None:  # 9.6: task-space tracking of the ee site
            position, orientation = errors
            task = self.task if self.task is not None else [0.0, 0.0, 0.0, 0.0]
            task[0] += float(np.sum(np.square(position)))
            task[1] = max(task[1], float(np.max(position)))
            task[2] += float(np.sum(np.square(orientation)))
            task[3] += len(position)
            self.task = task

    def result(self) -> dict[str, Any]:
        """The metrics of the blocks added so far (NaN errors and zero peaks before any row)."""
        names, n = self.joint_names, self.rows
        nan = float("nan")
        per_joint = {name: float(np.sqrt(self.square[j] / n)) if n else nan for j, name in enumerate(names)}
        max_abs = {name: float(self.max_abs[j]) if n else nan for j, name in enumerate(names)}
        metrics: dict[str, Any] = {
            "rms_error": float(np.sqrt(np.sum(self.square) / (n * len(names)))) if n and names else nan,
            "rms_error_per_joint": per_joint,
            "max_abs_error": float(np.max(self.max_abs)) if n and names else nan,
            "max_abs_error_per_joint": max_abs,
            "final_error": float(np.max(np.abs(self.final))) if names else nan,
            "final_error_per_joint": {name: float(self.final[j]) for j, name in enumerate(names)},
            "peak_voltage": float(self.peaks[0]),
            "peak_current": float(self.peaks[1]),
            "peak_torque": float(self.peaks[2]),
            "saturated_fraction": self.saturated / (n * len(names)) if n and names else 0.0,
        }
        if self.task is not None:
            square, peak, angle, rows = self.task
            metrics["ee_rms_error"] = float(np.sqrt(square / rows))
            metrics["ee_max_error"] = peak
            metrics["ee_rms_orientation_error"] = float(np.sqrt(angle / rows))
        return metrics


def ee_errors(log: Log) -> tuple[np.ndarray, np.ndarray] | None:
    """Per row: |X_d − x| [m] and the angle of q_d⁻¹ q [rad] of the ``ee`` site; None without ee reference."""
    if log.ee is None or log.ee_des is None:
        return None
    position = np.linalg.norm(log.ee_des - log.ee, axis=1)
    if log.ee_quat is None or log.ee_quat_des is None:
        return position, np.full(len(position), np.nan)
    return position, orientation_error_angle(log.ee_quat_des, log.ee_quat)


#: The task-space error metrics (where the robot has an ``ee`` site), in the order shown.
TASK_METRICS = ("ee_rms_error", "ee_max_error", "ee_rms_orientation_error")
#: The joint-space error metrics (per joint under ``<name>_per_joint``), in the order shown.
JOINT_METRICS = ("rms_error", "max_abs_error", "final_error")
#: The drives' peaks and saturation.
DRIVE_METRICS = ("peak_voltage", "peak_current", "peak_torque", "saturated_fraction")


def units_table(
    metrics: Mapping[str, Any], joint_units: Sequence[str], declared: Mapping[str, str]
) -> dict[str, str]:
    """The unit of every numeric entry of ``metrics`` (``""``: dimensionless): the run's own
    (:data:`trackctl.scenario.expect.METRICS`; joint errors in ``joint_units``, rad or m per joint) and
    those the controller and the hooks declare (``declared``). Per-joint mappings get one unit
    (:func:`~trackctl.sim.robot.combined_unit`)."""
    errors = combined_unit(joint_units)
    out: dict[str, str] = {}
    for key, value in metrics.items():
        numeric = isinstance(value, int | float) and not isinstance(value, bool)
        if not (numeric or isinstance(value, Mapping)):
            continue
        base = key.removesuffix("_per_joint")
        if base in JOINT_METRICS:
            out[key] = errors
        elif base in METRICS:
            out[key] = METRICS[base]
        elif key in declared:
            out[key] = declared[key]
    return out


def timeseries_columns(log: Log, joint_names: Sequence[str]) -> dict[str, np.ndarray]:
    """The ``timeseries.parquet`` columns: time, per-joint signals, ee position, the task-space error."""
    cols: dict[str, np.ndarray] = {"time": log.time}
    err = log.q_des - log.q
    for j, name in enumerate(joint_names):
        cols[f"q/{name}"] = log.q[:, j]
        cols[f"q_des/{name}"] = log.q_des[:, j]
        cols[f"dq/{name}"] = log.dq[:, j]
        cols[f"dq_des/{name}"] = log.dq_des[:, j]
        cols[f"err/{name}"] = err[:, j]
        cols[f"torque/{name}"] = log.torque[:, j]
        cols[f"voltage/{name}"] = log.voltage[:, j]
        cols[f"current/{name}"] = log.current[:, j]
    if log.ee is not None:
        for a, axis in enumerate("xyz"):
            cols[f"ee/{axis}"] = log.ee[:, a]
    if log.ee_des is not None:
        for a, axis in enumerate("xyz"):
            cols[f"ee_des/{axis}"] = log.ee_des[:, a]
    errors = ee_errors(log)
    if errors is not None:
        cols["ee_error/position"], cols["ee_error/orientation"] = errors
        assert log.ee is not None and log.ee_des is not None
        for a, axis in enumerate("xyz"):  # X_d − x per axis [m]
            cols[f"ee_error/{axis}"] = log.ee_des[:, a] - log.ee[:, a]
    return cols
