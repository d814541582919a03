"""A sweep's plots drawn by processes of their own, after ``results.parquet`` is on disk.

Most of what a sweep's plots cost is importing matplotlib (~0.5 s of CPU). A plotting process
imports it as soon as it starts, and it is started only when a CPU is spare, never taking one from
a worker: the first when the driver has validated the cases and run the pilot and waits for its
workers (a fresh interpreter then, the fork server being busy starting them), or at once if the pool
leaves a CPU free; more, forked from the local pool's fork server (numpy and trackctl loaded
already), each time a worker runs out of cases. Once every row is written (atomically, synced), the
driver sends the rows to each plotting process, then one plot at a time to whichever is idle first,
so two processes draw two plots at once. A plot that raises, or a process that dies, costs that plot
only; the driver says so in one warning, and the results are already safe on disk.
"""

from __future__ import annotations

import contextlib
import signal
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from multiprocessing.connection import Connection, wait
from pathlib import Path
from typing import Any

from trackctl.sweep.plots import PlotJob

#: How long the driver waits for the plots [s], in all (a hung plotting process is stopped after it).
PLOT_TIMEOUT_S = 300.0
#: What a plotting process imports before it is given work.
PREFETCH = ("matplotlib.figure", "matplotlib.backends.backend_agg", "matplotlib.colors",
            "matplotlib.patches", "matplotlib.ticker", "matplotlib.font_manager")  # fmt: skip


@dataclass(frozen=True)
class PlotRequest:
    """What every plot of a sweep needs besides its :class:`PlotJob`: the rows, the title, the units."""

    rows: tuple[Mapping[str, Any], ...]
    title: str
    units: Mapping[str, str] = field(default_factory=dict)

    def draw(self, job: PlotJob) -> Path:
        """Draw ``job`` in this process."""
        return job.draw(self.rows, title=self.title, units=self.units)


@dataclass
class PlotOutcome:
    """The plots drawn, in the order planned, and the first error (one line) if some were not."""

    files: list[Path]
    failed: int = 0
    error: str | None = None

    def note(self, error: str) -> None:
        self.failed += 1
        if self.error is None:
            self.error = error


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0] if text else ''}".rstrip(": ")


def draw_here(request: PlotRequest, jobs: Sequence[PlotJob]) -> PlotOutcome:
    """Draw every job in this process (serial and Ray backends); an exception costs its plot only."""
    outcome = PlotOutcome([])
    for job in jobs:
        try:
            outcome.files.append(request.draw(job))
        except Exception as exc:
            outcome.note(f"{job.path.name}: {_one_line(exc)}")
    return outcome


def plotter_main(conn: Connection) -> None:
    """A plotting process: import matplotlib, get the request, then draw one job per message."""
    import importlib

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the driver only, which stops us
    for name in PREFETCH:
        importlib.import_module(name)
    conn.send(("ready", None))
    request: PlotRequest | None = None
    while True:
        try:
            message = conn.recv()
        except (EOFError, OSError):
            return
        if message is None:
            return
        kind, payload = message
        if kind == "request":
            request = payload
            continue
        assert request is not None
        job: PlotJob = payload
        try:
            conn.send(("done", str(request.draw(job))))
        except Exception as exc:
            conn.send(("error", f"{job.path.name}: {_one_line(exc)}"))


@dataclass
class _Plotter:
    process: Any  # multiprocessing.process.BaseProcess
    conn: Connection
    started: float
    ready: bool = False
    job: int | None = None  # index of the job being drawn


def end_process(process: Any, conn: Connection, grace: float) -> None:
    """Wait up to ``grace`` seconds for a child that was told to stop, then terminate it (and kill it
    if it still lives 2 s later); close its pipe. (The sweep's workers end the same way.)"""
    process.join(timeout=grace)
    if process.is_alive():
        process.terminate()
        process.join(timeout=2.0)
    if process.is_alive():
        process.kill()
        process.join()
    conn.close()


