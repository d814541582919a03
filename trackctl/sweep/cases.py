"""One case of a sweep, or a chunk of them: what a worker runs (any backend, same rows)."""

from __future__ import annotations

import json
import math
import os
import time
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from trackctl.errors import TrackctlWarning
from trackctl.scenario.expect import TIMING, timing_of
from trackctl.sweep.spec import Case


@dataclass(frozen=True)
class Job:
    """What every case of a sweep shares; sent once to each worker."""

    base: Mapping[str, Any]  # base scenario (raw mapping) with ``unset`` applied
    base_source: str
    runs_dir: str | None = None  # --keep-runs: each case writes runs_dir/<case_id>/


# ---------------------------------------------------------------- running one case


def _scalar(value: Any) -> Any:
    if hasattr(value, "item") and callable(value.item):  # numpy scalar
        value = value.item()
    if value is None or isinstance(value, bool | int | float | str):
        return value
    return json.dumps(value, default=str)


def flatten_metrics(metrics: Mapping[str, Any]) -> dict[str, Any]:
    """Scalar metrics as they are, per-joint mappings as ``<metric>/<joint>`` columns."""
    out: dict[str, Any] = {}
    for key, value in metrics.items():
        if key in ("status", TIMING):  # the row's wall_time_s is the whole case's
            continue
        if isinstance(value, Mapping):
            for sub, item in value.items():
                out[f"{key}/{sub}"] = _scalar(item)
        else:
            out[key] = _scalar(value)
    if TIMING in metrics:
        out["real_time_factor"] = _scalar(timing_of(metrics).get("real_time_factor"))
    return out


#: A peak within this relative margin of a limit is within it (a clamped drive sits exactly at its limit).
RATING_TOLERANCE = 1e-6
#: The rating columns of a row, after the metrics (:func:`rating_columns`).
RATING_COLUMNS = ("voltage_rating", "current_rating", "within_rating")


def _peak(values: Any) -> float | None:
    import numpy as np

    array = np.abs(np.asarray(values, dtype=float))
    if not array.size:
        return 0.0
    peak = float(np.max(array))
    return peak if math.isfinite(peak) else None


def rating_columns(
    drives: Sequence[Any], joints: Sequence[str], timeseries: Mapping[str, Any]
) -> dict[str, Any]:
    """Whether a case stayed within its drives' rating, the ratings being the drives' ``voltage_limit``
    [V] and ``current_limit`` [A] (:class:`~trackctl.sim.drive.DriveConfig` has no other; a motor
    ``datasheet``'s nominal voltage becomes its ``voltage_limit``), joint by joint from the run's
    ``voltage/<joint>`` and ``current/<joint>`` time series (what the drive delivered).

    ``voltage_rating`` / ``current_rating``: the lowest limit over the joints, or None when some joint
    has none. ``within_rating``: False if some joint's peak exceeds one of its limits; else None
    (unknown) if some joint has no ``voltage_limit`` (any voltage could be asked of it: a
    ``current_limit`` alone does not bound it) or a peak is not finite; else True. A drive clamps at its
    limits, so a case that saturates is within its rating (``saturated_fraction`` says how often).
    """
    verdicts: list[bool | None] = []
    for joint, drive in zip(joints, drives, strict=True):
        checks = [
            (_peak(timeseries.get(f"{signal}/{joint}", ())), limit)
            for signal, limit in (("voltage", drive.voltage_limit), ("current", drive.current_limit))
            if limit is not None
        ]
        if any(peak is not None and peak > limit * (1 + RATING_TOLERANCE) for peak, limit in checks):
            verdicts.append(False)
        elif drive.voltage_limit is None or any(peak is None for peak, _limit in checks):
            verdicts.append(None)
        else:
            verdicts.append(True)
    volts = [d.voltage_limit for d in drives]
    amps = [d.current_limit for d in drives]
    within = False if False in verdicts else None if None in verdicts or not verdicts else True
    return {
        "voltage_rating": min(volts) if volts and None not in volts else None,
        "current_rating": min(amps) if amps and None not in amps else None,
        "within_rating": within,
    }


def case_row(case: Case) -> dict[str, Any]:
    """The identifying columns of a case's row (metrics are added by :func:`run_case`)."""
    row: dict[str, Any] = {"case_id": case.case_id, "case_index": case.index}
    row.update({k: _scalar(v) for k, v in case.values.items()})
    row.update({"seed": case.seed, "status": "failed", "error": None, "warnings": None, "wall_time_s": 0.0})
    return row


def one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0] if text else ''}".rstrip(": ")


