"""Where a sweep's cases run: a local process pool, a Ray cluster, or this process.

Every backend groups the cases into tasks with :func:`trackctl.sweep.cases.plan_chunks` and runs
each case with :func:`trackctl.sweep.cases.run_case`, so the rows do not depend on the backend
(only ``wall_time_s`` and ``real_time_factor`` do).

``LocalPool``: worker processes forked from Python's fork server (``forkserver``), one pipe
each. The fork server is a fresh single-threaded process that imports numpy, MuJoCo and
trackctl once (:data:`FORKSERVER_PRELOAD`), and every worker is a fork of it: no import
cost per worker, and none of the driver's threads or locks (never a plain ``fork`` of the
driver, whose MuJoCo, rerun or BLAS threads may hold locks). The server lives as long as the
driver process, so later sweeps in one process start their workers in milliseconds. The driver never
waits for it to start: :meth:`LocalPool.prestart` launches it and a background thread asks it for the
workers while the driver validates the cases and runs the pilot. The driver sends a
chunk to an idle worker and receives one message per finished case, so rows arrive as they
finish. The pool also starts the sweep's plotting processes when a CPU is idle
(:mod:`trackctl.sweep.plotter`). A worker that dies (a crash in native code) costs only the case it
was running (status ``failed``, "worker process died"); the rest of its chunk is re-queued and a new
worker started. Workers ignore SIGINT: Ctrl-C reaches the driver only, which stops them.

``RayBackend``: each chunk is one Ray task (``num_cpus=1``). Ray's fixed cost per task
(~5 ms) is why chunks carry ~0.5 s of estimated work. With no address and no
``RAY_ADDRESS``, a private local Ray is started for the sweep (``num_cpus=workers``,
dashboard and usage stats off, every server on 127.0.0.1) and stopped after it; with an address,
``ray.init(address=...)`` connects to that cluster and never starts one.
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing as mp
import os
import signal
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from types import TracebackType
from typing import Any, Protocol

from trackctl.environment import PROCESS_ENV, missing_defaults
from trackctl.errors import ConfigError, TrackctlError
from trackctl.sweep.cases import (
    Estimate,
    Job,
    default_workers,
    failed_row,
    plan_chunks,
    run_case,
    run_chunk,
    warm_up,
)
from trackctl.sweep.plots import PlotJob
from trackctl.sweep.plotter import PlotOutcome, PlotRequest, Plotters, draw_here, end_process
from trackctl.sweep.spec import Case

OnRow = Callable[[dict[str, Any]], None]


class Backend(Protocol):
    """What :func:`trackctl.sweep.runner.run_sweep` needs from a backend."""

    label: str
    workers: int
    chunk_target_s: float
    started_at: float | None  # perf_counter when the first case started (None before run)

    def __enter__(self) -> Backend: ...

    def __exit__(self, *exc: object) -> None: ...

    def prestart(self, job: Job, n_cases: int) -> None:
        """Start what can be started before the cases are validated (never a simulation)."""
        ...

    def run(self, job: Job, cases: Sequence[Case], estimate: Estimate, on_row: OnRow) -> None:
        """Run every case; call ``on_row`` (in the driver) once per finished case."""
        ...

    def want_plots(self, n_plots: int) -> None:
        """The sweep will draw ``n_plots`` plots: prepare for them (a process that imports matplotlib
        while the cases run, when a CPU is spare), or nothing."""
        ...

    def draw_plots(self, request: PlotRequest, jobs: Sequence[PlotJob]) -> PlotOutcome:
        """Draw the plots (only once every row is on disk)."""
        ...


STARTUP_FAILURE = (
    "sweep worker processes exit before running a case (their error is printed above); common causes: "
    "trackctl does not import in a fresh process, or a script calls run_sweep without an "
    "`if __name__ == '__main__':` guard (the workers are spawned and import it)"
)


class WorkerStartupError(TrackctlError):
    """Worker processes die before they can run a case (e.g. trackctl not importable there)."""

    exit_code = 1


# ---------------------------------------------------------------- in this process


class SerialBackend:
    """Every case in this process, one after the other (debugging, tiny sweeps)."""

    label = "serial"
    workers = 1
    chunk_target_s = 0.0
    started_at: float | None = None

    def __enter__(self) -> SerialBackend:
        return self

    def __exit__(self, *exc: object) -> None:
        return None

    def prestart(self, job: Job, n_cases: int) -> None:
        """Nothing to start."""

    def run(self, job: Job, cases: Sequence[Case], estimate: Estimate, on_row: OnRow) -> None:
        """Run the cases in order."""
        warm_up(job)
        self.started_at = time.perf_counter()
        for case in cases:
            on_row(run_case(job, case))

    def want_plots(self, n_plots: int) -> None:
        """Plots are drawn in this process."""

    def draw_plots(self, request: PlotRequest, jobs: Sequence[PlotJob]) -> PlotOutcome:
        """In this process, one after the other (figures a test can inspect)."""
        return draw_here(request, jobs)


# ---------------------------------------------------------------- local process pool


def _worker_main(conn: Connection, job: Job) -> None:
    """A pool worker: receive chunks, send ("row", row) per case and ("done", None) per chunk."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    warm_up(job)
    conn.send(("ready", os.getpid()))
    while True:
        try:
            chunk = conn.recv()
        except (EOFError, OSError):
            return
        if chunk is None:
            return
        for case in chunk:
            conn.send(("row", run_case(job, case)))
        conn.send(("done", None))


