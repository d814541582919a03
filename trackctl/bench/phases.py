"""Timing trackctl's phases from outside: the instrumented child of ``trackctl bench --end-to-end``.

:func:`child` runs ``trackctl ARGS`` (``trackctl.cli.main.main``) in a fresh interpreter after wrapping
some of trackctl's functions (:data:`PHASES`) in ``time.perf_counter`` and ``time.process_time``: the
product's code is unchanged, nothing is wrapped inside the loop's ticks, and a wrapped function costs
two clock reads per call. A phase's inner phases are wrapped when it first starts, after importing their
modules (that import time is reported as the phase's ``(imports)``), so that a module the run would
import late (rerun, with the recording) is not imported early, and not at all when the run does not
need it. This module imports only what trackctl's CLI imports anyway.
"""

from __future__ import annotations

import functools
import importlib
import json
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NamedTuple


class Phase(NamedTuple):
    """A function of trackctl timed in the instrumented run: ``module:name`` (``Class.method``, or a
    ``DICT[key]`` entry), looked up where its caller finds it; ``inner``: wrapped when it first starts."""

    label: str
    module: str
    name: str
    inner: tuple[Phase, ...] = ()


_BLUEPRINT = (
    Phase("blueprint objects", "trackctl.output.recording", "run_blueprint"),
    Phase("rerun: send_blueprint", "rerun.recording_stream", "RecordingStream.send_blueprint"),
    Phase("rerun: flush (encode, write)", "rerun.recording_stream", "RecordingStream.flush"),
    Phase("rerun: disconnect", "rerun.recording_stream", "RecordingStream.disconnect"),
)
_OUTPUTS = (
    Phase("scenario.resolved.yaml", "trackctl.run", "dump_yaml"),
    Phase("finish the files", "trackctl.run", "RunFiles.close", (
        Phase("finish recording.rrd", "trackctl.output.recording", "RecordingWriter.close", _BLUEPRINT),
    )),
)  # fmt: skip
_BLOCKS = (
    Phase("metrics (sums, maxima)", "trackctl.output.stream", "MetricsAccumulator.add"),
    Phase("overview (every 2^k-th tick)", "trackctl.output.stream", "Thinned.add"),
    Phase("time-series columns of the block", "trackctl.output.stream", "timeseries_columns"),
    Phase("the block to the files", "trackctl.output.stream", "RunFiles.write", (
        Phase("timeseries.parquet (a row group)", "pyarrow.parquet", "ParquetWriter.write_table"),
        Phase("recording.rrd (rerun chunks)", "trackctl.output.recording", "RecordingWriter.add", (
            Phase("log the block (series, world, meshes)", "trackctl.output.recording", "_log_run"),
        )),
    )),
)  # fmt: skip
#: Inside Simulation._loop but not in metrics.json's wall_time_s: the binding, before the clock starts, and
#: the blocks of the log sent on (derived, then to the files), which the loop's clock leaves out.
_LOOP = (
    Phase("bind the law", "trackctl.sim.loop", "Simulation.bind"),
    Phase("the law on the next block (its reference)", "trackctl.sim.loop", "Simulation.rebind"),
    Phase("copy the logged rows out", "trackctl.sim.loop", "Simulation._signals"),
    Phase("derive the log", "trackctl.sim.loop", "Simulation._log", (
        Phase("drive signals (U_a, i_a)", "trackctl.sim.loop", "drive_signals"),
        Phase("ee from the body poses", "trackctl.sim.loop", "site_pose"),
        Phase("ee_des = kin(q_d) per distinct row", "trackctl.sim.loop", "site_path"),
    )),
    Phase("the blocks to the files", "trackctl.run", "RunFiles.add", _BLOCKS),
)  # fmt: skip
_RUN = (
    Phase("claim the run directory", "trackctl.output.rundir", "RunDirectory.claim"),
    Phase("build: model, controller, reference", "trackctl.run", "build_simulation", (
        Phase("compile the model", "trackctl.run", "build_robot"),
        Phase("controller and its gains", "trackctl.run", "make_controller"),
        Phase("reference on the control grid", "trackctl.sim.loop", "prepare_reference"),
    )),
    Phase("reference range check", "trackctl.run", "reference_range_violations"),
    Phase("loop (metrics' wall_time_s)", "trackctl.sim.loop", "Simulation._loop", _LOOP),
    Phase("metrics (a run kept whole)", "trackctl.run", "compute_metrics"),
    Phase("time-series columns of the overview", "trackctl.run", "timeseries_columns"),
    Phase("write the files", "trackctl.run", "write_outputs", _OUTPUTS),
)  # fmt: skip
PHASES = (
    Phase("build the argument parser", "trackctl.cli.main", "build_parser"),
    Phase("trackctl run (cmd_run)", "trackctl.cli.main", "COMMANDS[run]", (
        Phase("load the scenario", "trackctl.scenario.schema", "load_scenario"),
        Phase("run_scenario", "trackctl.run", "run_scenario", _RUN),
        Phase("print the summary", "trackctl.output.tables", "run_summary"),
    )),
)  # fmt: skip
#: What :func:`child` adds around them: the interpreter's start (measured by the parent), this module's
#: import (the instrumented run's own cost, not trackctl's), the CLI's import and the exit.
STARTUP, TIMER_IMPORT, CLI_IMPORT = (
    "interpreter start",
    "import the timer (this module)",
    "import trackctl.cli.main",
)
TEARDOWN = "exit (teardown)"
IMPORTS = "(imports)"  # suffix of a phase's label: the modules it imported first (its inner phases')
LOOP_LABEL = "loop (metrics' wall_time_s)"


