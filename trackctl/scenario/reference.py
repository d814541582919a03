"""The reference on the control grid, one block of ticks at a time: joint part, task part, notes.

A joint trajectory gives q_d, q̇_d, q̈_d directly and its task part (the ``ee`` site) by forward
kinematics; a Cartesian path gives the task part directly and the joint part by the trajectory
conversion of 9.6.1 (:mod:`trackctl.scenario.ik`).

A run's reference is a :class:`BlockedReference`: block k holds the ticks k·B … (k + 1)·B − 1
(B = ``block_ticks``) as one :class:`~trackctl.controller.ReferenceTable`, so that what a long run
keeps in memory does not grow with its length. A block is computed when it is asked for, and the last
two are kept (the loop's log blocks end one tick after a reference block: :mod:`trackctl.sim.loop`).
Everything that must be known before the run (a Cartesian path's reachability and the notes on its
conversion, the range of q_d per block) comes from one pass over the blocks when the reference is
prepared. The 9.6.1 conversion is sequential (a sample starts from the previous one): that pass keeps
the last sample before each block and the first blocks up to :data:`KEPT_BYTES`; a later block (or
one asked for again) is converted from its sample, to the same bits. A run of one block computes it
once.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from trackctl.controller import IKOptions, ReferenceTable
from trackctl.errors import ConfigError
from trackctl.scenario.cartesian import CARTESIAN_TYPES, BoundCartesian, is_cartesian
from trackctl.scenario.ik import IKReport, IKResume, TaskArrays, forward_task, joint_reference
from trackctl.sim.robot import Robot

__all__ = ["KEPT_BYTES", "BlockedReference", "prepare_reference"]

#: A Cartesian path's first pass keeps its converted blocks up to this many bytes [B] (the first ones,
#: about 100 s of a 6-joint arm at 1 kHz); a later block is converted again when the run reaches it
#: (the conversion costs ~0.1 ms a tick, several times the loop's tick).
KEPT_BYTES = 32_000_000


class BlockedReference:
    """A run's reference on the control grid ``times``, in blocks of ``block_ticks`` ticks (module
    docstring). :meth:`table` gives block k, :meth:`rows` any run of ticks; ``metrics`` are the notes
    on the conversion (``metrics.json``); ``q_min``, ``q_max`` (blocks, n) the range of q_d per block."""

    def __init__(self, times: np.ndarray, block_ticks: int, has_task: bool) -> None:
        if block_ticks < 1:
            raise ValueError("BlockedReference: block_ticks must be >= 1")
        self.times = times
        self.block_ticks = block_ticks
        self.has_task = has_task
        self.metrics: dict[str, float] = {}
        count = self.blocks
        self.q_min = np.zeros((count, 0))
        self.q_max = np.zeros((count, 0))
        self._cache: dict[int, ReferenceTable] = {}

    @property
    def ticks(self) -> int:
        """Control ticks of the run."""
        return int(self.times.shape[0])

    @property
    def blocks(self) -> int:
        """Number of blocks (at least one)."""
        return max(1, -(-self.ticks // self.block_ticks))

    def span(self, k: int) -> tuple[int, int]:
        """The ticks ``first``, ``last`` (exclusive) of block ``k``."""
        first = k * self.block_ticks
        return first, min(first + self.block_ticks, self.ticks)

    def table(self, k: int) -> ReferenceTable:
        """Block ``k`` (read-only arrays; ``first`` is its first tick)."""
        if not 0 <= k < self.blocks:
            raise IndexError(f"reference block {k} of {self.blocks}")
        table = self._cache.get(k)
        if table is None:
            table = self._compute(k)
            for array in (table.q, table.dq, table.ddq, table.x, table.quat, table.dx, table.ddx):
                if array is not None:  # controllers get views of these: nobody writes into them
                    array.flags.writeable = False
            self._keep(k, table)
        return table

    def rows(self, first: int, count: int, stride: int = 1) -> ReferenceTable:
        """``count`` ticks from ``first`` on, every ``stride``-th (copies: a log keeps no block alive)."""
        if stride > 1:
            every = self.rows(first, (count - 1) * stride + 1 if count > 0 else 0)
            return _slice(every, 0, every.rows, stride)
        count = max(0, min(count, self.ticks - first))
        parts, tick, end = [], first, first + count
        while tick < end:
            k = tick // self.block_ticks
            table = self.table(k)
            hi = min(end, self.span(k)[1])
            parts.append(_slice(table, tick - table.first, hi - table.first))
            tick = hi
        if not parts:
            return _slice(self.table(min(max(first, 0) // self.block_ticks, self.blocks - 1)), 0, 0)
        return _join(parts, first)

    # ---- for the kinds of trajectory

    def _compute(self, k: int) -> ReferenceTable:
        raise NotImplementedError

    def _keep(self, k: int, table: ReferenceTable) -> None:
        """Keep ``table`` and the one block before it, no more."""
        self._cache = {j: t for j, t in self._cache.items() if j == k - 1}
        self._cache[k] = table

    def _record_range(self, k: int, q: np.ndarray) -> None:
        if self.q_min.shape[1] != q.shape[1]:
            self.q_min = np.zeros((self.blocks, q.shape[1]))
            self.q_max = np.zeros((self.blocks, q.shape[1]))
        if q.shape[0]:
            self.q_min[k], self.q_max[k] = q.min(axis=0), q.max(axis=0)


def _slice(table: ReferenceTable, lo: int, hi: int, stride: int = 1) -> ReferenceTable:
    def cut(a: np.ndarray | None) -> np.ndarray | None:
        return None if a is None else a[lo:hi:stride]

    return ReferenceTable(
        table.times[lo:hi:stride], table.q[lo:hi:stride], table.dq[lo:hi:stride], table.ddq[lo:hi:stride],
        cut(table.x), cut(table.quat), cut(table.dx), cut(table.ddx), table.first + lo,
    )  # fmt: skip


def _join(parts: list[ReferenceTable], first: int) -> ReferenceTable:
    def cat(arrays: list[Any]) -> Any:
        return None if arrays[0] is None else np.concatenate(arrays)

    return ReferenceTable(
        cat([p.times for p in parts]), cat([p.q for p in parts]), cat([p.dq for p in parts]),
        cat([p.ddq for p in parts]), cat([p.x for p in parts]), cat([p.quat for p in parts]),
        cat([p.dx for p in parts]), cat([p.ddx for p in parts]), first,
    )  # fmt: skip


class _JointReference(BlockedReference):
    """A joint trajectory: q_d, q̇_d, q̈_d as given (pointwise in time); with ``task``, X_d = kin(q_d),
    Ẋ_d = J q̇_d, Ẍ_d = J q̈_d + J̇ q̇_d per tick (:func:`~trackctl.scenario.ik.forward_task`)."""

    def __init__(
        self, trajectory: Any, robot: Robot, times: np.ndarray, block_ticks: int, task: bool
    ) -> None:
        super().__init__(times, block_ticks, task)
        self.trajectory, self.robot = trajectory, robot
        self._first_block: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        for k in range(self.blocks):  # the range of q_d per block (the joint-range check)
            joint = self._joint(k)
            self._record_range(k, joint[0])
            if self.blocks == 1:
                self._first_block = joint

    def _joint(self, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if k == 0 and self._first_block is not None:
            return self._first_block
        first, last = self.span(k)
        q, dq, ddq = self.trajectory.evaluate(self.times[first:last])
        return np.ascontiguousarray(q), np.ascontiguousarray(dq), np.ascontiguousarray(ddq)

    def _compute(self, k: int) -> ReferenceTable:
        first, last = self.span(k)
        q, dq, ddq = self._joint(k)
        self._first_block = None  # handed out: the table holds it now
        task = forward_task(self.robot, q, dq, ddq) if self.has_task else None
        return _table(self.times[first:last], q, dq, ddq, task, first)


class _CartesianReference(BlockedReference):
    """A Cartesian path: the task part from the path, the joint part by the 9.6.1 conversion, block by
    block from the last sample of the block before (module docstring)."""

    def __init__(self, bound: BoundCartesian, times: np.ndarray, block_ticks: int) -> None:
        super().__init__(times, block_ticks, True)
        self.bound = bound
        self._resume: list[IKResume | None] = [None] * self.blocks
        self._kept: dict[int, ReferenceTable] = {}  # blocks of the first pass, up to KEPT_BYTES
        report: IKReport | None = None
        kept_bytes = 0
        for k in range(self.blocks):  # reachability and the notes, before anything runs
            table, part = self._convert(k)
            report = part if report is None else report.merged(part)
            self._record_range(k, table.q)
            if k + 1 < self.blocks:
                self._resume[k + 1] = IKResume(
                    float(table.times[-1]), table.q[-1].copy(), table.dq[-1].copy(), table.ddq[-1].copy()
                )
            arrays = (table.q, table.dq, table.ddq, table.x, table.quat, table.dx, table.ddx)
            size = sum(a.nbytes for a in arrays if a is not None)
            if self.blocks == 1 or kept_bytes + size <= KEPT_BYTES:
                self._kept[k] = table
                kept_bytes += size
        self.metrics = report.metrics() if report is not None else {}

    def _convert(self, k: int) -> tuple[ReferenceTable, IKReport]:
        first, last = self.span(k)
        times = self.times[first:last]
        path = self.bound.task(times)
        bound = self.bound
        q, dq, ddq, report = joint_reference(
            bound.robot, path, times, bound.initial(), bound.ik, self._resume[k]
        )
        return _table(times, q, dq, ddq, path, first), report

    def _compute(self, k: int) -> ReferenceTable:
        kept = self._kept.get(k)  # within KEPT_BYTES: kept for the next run of the same simulation too
        return kept if kept is not None else self._convert(k)[0]


def _table(
    times: np.ndarray, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray, task: TaskArrays | None, first: int
) -> ReferenceTable:
    q, dq, ddq = (np.ascontiguousarray(a) for a in (q, dq, ddq))
    if task is None:
        return ReferenceTable(times, q, dq, ddq, first=first)
    return ReferenceTable(times, q, dq, ddq, task.x, task.quat, task.dx, task.ddx, first)


def prepare_reference(
    trajectory: Any,
    robot: Robot,
    times: np.ndarray,
    ik_options: IKOptions | None = None,
    who: str = "",
    *,
    task: bool = True,
    block_ticks: int | None = None,
) -> BlockedReference:
    """The joint and task references of ``trajectory`` on ``times``, in blocks of ``block_ticks`` ticks
    (None: one block).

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
    size = block_ticks if block_ticks is not None else max(1, len(times))
    if is_cartesian(trajectory):
        return _CartesianReference(trajectory.bind(robot, ik_options), times, size)
    if ik_options is not None:
        raise ConfigError(
            "controller.type",
            f"{who or 'the controller'} converts a Cartesian trajectory to joint space (9.6.1): give a "
            f"trajectory of type {' or '.join(CARTESIAN_TYPES)}, "
            f"got {trajectory.type!r}",
        )
    return _JointReference(trajectory, robot, times, size, robot.ee_site >= 0 and task)