#: Environment of a pool worker, for each variable the user has not set: that of every trackctl
#: process (:data:`trackctl.environment.PROCESS_ENV`): one BLAS/OpenMP thread (as Ray does for a
#: 1-CPU task) and no MuJoCo OpenGL context (workers never render; mujoco's import skips GLFW).
WORKER_ENV = PROCESS_ENV


@contextlib.contextmanager
def _worker_env() -> Iterator[None]:
    """:data:`WORKER_ENV` in the environment a child is started with (removed again here after).

    A worker is one process per core already; numpy's OpenBLAS threads on top of it would
    compete for the same cores. The variables are read when a child imports numpy and
    mujoco, so they are set while it is started.
    """
    added = missing_defaults()
    os.environ.update(added)
    try:
        yield
    finally:
        for var in added:
            os.environ.pop(var, None)


#: What the fork server imports once, so that a worker forked from it starts with numpy, MuJoCo
#: and trackctl loaded (~0.5 s of imports per worker with ``spawn``).
FORKSERVER_PRELOAD = ("trackctl.run", "trackctl.sweep.cases", "trackctl.sweep.backends")


@dataclass
class _Worker:
    process: Any  # multiprocessing.process.BaseProcess
    conn: Connection
    ready: bool = False
    chunk: list[Case] | None = None
    next: int = 0  # index in chunk of the case being run