def run_case(job: Job, case: Case) -> dict[str, Any]:
    """Simulate one case; never raises for a failing case (its row says ``failed``)."""
    from trackctl.run import run_scenario
    from trackctl.scenario.schema import apply_overrides, parse_scenario

    row = case_row(case)
    start = time.perf_counter()
    try:
        scenario = parse_scenario(apply_overrides(job.base, case.overrides), job.base_source)
        out = Path(job.runs_dir) / case.case_id if job.runs_dir is not None else None
        with (
            warnings.catch_warnings()
        ):  # a worker prints nothing: the hints go in the row, the driver says them
            warnings.simplefilter("ignore", TrackctlWarning)
            result = run_scenario(scenario, out_dir=out, overwrite=True)
        row["warnings"] = " | ".join(result.warnings) or None
        row["status"] = str(result.metrics["status"])
        row.update(flatten_metrics(result.metrics))
        row.update(rating_columns(result.scenario.drives, result.scenario.joint_names, result.timeseries))
        if row["status"] == "failed":  # the law raised: the run stopped early, its metrics are partial
            row["error"] = result.metrics.get("failure")
    except Exception as exc:  # one case's failure is a row, never an aborted sweep
        row["status"] = "failed"
        row["error"] = one_line(exc)
    row["wall_time_s"] = time.perf_counter() - start
    return row


def warm_up(job: Job) -> None:
    """Import what a case needs (MuJoCo, the base's controller module) outside any case's timing."""
    import trackctl.run  # noqa: F401 - imported for its side effect: the import itself
    from trackctl import plugins

    controller = job.base.get("controller")
    kind = controller.get("type") if isinstance(controller, Mapping) else None
    if isinstance(kind, str):
        base = None if job.base_source == "<dict>" else Path(job.base_source).parent
        try:
            plugins.resolve(kind, base)
        except Exception:  # a case whose controller cannot be imported reports it as its error
            return


def run_chunk(job: Job, cases: Sequence[Case]) -> list[dict[str, Any]]:
    """Simulate several cases in a row (one backend task)."""
    warm_up(job)
    return [run_case(job, case) for case in cases]


def failed_row(case: Case, message: str) -> dict[str, Any]:
    """The row of a case whose worker was lost."""
    row = case_row(case)
    row["error"] = message
    return row


@dataclass(frozen=True)
class Estimate:
    """Cost model of a case from a short pilot run: overhead + steps × seconds per step."""

    overhead_s: float
    step_s: float

    def cost(self, case: Case) -> float:
        """Estimated wall time of ``case`` [s]."""
        return self.overhead_s + case.steps * self.step_s


def pilot_estimate(job: Job, case: Case, duration: float) -> tuple[Estimate, dict[str, Any]]:
    """Time a short run of ``case`` (at most 0.1 s simulated, twice; the faster counts)."""
    from trackctl.run import run_scenario
    from trackctl.scenario.schema import apply_overrides, parse_scenario

    overrides = {**dict(case.overrides), "sim.duration": min(duration, 0.1)}
    timings: list[tuple[float, float, int]] = []
    metrics: dict[str, Any] = {}
    for _ in range(2):
        start = time.perf_counter()
        try:
            scenario = parse_scenario(apply_overrides(job.base, overrides), job.base_source)
            with warnings.catch_warnings():  # a pilot is shortened on purpose: its hints are not the case's
                warnings.simplefilter("ignore", TrackctlWarning)
                result = run_scenario(scenario, out_dir=None)
        except Exception:  # the case itself will report the failure
            return Estimate(0.01, 2e-5), metrics
        metrics = result.metrics
        timings.append(
            (time.perf_counter() - start, float(timing_of(metrics)["wall_time_s"]), int(metrics["sim_steps"]))
        )
    total, loop, steps = min(timings)
    return Estimate(max(total - loop, 0.0), loop / max(steps, 1)), metrics


def plan_chunks(cases: Sequence[Case], estimate: Estimate, workers: int, target_s: float) -> list[list[Case]]:
    """Group consecutive cases into tasks of about ``target_s`` estimated wall time each.

    A task never carries more than a quarter of a worker's share of the work still to be grouped
    (guided self-scheduling), so every worker gets work and the tasks shrink towards the end of the
    sweep, down to one case each: the workers finish within about one case of each other.
    """
    if not cases:
        return []
    costs = [estimate.cost(c) for c in cases]
    remaining = sum(costs)
    chunks: list[list[Case]] = [[]]
    cost = 0.0
    for case, case_cost in zip(cases, costs, strict=True):
        limit = min(target_s, remaining / (4 * max(workers, 1)))
        if chunks[-1] and cost >= limit:
            chunks.append([])
            cost = 0.0
        chunks[-1].append(case)
        cost += case_cost
        remaining -= case_cost
    return chunks


def default_workers() -> int:
    """The CPUs this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)