class PhaseTimer:
    """Wraps functions in ``perf_counter`` and ``process_time`` and adds up their seconds per label."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = {}  # label -> wall time [s]
        self.cpu: dict[str, float] = {}  # label -> CPU time of the process (all its threads) [s]
        self.parents: dict[str, str | None] = {}

    def add(self, label: str, seconds: float, cpu: float = 0.0, parent: str | None = None) -> None:
        self.seconds[label] = self.seconds.get(label, 0.0) + seconds
        self.cpu[label] = self.cpu.get(label, 0.0) + cpu
        self.parents.setdefault(label, parent)

    def install(self, phases: Sequence[Phase], parent: str | None = None) -> None:
        """Wrap ``phases`` (their modules imported now)."""
        for phase in phases:
            module = importlib.import_module(phase.module)
            owner: Any = module
            name = phase.name
            if "[" in name:  # a dict entry: COMMANDS[run]
                table, key = name.rstrip("]").split("[")
                entries = vars(module)[table]
                entries[key] = self._wrap(phase, entries[key], parent)
                continue
            if "." in name:
                cls_name, name = name.split(".")
                owner = vars(module)[cls_name]
            setattr(owner, name, self._wrap(phase, vars(owner)[name], parent))

    def _wrap(self, phase: Phase, fn: Callable[..., Any], parent: str | None) -> Callable[..., Any]:
        armed = not phase.inner
        self.parents.setdefault(phase.label, parent)
        clock, cpu_clock = time.perf_counter, time.process_time

        @functools.wraps(fn)
        def timed_call(*args: Any, **kwargs: Any) -> Any:
            nonlocal armed
            start, cpu = clock(), cpu_clock()
            try:
                if not armed:  # the inner phases, wrapped where this phase would first import them
                    armed = True
                    self.install(phase.inner, phase.label)
                    self.add(f"{phase.label} {IMPORTS}", clock() - start, cpu_clock() - cpu, phase.label)
                return fn(*args, **kwargs)
            finally:
                self.add(phase.label, clock() - start, cpu_clock() - cpu, parent)

        return timed_call


def child(started: float, report: str, argv: Sequence[str]) -> int:
    """``trackctl ARGV`` with the phases timed into the JSON file ``report``; ``started``:
    ``time.perf_counter()`` at the interpreter's first line."""
    timer = PhaseTimer()
    begin, cpu = time.perf_counter(), time.process_time()
    timer.add(TIMER_IMPORT, begin - started)
    cli = importlib.import_module("trackctl.cli.main")  # by name: the CLI imports the bench
    timer.add(CLI_IMPORT, time.perf_counter() - begin, time.process_time() - cpu)
    timer.install(PHASES)
    code = cli.main(list(argv))
    ended = time.perf_counter()
    payload = {"started": started, "ended": ended, "seconds": timer.seconds, "cpu": timer.cpu,
               "parents": timer.parents, "code": code}  # fmt: skip
    Path(report).write_text(json.dumps(payload), encoding="utf-8")
    return int(code)


def command(python: str, report: Path, arguments: Sequence[str]) -> list[str]:
    """A fresh interpreter ``python`` running ``trackctl ARGUMENTS`` under :func:`child`."""
    code = ("import time; _t = time.perf_counter(); import sys; from trackctl.bench.phases import child; "
            f"sys.exit(child(_t, {str(report)!r}, sys.argv[1:]))")  # fmt: skip
    return [python, "-c", code, *arguments]
