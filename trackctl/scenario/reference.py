"""The whole reference on the control grid: joint part, task part and notes on the conversion.

A joint trajectory gives q_d, q̇_d, q̈_d directly and its task part (the ``ee`` site) by forward
kinematics; a Cartesian path gives the task part directly and the joint part by the trajectory
conversion of 9.6.1 (:mod:`trackctl.scenario.ik`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from trackctl.controller import IKOptions
from trackctl.errors import ConfigError
from trackctl.scenario.cartesian import CARTESIAN_TYPES, is_cartesian
from trackctl.scenario.ik import TaskArrays, forward_task
from trackctl.sim.robot import Robot


@dataclass(frozen=True)
class PreparedReference:
    """Everything the loop needs on the control grid: joint reference, task reference, notes."""

    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    task: TaskArrays | None  # None: the robot has no ``ee`` site, or nothing reads it (``task=False``)
    metrics: dict[str, float]


def prepare_reference(
    trajectory: Any,
    robot: Robot,
    times: np.ndarray,
    ik_options: IKOptions | None = None,
    who: str = "",
    *,
    task: bool = True,
) -> PreparedReference:
    """The joint and task references of ``trajectory`` on ``times``.

    Cartesian path: task reference from the path, joint reference by the 9.6.1 conversion with
    ``ik_options`` (a controller's :meth:`~trackctl.controller.Controller.ik_options`) or the defaults;
    given options (``ik_joint``; ``who`` names it in the error) need a Cartesian trajectory. Joint
    trajectory: joint reference as given, task reference by forward kinematics
    (X_d = kin(q_d), Ẋ_d = J q̇_d, Ẍ_d = J q̈_d + J̇ q̇_d)
    if the robot has an ``ee`` site and ``task`` (the controller reads it:
    :meth:`~trackctl.controller.Controller.uses_task_reference`), so that the Cartesian controllers can
    track a joint trajectory's ee motion too. Without ``task`` a joint trajectory's task part is None:
    the loop computes only the desired ee path X_d, after the run (:func:`trackctl.sim.poses.site_path`).
    """
    if is_cartesian(trajectory):
        bound = trajectory.bind(robot, ik_options)
        path = bound.task(times)
        q, dq, ddq = bound.evaluate(times)
        report = bound.ik_report
        metrics = report.metrics() if report is not None else {}
        q, dq, ddq = (np.ascontiguousarray(a) for a in (q, dq, ddq))
        return PreparedReference(q, dq, ddq, path, metrics)
    if ik_options is not None:
        raise ConfigError(
            "controller.type",
            f"{who or 'the controller'} converts a Cartesian trajectory to joint space (9.6.1): give a "
            f"trajectory of type {' or '.join(CARTESIAN_TYPES)}, "
            f"got {trajectory.type!r}",
        )
    q, dq, ddq = (np.ascontiguousarray(a) for a in trajectory.evaluate(times))
    if robot.ee_site >= 0 and task:
        return PreparedReference(q, dq, ddq, forward_task(robot, q, dq, ddq), {})
    return PreparedReference(q, dq, ddq, None, {})
