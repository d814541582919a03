"""A run's files written while it runs: memory that does not grow with the run's length.

:class:`RunFiles` is the loop's :class:`~trackctl.sim.log.LogSink` when a run writes files: each
block of ticks (:data:`~trackctl.sim.log.BLOCK_TICKS`) goes to ``timeseries.parquet`` as a row group
and to ``recording.rrd`` as rerun chunks, into the metrics' sums and maxima
(:class:`~trackctl.output.metrics.MetricsAccumulator`) and into a bounded overview of at most
:data:`OVERVIEW_ROWS` ticks (:class:`~trackctl.sim.log.Thinned`: every tick of a run up to that
length, every 2ᵏ-th of a longer one), which is what the run's result holds in memory for the
report, the live view and ``--check-step``. Both files are written under temporary names in the
claimed run directory and renamed by :meth:`RunFiles.close` (:class:`~trackctl.output.rundir.RunDirectory`).

A run with hooks (disturbances, sensors, monitors) keeps its whole log: their columns are known only at
the end, so the files get the whole run as one block after the loop (:meth:`RunFiles.write`).
"""

from __future__ import annotations

import contextlib
import dataclasses
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from trackctl.output.metrics import MetricsAccumulator, timeseries_columns
from trackctl.output.rundir import RunDirectory
from trackctl.sim.log import Log, LogSink, Thinned

if TYPE_CHECKING:
    import pyarrow.parquet as pq

    from trackctl.output.recording import RecordingWriter
    from trackctl.sim.robot import Robot

__all__ = ["OVERVIEW_ROWS", "SPACE_KEY", "RunFiles", "body_poses"]

#: Most ticks a streamed run keeps in memory (its overview); a run up to this long is kept whole.
OVERVIEW_ROWS = 16384

#: Key of ``timeseries.parquet``'s schema metadata that holds the controller's space (joint | task).
SPACE_KEY = "trackctl.space"


def body_poses(log: Log) -> tuple[np.ndarray, np.ndarray] | None:
    """The body poses the loop logged, for the recording (None: it computes them from qpos)."""
    if log.body_xpos is None or log.body_xquat is None:
        return None
    return log.body_xpos, log.body_xquat


