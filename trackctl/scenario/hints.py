"""What a run's reference asks of the plant, checked before the run starts.

- the trajectory's end (:attr:`Trajectory.end_time`) against the run's duration: a shorter run does
  not see the whole trajectory;
- the joint reference q_d (for a Cartesian path its 9.6.1 conversion) against each limited joint's
  range ``jnt_range``: the first time it leaves it, per joint.

:func:`reference_hints` returns them as one-line texts; ``sim.joint_range: error`` turns a range
violation into a :class:`~trackctl.errors.ConfigError` (exit 2) instead. The run reports hints as
:class:`~trackctl.errors.TrackctlWarning` (the CLI prints ``trackctl: warning: …`` on stderr, once).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from trackctl.errors import ConfigError
from trackctl.sim.robot import joint_units

if TYPE_CHECKING:
    from trackctl.scenario.reference import BlockedReference

__all__ = ["RangeViolation", "range_violations", "reference_hints", "reference_range_violations"]


@dataclass(frozen=True)
class RangeViolation:
    """The first time the reference leaves one joint's range."""

    joint: str
    time: float  # [s]
    value: float  # q_d there [rad] or [m]
    low: float
    high: float
    unit: str  # rad | m

    def text(self) -> str:
        """``joint elbow_joint at t = 1.234 s (q_d = 3.30 rad, range [−3.14, 3.14] rad)``."""
        return (
            f"joint {self.joint} at t = {self.time:.4g} s (q_d = {self.value:.4g} {self.unit}, range "
            f"[{self.low:.4g}, {self.high:.4g}] {self.unit})"
        )


def _limits(model: mujoco.MjModel, name: str) -> tuple[float, float, float] | None:
    """A limited joint's ``jnt_range`` and the tolerance that keeps a reference ending on a limit
    (1e-9 of the range); None for a joint without limits (or not in the model)."""
    jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
    if jid < 0 or not model.jnt_limited[jid]:
        return None
    low, high = (float(v) for v in model.jnt_range[jid])
    return low, high, 1e-9 * max(high - low, 1.0)


def range_violations(
    model: mujoco.MjModel, joint_names: Sequence[str], times: np.ndarray, q_ref: np.ndarray
) -> list[RangeViolation]:
    """Per limited joint whose reference ``q_ref`` (rows, joints) leaves ``jnt_range``: the first time
    it does (sorted by time). A tolerance of 1e-9 of the range keeps a reference that ends on a limit."""
    out = []
    for j, name in enumerate(joint_names):
        limits = _limits(model, name)
        if limits is None:
            continue
        low, high, slack = limits
        outside = np.flatnonzero((q_ref[:, j] < low - slack) | (q_ref[:, j] > high + slack))
        if outside.size:
            k = int(outside[0])
            unit = joint_units(model, [name])[0]
            out.append(RangeViolation(name, float(times[k]), float(q_ref[k, j]), low, high, unit))
    return sorted(out, key=lambda v: v.time)


def reference_range_violations(
    model: mujoco.MjModel, joint_names: Sequence[str], reference: BlockedReference
) -> list[RangeViolation]:
    """:func:`range_violations` of a run's whole reference, from its range per block: only a block
    whose q_d leaves a joint's range is looked at (computed again if it is not at hand)."""
    if reference.q_min.shape[1] != len(joint_names):
        return []
    found: dict[str, RangeViolation] = {}
    for j, name in enumerate(joint_names):
        limits = _limits(model, name)
        if limits is None:
            continue
        low, high, slack = limits
        low_q, high_q = reference.q_min[:, j], reference.q_max[:, j]
        leaving = np.flatnonzero((low_q < low - slack) | (high_q > high + slack))
        if leaving.size:
            table = reference.table(int(leaving[0]))
            hits = range_violations(model, [name], table.times, table.q[:, j : j + 1])
            found.update({v.joint: v for v in hits})
    return sorted(found.values(), key=lambda v: v.time)


def reference_hints(
    trajectory_end: float,
    duration: float,
    violations: Sequence[RangeViolation],
    joint_range: str = "warn",
) -> list[str]:
    """The hints of a run about to start (module docstring); raises ConfigError for a range violation
    under ``joint_range == "error"``."""
    hints = []
    if math.isfinite(trajectory_end) and trajectory_end > duration + 1e-9:
        hints.append(
            f"trajectory: the reference runs until t = {trajectory_end:.4g} s but sim.duration is "
            f"{duration:.4g} s: the last {trajectory_end - duration:.4g} s are not simulated"
        )
    if violations and joint_range != "ignore":
        first, rest = violations[0], violations[1:]
        more = f"; also {', '.join(v.text() for v in rest)}" if rest else ""
        text = f"the reference leaves the range of {first.text()}{more}"
        if joint_range == "error":
            raise ConfigError("trajectory", f"{text} (sim.joint_range: error)")
        hints.append(f"trajectory: {text} (sim.joint_range: error refuses such a run)")
    return hints