class LocalPool:
    """``workers`` processes on this machine, forked from a fork server by default (see module doc)."""

    chunk_target_s = 0.05

    def __init__(self, workers: int, start_method: str = "forkserver") -> None:
        if workers < 1:
            raise ConfigError("--workers", f"must be >= 1, got {workers}")
        self.workers = workers
        self.label = f"local pool ({workers} worker{'s' if workers != 1 else ''})"
        self._forkserver = start_method == "forkserver"
        self._ctx: Any = mp.get_context(start_method)
        if self._forkserver:  # effective until this process's fork server starts
            self._ctx.set_forkserver_preload(list(FORKSERVER_PRELOAD))
        self._pool: list[_Worker] = []
        self._starter: threading.Thread | None = None
        self._start_error: BaseException | None = None
        self._plotters: Plotters | None = None
        self.started_at: float | None = None

    def __enter__(self) -> LocalPool:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self._join_starter(raise_error=False)
        if self._plotters is not None:
            self._plotters.close()
        self._stop(graceful=exc_type is None)

    def _start(self, job: Job) -> _Worker:
        parent, child = self._ctx.Pipe(duplex=True)
        process = self._ctx.Process(
            target=_worker_main, args=(child, job), daemon=True, name="trackctl-sweep"
        )
        if self._forkserver:  # the fork server's environment is the workers': set when it started
            process.start()
        else:
            with _worker_env():
                process.start()
        child.close()
        worker = _Worker(process, parent)
        self._pool.append(worker)
        return worker

    def _stop(self, *, graceful: bool) -> None:
        for worker in self._pool:
            if graceful and worker.process.is_alive():
                with contextlib.suppress(BrokenPipeError, OSError):
                    worker.conn.send(None)
        for worker in self._pool:
            end_process(worker.process, worker.conn, grace=5.0 if graceful else 0.0)
        self._pool.clear()

    def _spare_cpus(self) -> int:
        return max(0, default_workers() - self.workers)

    def want_plots(self, n_plots: int) -> None:
        """Draw the plots in up to ``n_plots`` processes (at most one per CPU), each started when a CPU
        is spare: the first while the driver waits for its workers (or at once if the pool leaves a CPU
        free), more as workers run out of cases (:mod:`trackctl.sweep.plotter`)."""
        if n_plots > 0 and self._plotters is None:
            self._plotters = Plotters(self._ctx, min(n_plots, default_workers()))

    def prestart(self, job: Job, n_cases: int) -> None:
        """Start the workers without waiting for them: the driver validates the cases meanwhile.

        The fork server is launched here (it then imports numpy, MuJoCo and trackctl, ~0.5 s, on
        another CPU); a background thread asks it for the workers, which blocks until it is ready.
        """
        self._join_starter()
        missing = min(self.workers, n_cases) - len(self._pool)
        if missing <= 0:
            return
        if not self._forkserver:  # spawn / fork: started here, in this thread
            for _ in range(missing):
                self._start(job)
            return
        from multiprocessing import forkserver

        with _worker_env():  # the fork server's environment, hence every worker's (unless already up)
            forkserver.ensure_running()

        def start() -> None:
            try:
                for _ in range(missing):
                    self._start(job)
            except BaseException as exc:  # said by the driver's thread in run()
                self._start_error = exc

        self._starter = threading.Thread(target=start, name="trackctl-sweep-start", daemon=True)
        self._starter.start()

    def _join_starter(self, *, raise_error: bool = True) -> None:
        if self._starter is not None:
            self._starter.join()
            self._starter = None
        error, self._start_error = self._start_error, None
        if error is not None and raise_error:
            raise error

    def draw_plots(self, request: PlotRequest, jobs: Sequence[PlotJob]) -> PlotOutcome:
        """On the plotting processes (started now if none is), two plots at once when two run."""
        self._join_starter(raise_error=False)
        if self._plotters is None:
            self.want_plots(len(jobs))
        assert self._plotters is not None
        return self._plotters.draw(request, jobs)

    def run(self, job: Job, cases: Sequence[Case], estimate: Estimate, on_row: OnRow) -> None:
        """Dispatch chunks to idle workers until every case has a row."""
        chunks = plan_chunks(cases, estimate, self.workers, self.chunk_target_s)
        pending: deque[list[Case]] = deque(list(c) for c in chunks if c)
        startup_failures = 0
        self.started_at = None
        run_start = time.perf_counter()

        def dispatch(worker: _Worker) -> None:
            worker.chunk, worker.next = (pending.popleft(), 0) if pending else (None, 0)
            if worker.chunk is not None:
                # a worker that already died: its pipe reads EOF below and it counts as lost
                with contextlib.suppress(BrokenPipeError, OSError):
                    worker.conn.send(worker.chunk)
            elif self._plotters is not None and worker.process.is_alive():
                self._plotters.start(1)  # a CPU is spare from now on: matplotlib's import can use it

        self.prestart(job, len(cases))
        starting = self._starter is not None and self._starter.is_alive()
        if self._plotters is not None and not self._plotters and (starting or self._spare_cpus()):
            # the driver now waits for its workers (or the pool leaves a CPU free): matplotlib's import
            # can have a CPU; a fresh interpreter, the fork server being busy with the workers
            self._plotters.start(1, spawn=True)
        self._join_starter()
        for worker in list(self._pool):
            dispatch(worker)
        while True:
            busy = [w for w in self._pool if w.chunk is not None]
            if not busy:
                if not pending:
                    return
                for worker in [w for w in self._pool if w.process.is_alive()] or [self._start(job)]:
                    dispatch(worker)
                continue
            for conn in wait([w.conn for w in busy], timeout=1.0):
                worker = next(w for w in busy if w.conn is conn)
                try:
                    kind, payload = worker.conn.recv()
                except (EOFError, OSError):
                    if not worker.ready:
                        startup_failures += 1
                        if startup_failures >= 3:
                            raise WorkerStartupError(STARTUP_FAILURE) from None
                    self._lost(worker, job, pending, on_row)
                    if pending:
                        dispatch(self._start(job))
                    continue
                if kind == "ready":
                    worker.ready = True
                    startup_failures = 0
                    if self.started_at is None:  # the first case starts now (or started at run())
                        self.started_at = max(run_start, time.perf_counter())
                elif kind == "row":
                    worker.next += 1
                    on_row(payload)
                elif kind == "done":
                    dispatch(worker)

    def _lost(self, worker: _Worker, job: Job, pending: deque[list[Case]], on_row: OnRow) -> None:
        """A worker died: its current case failed, the rest of its chunk goes back in the queue."""
        worker.process.join(timeout=2.0)
        code = worker.process.exitcode
        chunk = worker.chunk or []
        worker.chunk = None
        self._pool.remove(worker)
        worker.conn.close()
        if worker.ready and worker.next < len(chunk):
            on_row(
                failed_row(
                    chunk[worker.next], f"worker process died (exit code {code}) while running this case"
                )
            )
            rest = chunk[worker.next + 1 :]
        else:
            rest = chunk
        if rest:
            pending.appendleft(rest)


