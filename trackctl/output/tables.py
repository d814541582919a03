"""Terminal tables: the run summary of ``trackctl run`` and the fixed-width layout ``compare`` shares.

Every table names its quantities as ``metrics.json`` does (``ee_rms_error``, ``rms_error``, ...) and
gives their units (the ``units`` table of ``metrics.json``), so what is printed can be found in the
file and bounded under ``expect:`` by the same name.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

from trackctl.output.metrics import DRIVE_METRICS, JOINT_METRICS, TASK_METRICS
from trackctl.scenario.expect import METRICS, metric_value

if TYPE_CHECKING:
    from trackctl.scenario.expect import ExpectReport

__all__ = ["TASK_METRICS", "expect_table", "fmt", "run_summary", "text_table"]


def fmt(value: Any) -> str:
    """A metric's value for a table: 4 significant digits, scientific below 0.01 and above 1e5."""
    if value is None:
        return "—"
    if isinstance(value, bool | int | str):
        return str(value)
    if isinstance(value, float):
        if value == 0 or not math.isfinite(value):
            return f"{value:g}"
        return f"{value:.4g}" if 1e-2 <= abs(value) < 1e5 else f"{value:.3e}"
    return str(value)


def text_table(header: Sequence[str], rows: Sequence[Sequence[str]], align: str = "") -> str:
    """Fixed-width columns under a rule; ``align``: one ``l`` or ``r`` per column (default: the first
    left, the others right)."""
    cells = [list(header), *[list(r) for r in rows]]
    widths = [max(len(row[c]) for row in cells) for c in range(len(header))]
    align = align or "l" + "r" * (len(header) - 1)

    def line(row: Sequence[str]) -> str:
        parts = [c.ljust(w) if a == "l" else c.rjust(w) for c, w, a in zip(row, widths, align, strict=True)]
        return "  ".join(parts).rstrip()

    return "\n".join([line(cells[0]), "  ".join("-" * w for w in widths), *(line(r) for r in cells[1:])])


def run_summary(metrics: Mapping[str, Any]) -> str:
    """The summary ``trackctl run`` prints: the task-space error first when the controller tracks in task
    space (``metrics["space"]``), the joint errors per joint, the drives, the timing; units from
    ``metrics["units"]``."""
    units: Mapping[str, str] = metrics.get("units") or {}
    space = metrics.get("space", "joint")
    head = (
        f"{metrics['scenario']}  robot {metrics['robot']}  controller {metrics['controller']} "
        f"({space} space)  status {metrics['status']}"
    )
    task = [(k, fmt(metrics[k]), units.get(k, "")) for k in TASK_METRICS if k in metrics]
    title = "end effector (tracked)" if space == "task" else "end effector"
    task_block = text_table([title, "value", "unit"], task, "lrl") if task else ""

    per_joint = metrics.get("rms_error_per_joint") or {}
    joint_rows = []
    for joint in per_joint:
        values = [fmt((metrics.get(f"{k}_per_joint") or {}).get(joint)) for k in JOINT_METRICS]
        joint_rows.append([joint, *values, units.get("rms_error_per_joint", "")])
    joint_rows.append(
        ["all joints", *(fmt(metrics.get(k)) for k in JOINT_METRICS), units.get("rms_error", "")]
    )
    joint_block = text_table(["joint", *JOINT_METRICS, "unit"], joint_rows, "lrrrl")

    drives = "   ".join(
        f"{k} {fmt(metrics[k])}{(' ' + units[k]) if units.get(k) else ''}"
        for k in DRIVE_METRICS
        if k in metrics
    )
    timing = "   ".join(
        f"{key} {fmt(metric_value(metrics, key))}{(' ' + METRICS[key]) if METRICS.get(key) else ''}"
        for key in ("sim_steps", "sim_time_s", "wall_time_s", "real_time_factor")
    )
    blocks = [head]
    blocks += [task_block, joint_block] if space == "task" else [joint_block, task_block]
    blocks += [drives, timing]
    return "\n\n".join(b for b in blocks if b)


def expect_table(report: ExpectReport) -> str:
    """The ``expect:`` bounds of a run: the scenario's key, the bound (with the metric's unit), the
    measured value, pass or FAIL."""
    rows = []
    for r in report.results:
        measured = "not measured" if r.value is None else f"{r.value:.6g}"
        rows.append([r.bound.key, r.describe(), measured, "pass" if r.passed else "FAIL"])
    return text_table(["expect", "bound", "measured", "result"], rows, "llrl")


def step_check_table(metrics: Mapping[str, Any]) -> str:
    """``trackctl run --check-step``: each tracking metric at the step h and h/2, its step-free value
    (Richardson, sample by sample) and the integrator's share of it (``metrics["integration_error"]``)."""
    check = metrics["integration_error"]
    units = metrics.get("units", {})
    h = check["timestep_s"]
    rows = []
    for key, m in check["metrics"].items():
        rows.append([key, fmt(m["value"]), fmt(m["half_step"]), fmt(m["extrapolated"]),
                     f"{100 * m['share']:.1f} %", units.get(key, "")])  # fmt: skip
    head = ["metric", f"at h = {h:g} s", "at h/2", "h → 0", "integrator's error / metric", "unit"]
    text = text_table(head, rows)
    if "half_step_status" in check:
        text += f"\nthe run at h/2 ended {check['half_step_status']}: no estimate"
    worst = max((m["share"] for m in check["metrics"].values()), default=0.0)
    if worst > 0.1:
        text += (
            f"\nthe integrator's error is {100 * worst:.0f} % of a metric's size: a smaller sim.timestep "
            "(same control_period) measures the controller, not the step"
        )
    return text
