"""``expect:``: bounds on a run's metrics, checked after the run (regression tests in a scenario).

A scenario may end with::

    expect:
      rms_error_max: 0.08          # [rad]  rms_error <= 0.08
      final_error_max: 1.0e-3      # [rad]
      peak_voltage_max: 24.0       # [V]
      saturated_fraction_max: 0.1
      sim_steps_min: 6000

Every key is ``<metric>_max`` (the metric must be <= the value) or ``<metric>_min`` (>=), for any
scalar metric of ``metrics.json``: the run's own (:data:`METRICS`) or one the controller declares
(:meth:`trackctl.controller.Controller.metric_units`). Bounds are validated when the scenario is
loaded, those on a controller's metrics when the controller is built (before anything runs): an
unknown metric is rejected with the list of valid ones. ``trackctl run`` prints each
bound with its measured value and exits 4 naming every bound that failed (3, divergence, first).
A metric that is NaN or not measured by a run (``ee_rms_error`` on a robot without an ``ee``
site) fails its bound.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

from trackctl.config import join, require_mapping, to_float
from trackctl.errors import ConfigError, TrackctlError

__all__ = [
    "METRICS",
    "TIMING",
    "Bound",
    "BoundResult",
    "ExpectReport",
    "ExpectationFailed",
    "Expectations",
    "check",
    "check_names",
    "metric_value",
    "parse_expect",
    "register_metric",
    "timing_of",
]

#: Exit code of ``trackctl run`` when a bound fails.
EXIT_EXPECT_FAILED = 4

#: Scalar metrics a bound may name -> unit (errors are [m] rather than [rad] on slide joints).
METRICS: dict[str, str] = {
    "rms_error": "rad",
    "max_abs_error": "rad",
    "final_error": "rad",
    "peak_voltage": "V",
    "peak_current": "A",
    "peak_torque": "N·m",
    "saturated_fraction": "",
    "sim_steps": "",
    "sim_time_s": "s",
    "wall_time_s": "s",
    "real_time_factor": "",
    "ee_rms_error": "m",  # 9.6: task-space error |X_d − x| of the ee site (Cartesian trajectories)
    "ee_max_error": "m",
    "ee_rms_orientation_error": "rad",
    "ik_max_iterations": "",  # 9.6.1: the inverse-kinematics pre-pass of Cartesian trajectories
    "ik_max_position_residual": "m",
    "ik_max_orientation_residual": "rad",
    "ik_min_singular_value": "",
}

#: The section of ``metrics.json`` that measures time on this machine (``wall_time_s``,
#: ``real_time_factor``): the only part that differs between two runs of the same inputs.
TIMING = "timing"


def timing_of(metrics: Mapping[str, Any]) -> Mapping[str, Any]:
    """The timing section of a run's metrics (empty if there is none)."""
    section = metrics.get(TIMING)
    return section if isinstance(section, Mapping) else {}


def metric_value(metrics: Mapping[str, Any], name: str) -> Any:
    """A metric by name, wherever it is: the top level or the timing section (None if absent)."""
    return metrics[name] if name in metrics else timing_of(metrics).get(name)


SUFFIXES = ("_max", "_min")


def register_metric(name: str, unit: str = "") -> None:
    """Declare a scalar metric (added to ``metrics.json`` elsewhere) so that ``expect:`` may bound it."""
    METRICS.setdefault(name, unit)


class ExpectationFailed(TrackctlError):
    """One or more ``expect:`` bounds failed (exit code 4)."""

    exit_code = EXIT_EXPECT_FAILED


@dataclass(frozen=True)
class Bound:
    """One bound: ``metric <= limit`` (``kind == "max"``) or ``metric >= limit`` (``"min"``)."""

    metric: str
    kind: Literal["max", "min"]
    limit: float

    @property
    def key(self) -> str:
        """The ``expect:`` key, e.g. ``rms_error_max``."""
        return f"{self.metric}_{self.kind}"

    def describe(self, unit: str | None = None) -> str:
        """``rms_error <= 0.08 rad`` (with ``unit``, default the metric's registered one, if any)."""
        unit = METRICS.get(self.metric, "") if unit is None else unit
        op = "<=" if self.kind == "max" else ">="
        return f"{self.metric} {op} {self.limit:.6g}{' ' + unit if unit else ''}"


