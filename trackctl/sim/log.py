"""A run's time series (:class:`Log`) and where the loop sends it, block by block (:class:`LogSink`).

The loop logs into a buffer of at most :data:`BLOCK_TICKS` ticks; each time it fills, the block's
:class:`Log` goes to the run's sink and the buffer starts again, so the loop's own memory does not
grow with the run. :class:`Collect` (the default) joins the blocks into the whole log; :class:`Thinned`
keeps at most ``cap`` rows, every ``stride``-th tick with the stride doubling as the run grows (a
bounded overview of a long run); the run's files take the blocks as they come
(:mod:`trackctl.output.stream`).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

import numpy as np

__all__ = ["BLOCK_TICKS", "Collect", "Log", "LogSink", "Thinned", "concatenate"]

#: Ticks per logged block: the loop's row buffer holds at most this many (plus one chunk of progress).
BLOCK_TICKS = 16384


@dataclass
class Log:
    """Time series, one row per control update (arrays of shape (rows, n_joints))."""

    time: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    q_des: np.ndarray
    dq_des: np.ndarray
    ddq_des: np.ndarray
    torque: np.ndarray  # joint-side motor torque gear·K·i [N·m]
    voltage: np.ndarray  # terminal voltage [V]
    current: np.ndarray  # armature current [A]
    command: np.ndarray  # controller output (V or N·m per joint)
    qpos: np.ndarray  # full qpos for 3D playback
    ee: np.ndarray | None  # (rows, 3) site ``ee`` position [m]
    rows: int  # valid rows (less than allocated when the run diverged)
    ee_quat: np.ndarray | None = None  # (rows, 4) site ``ee`` orientation [w, x, y, z]
    ee_des: np.ndarray | None = None  # (rows, 3) desired ee position [m] (task reference, 9.6)
    ee_quat_des: np.ndarray | None = None  # (rows, 4) desired ee orientation [w, x, y, z]
    body_xpos: np.ndarray | None = None  # (rows, nbody, 3) body positions at each tick [m]
    body_xquat: np.ndarray | None = None  # (rows, nbody, 4) body orientations [w, x, y, z]

    def truncate(self) -> Log:
        """The log cut to its valid rows."""
        n = self.rows

        def cut(a: np.ndarray | None) -> np.ndarray | None:
            return None if a is None else a[:n]

        return Log(
            self.time[:n], self.q[:n], self.dq[:n], self.q_des[:n], self.dq_des[:n], self.ddq_des[:n],
            self.torque[:n], self.voltage[:n], self.current[:n], self.command[:n], self.qpos[:n],
            cut(self.ee), n, cut(self.ee_quat), cut(self.ee_des), cut(self.ee_quat_des),
            cut(self.body_xpos), cut(self.body_xquat),
        )  # fmt: skip


def _rows(log: Log, index: slice | np.ndarray) -> Log:
    """The rows ``index`` of ``log`` (every array field indexed alike)."""
    values: dict[str, Any] = {k: v[index] if isinstance(v, np.ndarray) else v for k, v in vars(log).items()}
    values["rows"] = len(values["time"])
    return Log(**values)


def concatenate(blocks: list[Log]) -> Log:
    """Consecutive blocks as one log."""
    if len(blocks) == 1:
        return blocks[0]
    values: dict[str, Any] = {}
    for name in (f.name for f in fields(Log)):
        parts = [vars(b)[name] for b in blocks]
        if name == "rows":
            values[name] = sum(parts)
        elif parts[0] is None:
            values[name] = None
        else:
            values[name] = np.concatenate(parts)
    return Log(**values)


class LogSink:
    """Receives a run's log from the loop (:meth:`trackctl.sim.loop.Simulation.run`): :meth:`add` for
    each block of consecutive ticks, in order, then :meth:`log` for the log the outcome holds."""

    def add(self, log: Log, first: int) -> None:
        """The block of ticks ``first`` … ``first + log.rows``."""
        raise NotImplementedError

    def log(self) -> Log:
        """The log of the run (what :attr:`Outcome.log` holds)."""
        raise NotImplementedError


class Collect(LogSink):
    """Every block, joined: the whole log in memory."""

    def __init__(self) -> None:
        self._blocks: list[Log] = []

    def add(self, log: Log, first: int) -> None:
        del first
        self._blocks.append(log)

    def log(self) -> Log:
        if not self._blocks:
            raise RuntimeError("Collect.log: no block was added")
        return concatenate(self._blocks)


class Thinned(LogSink):
    """At most ``cap`` rows of the run: every ``stride``-th tick (on the tick grid from 0), the stride
    doubling whenever the rows would exceed ``cap``. A run of up to ``cap`` ticks is kept whole."""

    def __init__(self, cap: int) -> None:
        if cap < 2:
            raise ValueError("Thinned: cap must be >= 2")
        self.cap = cap
        self.stride = 1
        self._blocks: list[Log] = []
        self._ticks: list[np.ndarray] = []  # the tick index of each kept row, per block
        self._empty: Log | None = None

    def add(self, log: Log, first: int) -> None:
        if self._empty is None:
            self._empty = _rows(log, slice(0, 0))
        ticks = first + np.arange(log.rows)
        keep = np.nonzero(ticks % self.stride == 0)[0]
        self._blocks.append(_rows(log, keep) if self.stride > 1 else log)
        self._ticks.append(ticks[keep])
        while sum(len(t) for t in self._ticks) > self.cap:  # the grid of the doubled stride
            self.stride *= 2
            keeps = [np.nonzero(t % self.stride == 0)[0] for t in self._ticks]
            self._blocks = [_rows(b, k) for b, k in zip(self._blocks, keeps, strict=True)]
            self._ticks = [t[k] for t, k in zip(self._ticks, keeps, strict=True)]

    def log(self) -> Log:
        if not self._blocks:
            if self._empty is None:
                raise RuntimeError("Thinned.log: no block was added")
            return self._empty
        return concatenate(self._blocks)