class RunFiles(LogSink):
    """``timeseries.parquet`` and ``recording.rrd`` of one run, written block by block (module docstring).

    ``table`` / ``recording``: which of the two to write; ``space``: the controller's, stored in the
    table's metadata and used for the viewer's layout; ``record_every``: the recording logs every k-th
    tick (``output.record_every``); ``overview_rows``: the bound of the overview (:data:`OVERVIEW_ROWS`).
    :meth:`open` before the first block, :meth:`close` after the last (the files are renamed to their
    names), :meth:`abort` on failure (nothing of them is left).
    """

    def __init__(
        self,
        directory: RunDirectory,
        robot: Robot,
        *,
        name: str,
        table: bool,
        recording: bool,
        space: str,
        record_every: int = 1,
        overview_rows: int | None = None,
    ) -> None:
        self.directory, self.robot, self.name, self.space = directory, robot, name, space
        self.table, self.recording, self.record_every = table, recording, record_every
        overview_rows = OVERVIEW_ROWS if overview_rows is None else overview_rows
        self.metrics = MetricsAccumulator(robot.joint_names, robot.drives)
        self.overview = Thinned(overview_rows)
        self.files: list[Path] = []
        self._stack = contextlib.ExitStack()
        self._parts: dict[str, Path] = {}
        self._writer: pq.ParquetWriter | None = None
        self._rec: RecordingWriter | None = None
        self._written = False

    # ---- the files

    def open(self) -> None:
        """Claim the temporary names of the files (in the run directory)."""
        for name, wanted in (("timeseries.parquet", self.table), ("recording.rrd", self.recording)):
            if wanted:
                self._parts[name] = self._stack.enter_context(self.directory.write(name))
        if self.recording:
            from trackctl.output.recording import RecordingWriter

            self._rec = RecordingWriter(
                self._parts["recording.rrd"], recording_name=f"trackctl/{self.name}", model=self.robot.model,
                joint_names=self.robot.joint_names, space=self.space,
                voltage_drives=any(d.mode == "voltage" for d in self.robot.drives),
            )  # fmt: skip

    def write(
        self,
        columns: Mapping[str, np.ndarray],
        qpos: np.ndarray,
        poses: tuple[np.ndarray, np.ndarray] | None,
        first: int = 0,
    ) -> None:
        """The next rows of both files, ticks ``first`` …: the table's ``columns`` (``time`` first), the
        arm's ``qpos`` and body ``poses`` for the recording."""
        self._written = True
        if self.table:
            import pyarrow as pa
            import pyarrow.parquet as pq

            table = pa.table({k: np.asarray(v, dtype=np.float64) for k, v in columns.items()})
            if self._writer is None:  # what the columns describe: read by compare, no plug-in code run
                schema = table.schema.with_metadata({SPACE_KEY: self.space})
                # No statistics to gather (nothing reads them). Each float column's bytes split into
                # eight streams (BYTE_STREAM_SPLIT: byte k of every value together), compressed with
                # LZ4: a moving value's sign and exponent bytes repeat, and a value that holds still
                # repeats in all eight. Against dictionary pages (given up past 8 KB) with Snappy,
                # the UR5's 5 s table is written in 7.4 ms instead of 11.6 (1.3 MB, not 1.95) and its
                # 300 s table in 158 ms instead of 174 (2.1 MB, not 3.6). Lossless, as every encoding.
                self._writer = pq.ParquetWriter(
                    self._parts["timeseries.parquet"], schema, write_statistics=False,
                    use_dictionary=False, column_encoding="BYTE_STREAM_SPLIT", compression="lz4",
                )  # fmt: skip
            self._writer.write_table(table.replace_schema_metadata(self._writer.schema.metadata))
        if self._rec is not None:
            k = self.record_every
            rows = slice(None) if k == 1 else (first + np.arange(len(qpos))) % k == 0
            series = {key: np.asarray(v)[rows] for key, v in columns.items() if key != "time"}
            kept = None if poses is None else (poses[0][rows], poses[1][rows])
            self._rec.add(np.asarray(columns["time"])[rows], series, qpos[rows], kept)

    def close(self, events: Sequence[tuple[float, str]] = ()) -> list[Path]:
        """Finish both files (the recording's ``events``, its whole ee path from the overview, its
        layout) and rename them; the paths written."""
        if self._writer is not None:
            self._writer.close()
            self._writer = None
        if self._rec is not None:
            try:
                overview = self.overview.log() if self.overview.stride > 1 else None
                path = (overview.ee, overview.ee_des) if overview is not None else None
                self._rec.close(events, path)
            finally:
                self._rec.disconnect()
                self._rec = None
        self._stack.close()  # the renames
        return [self.directory.path / name for name in self._parts]

    def abort(self, exc: BaseException) -> None:
        """Drop both files: ``exc`` ended the run before they were complete. A full disk or another
        OSError becomes the one-line error naming the file (:meth:`RunDirectory.write`)."""
        for close in (self._writer.close if self._writer is not None else None,
                      self._rec.disconnect if self._rec is not None else None):  # fmt: skip
            if close is not None:
                with contextlib.suppress(Exception):
                    close()
        self._writer = self._rec = None
        self._stack.__exit__(type(exc), exc, exc.__traceback__)

    # ---- the loop's sink

    def add(self, log: Log, first: int) -> None:
        self.metrics.add(log)
        self.overview.add(
            dataclasses.replace(log, body_xpos=None, body_xquat=None), first
        )  # poses: in the file
        if log.rows or not self._written:  # an empty run still has its (empty) table
            self.write(timeseries_columns(log, self.robot.joint_names), log.qpos, body_poses(log), first)

    def log(self) -> Log:
        return self.overview.log()

    def summary(self) -> dict[str, Any]:
        """The tracking and drive metrics of every tick (not just the overview's)."""
        return self.metrics.result()