@dataclass(frozen=True)
class Expectations:
    """The ``expect:`` section: bounds in the order written (empty: nothing to check)."""

    bounds: tuple[Bound, ...] = ()

    def __bool__(self) -> bool:
        return bool(self.bounds)

    def to_mapping(self) -> dict[str, float]:
        """The section as written in a scenario (``scenario.resolved.yaml``)."""
        return {b.key: b.limit for b in self.bounds}


@dataclass(frozen=True)
class BoundResult:
    """A bound checked against a run: the measured value (None if not measured) and the verdict."""

    bound: Bound
    value: float | None
    passed: bool
    unit: str | None = None  # the run's unit of the metric (m for a slide's error), if it said

    def describe(self) -> str:
        """The bound with the run's unit: ``final_error <= 0.005 m``."""
        return self.bound.describe(self.unit)


@dataclass(frozen=True)
class ExpectReport:
    """Every bound of a scenario checked against a run."""

    results: tuple[BoundResult, ...]

    @property
    def passed(self) -> bool:
        """True when every bound holds (also when there are none)."""
        return all(r.passed for r in self.results)

    @property
    def failed(self) -> tuple[BoundResult, ...]:
        """The bounds that failed."""
        return tuple(r for r in self.results if not r.passed)

    def failure_message(self) -> str:
        """One line naming every failed bound with its measured value."""
        parts = []
        for r in self.failed:
            measured = "not measured" if r.value is None else f"{r.bound.metric} = {r.value:.6g}"
            parts.append(f"{r.bound.key} ({measured}; expected {r.describe()})")
        n = len(parts)
        return f"{n} expectation{'s' if n != 1 else ''} failed: " + ", ".join(parts)


def parse_expect(raw: object, path: str = "expect") -> Expectations:
    """Validate the ``expect:`` mapping: ``<metric>_max`` / ``<metric>_min`` keys, finite numbers. A
    metric that is not the run's own is left for :func:`check_names` (the controller's)."""
    mapping = require_mapping(raw, path)
    bounds: list[Bound] = []
    for key, value in mapping.items():
        field = join(path, key)
        metric, kind = _split_key(key, field)
        bounds.append(Bound(metric, kind, to_float(value, field)))
    limits = {(b.metric, b.kind): b.limit for b in bounds}
    for metric in {b.metric for b in bounds}:
        lo, hi = limits.get((metric, "min")), limits.get((metric, "max"))
        if lo is not None and hi is not None and lo > hi:
            raise ConfigError(
                join(path, f"{metric}_min"), f"{lo:g} is above {metric}_max ({hi:g}): no value can pass"
            )
    return Expectations(tuple(bounds))


def check_names(expectations: Expectations, declared: Mapping[str, str], path: str = "expect") -> None:
    """ConfigError naming the first bound on a metric that is neither the run's own nor among the
    ``declared`` ones (a controller's :meth:`~trackctl.controller.Controller.metric_units`)."""
    for bound in expectations.bounds:
        if bound.metric not in METRICS and bound.metric not in declared:
            valid = ", ".join([*METRICS, *declared])
            raise ConfigError(
                join(path, bound.key), f"unknown metric {bound.metric!r}; valid metrics: {valid}"
            )


def _split_key(key: str, field: str) -> tuple[str, Literal["max", "min"]]:
    """``rms_error_max`` -> (``rms_error``, ``max``), or a ConfigError (a malformed key)."""
    for suffix in SUFFIXES:
        if key.endswith(suffix) and len(key) > len(suffix):
            return key.removesuffix(suffix), "max" if suffix == "_max" else "min"
    raise ConfigError(
        field, f"expected <metric>_max or <metric>_min with a metric among: {', '.join(METRICS)}"
    )


def _scalar(value: Any) -> float | None:
    """A metric value as a float, or None if it is missing or not a number."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    return float(value)


def check(expectations: Expectations, metrics: Mapping[str, Any]) -> ExpectReport:
    """Check every bound against ``metrics`` (a run's ``metrics.json``); NaN or missing fails."""
    results = []
    units = metrics.get("units")
    for bound in expectations.bounds:
        value = _scalar(metric_value(metrics, bound.metric))
        unit = units.get(bound.metric) if isinstance(units, Mapping) else None
        if value is None or math.isnan(value):
            passed = False
        elif bound.kind == "max":
            passed = value <= bound.limit
        else:
            passed = value >= bound.limit
        results.append(BoundResult(bound, value, passed, unit))
    return ExpectReport(tuple(results))