# ---------------------------------------------------------------- Ray


def ray_available() -> bool:
    """True if Ray can be imported (without importing it)."""
    import importlib.util

    try:
        return importlib.util.find_spec("ray") is not None
    except (ImportError, ValueError):  # ray in sys.modules as None (blocked) or without a spec
        return False


def _host_port(address: str) -> tuple[str, int | None]:
    rest = address.split("://", 1)[-1].rstrip("/")
    host, sep, port = rest.rpartition(":")
    if not sep:
        return rest, None
    return host.strip("[]"), int(port) if port.isdigit() else None


def _is_loopback(address: str | None) -> bool:
    if address is None:
        return False
    host = _host_port(address)[0]
    return host in ("localhost", "::1") or host.startswith("127.")


def _check_reachable(address: str) -> None:
    """Fail fast on an address nobody listens on (``ray.init`` would retry for minutes)."""
    import socket

    host, port = _host_port(address)
    if port is None or address == "auto":
        return
    try:
        with socket.create_connection((host, port), timeout=5.0):
            pass
    except OSError as exc:
        raise ConfigError(
            "--ray-address",
            f"cannot reach a Ray head at {address}: {exc.strerror or exc} (is `ray start --head` running?)",
        ) from None


def require_ray() -> None:
    """ConfigError (exit 2) with the install command if Ray cannot be imported."""
    if not ray_available():
        raise ConfigError("--ray", "Ray is not installed; pip install 'trackctl[ray]' (or pip install ray)")


#: What starting and stopping a private local Ray costs [s]: ~5.6 s to start and ~1.5 s to stop on the
#: project's 2-vCPU development machine (Ray 2.61); a sweep whose cases need less computing than this
#: is said to be too small for ``--ray`` (:func:`ray_startup_warning`).
RAY_LOCAL_STARTUP_S = 7.0


def ray_startup_warning(n_cases: int, work_s: float, cpus: int, startup_s: float | None = None) -> str | None:
    """The one-line warning for a sweep too small to repay starting a local Ray, or None.

    ``work_s``: the cases' estimated computing time on one CPU (the pilot's cost per case × cases);
    spread over ``cpus``, it is compared with ``startup_s`` (default :data:`RAY_LOCAL_STARTUP_S`).
    """
    startup_s = RAY_LOCAL_STARTUP_S if startup_s is None else startup_s
    need = work_s / max(cpus, 1)
    if need >= startup_s:
        return None
    cases = f"{n_cases} cases need" if n_cases != 1 else "1 case needs"
    on = f"{cpus} CPU{'s' if cpus != 1 else ''}"
    return (
        f"--ray without --ray-address starts a local Ray, which takes ~{startup_s:.0f} s to start and stop, "
        f"more than the {cases} (~{need:.2g} s on {on}): the local "
        "pool (no --ray) finishes sooner; --ray-address ADDR uses a running cluster"
    )