class Plotters:
    """Plotting processes of a multiprocessing context (the pool's fork server), started on demand."""

    def __init__(self, ctx: Any, limit: int) -> None:
        self._ctx = ctx
        self.limit = max(0, limit)  # no more processes than there are plots (or CPUs)
        self._procs: list[_Plotter] = []

    def __len__(self) -> int:
        return len(self._procs)

    def start(self, count: int = 1, *, spawn: bool = False) -> None:
        """Start up to ``count`` more processes (never more than :attr:`limit` in all): forked from the
        context's fork server, or with ``spawn`` a fresh interpreter (which does not wait for the fork
        server to be ready, and imports numpy besides matplotlib: ~0.1 s more)."""
        import multiprocessing as mp

        ctx = mp.get_context("spawn") if spawn else self._ctx
        for _ in range(min(count, self.limit - len(self._procs))):
            parent, child = ctx.Pipe(duplex=True)
            process = ctx.Process(target=plotter_main, args=(child,), daemon=True, name="trackctl-plot")
            process.start()
            child.close()
            self._procs.append(_Plotter(process, parent, time.perf_counter()))

    def draw(
        self, request: PlotRequest, jobs: Sequence[PlotJob], timeout: float = PLOT_TIMEOUT_S
    ) -> PlotOutcome:
        """Draw ``jobs`` on the processes (one is started if none runs); each idle process takes the next."""
        if not self._procs:
            self.start()
        drawn: dict[int, Path] = {}
        outcome = PlotOutcome([])
        todo = list(range(len(jobs)))
        deadline = time.monotonic() + timeout

        def give(plotter: _Plotter) -> None:
            plotter.job = todo.pop(0) if todo else None
            if plotter.job is not None:
                with contextlib.suppress(BrokenPipeError, OSError):
                    plotter.conn.send(("job", jobs[plotter.job]))

        while True:
            alive = list(self._procs)
            busy = [p for p in alive if p.job is not None or not p.ready]
            if not todo and not any(p.job is not None for p in alive):
                break  # a process still importing matplotlib is not waited for
            if not alive:
                for index in todo:
                    outcome.note(f"{jobs[index].path.name}: no plotting process left")
                break
            left = deadline - time.monotonic()
            if left <= 0:
                for index in todo + [p.job for p in alive if p.job is not None]:
                    outcome.note(f"{jobs[index].path.name}: not drawn within {timeout:g} s")
                break
            for conn in wait([p.conn for p in busy], timeout=min(left, 1.0)):
                plotter = next(p for p in busy if p.conn is conn)
                try:
                    kind, payload = plotter.conn.recv()
                except (EOFError, OSError):
                    plotter.process.join(timeout=2.0)
                    if plotter.job is not None:
                        code = plotter.process.exitcode
                        outcome.note(
                            f"{jobs[plotter.job].path.name}: the plotting process died (exit code {code})"
                        )
                    self._drop(plotter)
                    continue
                if kind == "ready":  # the rows once, then one job at a time
                    plotter.ready = True
                    with contextlib.suppress(BrokenPipeError, OSError):
                        plotter.conn.send(("request", request))
                    give(plotter)
                    continue
                assert plotter.job is not None
                if kind == "done":
                    drawn[plotter.job] = Path(payload)
                else:
                    outcome.note(str(payload))
                give(plotter)
        outcome.files = [drawn[i] for i in sorted(drawn)]
        return outcome

    def _drop(self, plotter: _Plotter) -> None:
        plotter.conn.close()
        self._procs.remove(plotter)

    def close(self) -> None:
        """Stop every plotting process."""
        for plotter in self._procs:
            with contextlib.suppress(BrokenPipeError, OSError):
                plotter.conn.send(None)
        for plotter in self._procs:
            end_process(plotter.process, plotter.conn, grace=2.0)
        self._procs.clear()