class RayBackend:
    """Chunks as Ray tasks on an existing cluster, or on a local Ray started for the sweep."""

    chunk_target_s = 0.5

    def __init__(self, address: str | None = None, workers: int | None = None) -> None:
        require_ray()
        self.address = address or os.environ.get("RAY_ADDRESS") or None
        if self.address is not None and self.address.strip().lower() == "local":
            raise ConfigError(
                "--ray-address", "'local' would start a new Ray instead of connecting to a running one; "
                "leave --ray-address (and RAY_ADDRESS) out for a private local Ray"
            )  # fmt: skip
        self.requested_workers = workers
        self.workers = 0
        self.label = "ray"
        self._owned = False
        self._ray: Any = None
        self._warming: list[Any] = []  # refs of the warm-up tasks (kept until the sweep ends)
        self.started_at: float | None = None

    def __enter__(self) -> RayBackend:
        return self

    @property
    def starts_local_ray(self) -> bool:
        """True if :meth:`start` will start a private local Ray (no address, no session in this process)."""
        if self.address is not None or self._ray is not None:
            return False
        ray = sys.modules.get("ray")
        return ray is None or not ray.is_initialized()

    @property
    def local_cpus(self) -> int:
        """The CPUs a private local Ray gets (``--workers``, default every core)."""
        return self.requested_workers or default_workers()

    def want_plots(self, n_plots: int) -> None:
        """Plots are drawn in the driver's process."""

    def draw_plots(self, request: PlotRequest, jobs: Sequence[PlotJob]) -> PlotOutcome:
        """In this process, one after the other."""
        return draw_here(request, jobs)

    def prestart(self, job: Job, n_cases: int) -> None:
        """Warm Ray's workers (imports) while the cases are validated, if Ray is already up.

        Ray itself is never started here: it starts (seconds) only once every case is known to
        be valid. With a session already up (:meth:`start`, or the caller's own), one warm-up
        task per CPU imports trackctl and the base controller in the workers meanwhile, as the
        local pool's workers do while they start.
        """
        if self._ray is None:
            return
        warm = self._ray.remote(num_cpus=1)(warm_up)
        self._warming = [warm.remote(job) for _ in range(min(self.workers, n_cases))]

    def start(self) -> RayBackend:
        """Start (or connect to) Ray now rather than at the first :meth:`run`."""
        if self._ray is None:
            self._connect()
        return self

    def _connect(self) -> None:
        local = self.address is None
        os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
        if self.address is not None:
            _check_reachable(self.address)
        if (local or _is_loopback(self.address)) and "ray" not in sys.modules:
            # On Linux Ray replaces 127.0.0.1 by the host's routable address, even for a one-node
            # cluster; with this (read when ray is imported) a local Ray binds 127.0.0.1 only,
            # and a driver can reach a head started with --node-ip-address=127.0.0.1.
            os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
        import ray

        self._ray = ray
        if ray.is_initialized():  # the caller's own session (a notebook): use it, leave it running
            self._owned = False
        elif local:
            cpus = self.local_cpus
            ray.init(
                address="local",
                num_cpus=cpus,
                include_dashboard=False,
                log_to_driver=False,
                logging_level=logging.WARNING,
                _node_ip_address="127.0.0.1",
            )
            self._owned = True
        else:
            try:
                ray.init(address=self.address, log_to_driver=False, logging_level=logging.WARNING)
            except (ConnectionError, RuntimeError, ValueError) as exc:
                text = str(exc).strip().splitlines()
                raise ConfigError(
                    "--ray-address",
                    f"cannot connect to the Ray cluster at {self.address}: {text[0] if text else exc}",
                ) from None
            self._owned = True
        self.workers = max(1, int(ray.cluster_resources().get("CPU", 1)))
        where = "local Ray" if local else f"Ray cluster {self.address}"
        self.label = f"{where} ({self.workers} CPU{'s' if self.workers != 1 else ''})"

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        if self._ray is not None and self._owned:
            self._ray.shutdown()

    def run(self, job: Job, cases: Sequence[Case], estimate: Estimate, on_row: OnRow) -> None:
        """Submit every chunk as a task; hand rows over as tasks finish."""
        ray = self.start()._ray
        self.started_at = time.perf_counter()
        chunks = plan_chunks(cases, estimate, self.workers, self.chunk_target_s)
        task = ray.remote(num_cpus=1, max_retries=1)(run_chunk)
        job_ref = ray.put(job)
        pending: dict[Any, Sequence[Case]] = {
            task.remote(job_ref, list(chunk)): chunk for chunk in chunks if chunk
        }
        try:
            while pending:
                done, _ = ray.wait(list(pending), num_returns=1, timeout=1.0)
                for ref in done:
                    chunk = pending.pop(ref)
                    try:
                        rows = ray.get(ref)
                    except Exception as exc:  # the task, not a case, failed: a lost worker or node
                        text = str(exc).strip().splitlines()
                        message = f"Ray task failed: {type(exc).__name__}: {text[0] if text else ''}"
                        rows = [failed_row(case, message) for case in chunk]
                    for row in rows:
                        on_row(row)
        except BaseException:
            for ref in pending:
                ray.cancel(ref, force=True)
            raise
