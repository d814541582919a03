"""``run_sweep``: validate every case, run them on a backend, write ``results.parquet`` and the plots."""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import math
import os
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from trackctl.errors import ConfigError, TrackctlError, TrackctlWarning
from trackctl.output.progress import ProgressBar
from trackctl.sweep.cases import Job, default_workers, flatten_metrics, one_line, pilot_estimate
from trackctl.sweep.spec import (
    RESOLVED_FILE,
    RESULTS_FILE,
    STATUSES,
    BackendName,
    Case,
    PlotSpec,
    Range,
    Sampling,
    SweepSpec,
    canonical,
    case_error,
    describe_case,
    expand_cases,
    load_sweep,
    parse_sweep,
    unset_keys,
)


@dataclass(frozen=True)
class Validated:
    """The cases of a sweep, checked: ``seed`` and ``steps`` filled in, and what the first case says
    of every case's kind: its controller's parameter units and its simulated duration [s]."""

    cases: list[Case]
    units: dict[str, str]
    duration: float


def validate_cases(spec: SweepSpec, cases: Sequence[Case]) -> Validated:
    """Load every case's scenario and build its controller; raise the first ConfigError.

    The units are the first case's controller's (:meth:`~trackctl.controller.Controller.parameter_units`).
    Compiled plants are cached by their robot, drives and sim sections, so a gain sweep compiles the
    model once.
    """
    from trackctl.run import make_controller
    from trackctl.scenario.build import build_robot
    from trackctl.scenario.schema import apply_overrides, parse_scenario

    base = unset_keys(spec.base, spec.unset)
    plants: dict[str, Any] = {}
    out: list[Case] = []
    units: dict[str, str] | None = None
    duration = 0.0
    for case in cases:
        try:
            raw = apply_overrides(base, case.overrides)
            scenario = parse_scenario(raw, spec.base_source)
            key = canonical([raw.get("robot"), raw.get("drives"), raw.get("sim")])
            if key not in plants:
                plants[key] = build_robot(scenario)
            controller = make_controller(scenario, plants[key])
        except ConfigError as exc:
            raise case_error(spec, case, len(cases), exc) from None
        except TrackctlError:
            raise
        except Exception as exc:  # a controller's own constructor failing on a value
            where = f"case {case.index + 1} of {len(cases)}: {describe_case(case)}"
            raise ConfigError("", f"cannot build case ({where}): {type(exc).__name__}: {exc}") from None
        if units is None:
            units, duration = controller.parameter_units(), scenario.sim.duration
        steps = round(scenario.sim.duration / scenario.sim.timestep)
        out.append(replace(case, seed=scenario.sim.seed, steps=steps))
    return Validated(out, units or {}, duration)


# ---------------------------------------------------------------- results table


def _column(values: list[Any]) -> Any:
    import pyarrow as pa

    present = [v for v in values if v is not None]
    if all(isinstance(v, bool) for v in present) and present:
        return pa.array(values, type=pa.bool_())
    if all(isinstance(v, int) and not isinstance(v, bool) for v in present) and present:
        return pa.array(values, type=pa.int64())
    if all(isinstance(v, int | float) and not isinstance(v, bool) for v in present) and present:
        return pa.array([None if v is None else float(v) for v in values], type=pa.float64())
    return pa.array(
        [None if v is None else v if isinstance(v, str) else json.dumps(v) for v in values], type=pa.string()
    )


def rows_to_table(rows: Sequence[Mapping[str, Any]], axes: Sequence[str] = ()) -> Any:
    """A pyarrow table, one row per case in case order: ids, axes, seed, status, then metrics."""
    import pyarrow as pa

    ordered = sorted(rows, key=lambda r: int(r["case_index"]))
    leading = ["case_id", "case_index", *axes, "seed", "status", "error", "warnings", "wall_time_s"]
    names = list(leading)
    for row in ordered:
        names.extend(k for k in row if k not in names)
    columns = {name: _column([row.get(name) for row in ordered]) for name in names}
    return pa.table(columns)


def write_results(
    path: Path, rows: Sequence[Mapping[str, Any]], axes: Sequence[str], name: str, *, sync: bool = False
) -> None:
    """Rewrite ``results.parquet`` atomically (temp file + rename): a reader never sees half a file.

    ``sync``: the file's data and then the directory entry are flushed to disk (``fsync``) before this
    returns, so the table survives a crash or a power cut from then on (the final write, before the
    plots).
    """
    import pyarrow.parquet as pq

    table = rows_to_table(rows, axes)
    meta = dict(table.schema.metadata or {})
    meta[b"trackctl.sweep"] = json.dumps({"name": name, "axes": list(axes)}).encode()
    table = table.replace_schema_metadata(meta)
    tmp = path.with_name(f".{path.name}.tmp")
    pq.write_table(table, tmp)
    if sync:
        _fsync(tmp)
    os.replace(tmp, path)
    if sync:
        _fsync(path.parent, directory=True)


def _fsync(path: Path, *, directory: bool = False) -> None:
    """Flush ``path`` (a file, or a directory's entries) to disk; a file system that cannot sync a
    directory is left at that."""
    try:
        fd = os.open(path, os.O_RDONLY)  # a directory opens read-only too (POSIX)
    except OSError:
        if directory:
            return
        raise
    try:
        os.fsync(fd)
    except OSError:
        if not directory:
            raise
    finally:
        os.close(fd)


#: Every finished row, appended and flushed to disk as it arrives (``results.parquet`` is rewritten
#: at most every second): a crash, a kill or a full disk loses at most the rows in flight. Read back by
#: ``--resume``; removed once ``results.parquet`` holds every row.
JOURNAL_FILE = "results.rows.jsonl"


def append_row(path: Path, row: Mapping[str, Any]) -> None:
    """Append ``row`` to the journal at ``path`` as one JSON line, flushed and synced."""
    append_rows(path, [row])


def append_rows(path: Path, rows: Sequence[Mapping[str, Any]]) -> None:
    """Append ``rows`` to the journal at ``path``, one JSON line each, then flush and sync once."""
    text = "".join(json.dumps(dict(row), default=_plain, allow_nan=True) + "\n" for row in rows)
    with path.open("a", encoding="utf-8") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())


class ResultsWriter:
    """The rows of a running sweep to disk, in a thread of its own, so the driver (which hands the
    workers their cases) never waits for the disk: each row goes to the journal as it arrives (the rows
    that came in meanwhile appended together, flushed and synced: ~4 ms each on the development
    machine, per batch instead of per row), and ``results.parquet`` is rewritten at most once a second.
    pyarrow is imported here first, while the driver waits for its workers. A kill -9 loses the cases
    in flight and the rows of the last few milliseconds; an error (a full disk) is raised by the next
    :meth:`add` or by :meth:`close`."""

    def __init__(self, out: Path, rows: Mapping[str, dict[str, Any]], axes: Sequence[str], name: str) -> None:
        import queue
        import threading

        self._journal, self._results = out / JOURNAL_FILE, out / RESULTS_FILE
        self._rows = dict(rows)  # the writer's own copy: the driver's dict is never read from here
        self._axes, self._name = tuple(axes), name
        self._queue: queue.SimpleQueue[dict[str, Any] | None] = queue.SimpleQueue()
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._loop, name="trackctl-sweep-results", daemon=True)
        self._thread.start()

    def add(self, row: dict[str, Any]) -> None:
        """Queue a finished row (returns at once)."""
        if self._error is not None:
            raise self._error
        self._queue.put(dict(row))

    def close(self) -> None:
        """Write what is queued, stop the thread; raise its error if it had one."""
        self._queue.put(None)
        self._thread.join()
        if self._error is not None:
            raise self._error

    def _loop(self) -> None:
        import queue

        import pyarrow.parquet  # noqa: F401 - imported now, while the driver waits for its workers

        last_write = time.perf_counter()
        done = False
        while not done:
            batch = []
            item = self._queue.get()
            while True:
                if item is None:
                    done = True
                else:
                    batch.append(item)
                try:
                    item = self._queue.get_nowait()
                except queue.Empty:
                    break
            try:
                if batch:
                    append_rows(self._journal, batch)
                    self._rows.update((str(r["case_id"]), r) for r in batch)
                if batch and not done and time.perf_counter() - last_write > 1.0:
                    write_results(self._results, list(self._rows.values()), self._axes, self._name)
                    last_write = time.perf_counter()
            except BaseException as exc:  # said in the driver's thread
                self._error = exc
                return


def _plain(value: Any) -> Any:
    """numpy scalars and arrays as Python numbers and lists (for the journal)."""
    import numpy as np

    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return str(value)


def read_journal(path: Path) -> list[dict[str, Any]]:
    """The journal's rows (a last line cut short by a kill is skipped)."""
    rows = []
    for line in path.read_text(encoding="utf-8").splitlines():
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            continue  # the line being written when the process died
        if isinstance(row, dict) and "case_id" in row:
            rows.append(row)
    return rows


def read_results(path: Path) -> list[dict[str, Any]]:
    """The rows of an existing ``results.parquet``."""
    import pyarrow.parquet as pq

    try:
        rows: list[dict[str, Any]] = pq.read_table(path).to_pylist()
    except Exception as exc:
        raise ConfigError("--out", f"cannot read {path}: {one_line(exc)}") from None
    if rows and "case_id" not in rows[0]:
        raise ConfigError("--out", f"{path} is not a trackctl sweep table (no case_id column)")
    return rows


# ---------------------------------------------------------------- progress


# ---------------------------------------------------------------- the sweep


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C during a sweep; every finished row is in ``path``."""

    def __init__(self, done: int, total: int, path: Path) -> None:
        super().__init__(f"interrupted: {done} of {total} cases in {path}")
        self.done, self.total, self.path = done, total, path


@dataclass(frozen=True)
class SweepResult:
    """What a sweep produced: one row per case (in case order) and where the files went."""

    spec: SweepSpec
    cases: tuple[Case, ...]
    rows: tuple[dict[str, Any], ...]
    out_dir: Path
    results_path: Path
    plots: tuple[Path, ...]
    n_run: int  # cases simulated by this call (the others were resumed from results.parquet)
    backend: str
    workers: int
    wall_time_s: float
    plot_error: str | None = None  # why some plots were not drawn (one line), else None
    #: Where the time went [s]: ``validate_s``, ``pilot_s``, ``wait_s`` (for the first worker, once the
    #: driver is ready), ``cases_s`` (first case started to last row received: the case execution),
    #: ``results_s`` (the final, synced write), ``plots_s``, ``total_s``.
    timings: Mapping[str, float] = field(default_factory=dict)

    @property
    def warnings(self) -> list[tuple[str, int]]:
        """Each distinct hint the cases gave (:class:`~trackctl.errors.TrackctlWarning`) with the number
        of cases that gave it, in case order."""
        counted: dict[str, int] = {}
        for row in self.rows:
            for hint in str(row.get("warnings") or "").split(" | "):
                if hint:
                    counted[hint] = counted.get(hint, 0) + 1
        return list(counted.items())

    @property
    def counts(self) -> dict[str, int]:
        """Rows per status (ok, diverged, failed)."""
        out = dict.fromkeys(STATUSES, 0)
        for row in self.rows:
            out[row["status"]] = out.get(row["status"], 0) + 1
        return out

    def table(self) -> Any:
        """The results as a pyarrow table (``.to_pandas()`` if pandas is installed)."""
        return rows_to_table(self.rows, self.spec.axes)


def default_sweep_dir(name: str) -> Path:
    """``runs/sweep-<name>-<timestamp>/`` under the working directory."""
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    return Path("runs") / f"sweep-{name}-{stamp}"


def _prepare_out(
    out: Path, cases: Sequence[Case], *, resume: bool, overwrite: bool
) -> dict[str, dict[str, Any]]:
    """Check ``out`` (reading only: nothing is written before the backend is up); return the rows to
    keep (by case_id) when resuming."""
    if out.exists() and not out.is_dir():
        raise ConfigError("--out", f"{out} exists and is not a directory")
    path, journal = out / RESULTS_FILE, out / JOURNAL_FILE
    if not path.exists() and not journal.exists():
        return {}
    if not resume:
        if overwrite:  # the old journal goes when this sweep writes its first file
            return {}
        raise ConfigError(
            "--out", f"{out} already holds sweep results ({RESULTS_FILE}); pass --resume to continue it, "
            "--overwrite to start again, or choose another --out"
        )  # fmt: skip
    by_id = {c.case_id: c for c in cases}
    kept: dict[str, dict[str, Any]] = {}
    foreign = 0
    found = read_results(path) if path.exists() else []
    if journal.exists():  # rows finished after the last rewrite of results.parquet
        found += read_journal(journal)
    for row in found:
        case = by_id.get(str(row.get("case_id")))
        if case is None:
            foreign += 1
            continue
        row["case_index"] = case.index
        kept[case.case_id] = row
    if foreign:
        raise ConfigError(
            "--out", f"{path} holds {foreign} row(s) of cases that are not in this sweep (the sweep file or "
            "its base scenario changed?); choose another --out or pass --overwrite"
        )  # fmt: skip
    return kept


def make_backend(
    backend: BackendName, workers: int | None, ray_address: str | None
) -> Any:  # trackctl.sweep.backends.Backend
    """The backend by name (``local`` process pool, ``ray``, or in-process ``serial``)."""
    from trackctl.sweep import backends as sweep_backends

    if backend == "local":
        return sweep_backends.LocalPool(workers or default_workers())
    if backend == "ray":
        return sweep_backends.RayBackend(ray_address, workers)
    if backend == "serial":
        return sweep_backends.SerialBackend()
    raise ConfigError("backend", f"expected one of local, ray, serial, got {backend!r}")


def run_sweep(
    spec: SweepSpec | str | Path | Mapping[str, Any],
    *,
    out_dir: str | Path | None = None,
    backend: BackendName = "local",
    workers: int | None = None,
    ray_address: str | None = None,
    resume: bool = False,
    overwrite: bool = False,
    keep_runs: bool = False,
    progress: bool = True,
    plots: bool = True,
    on_row: Callable[[Mapping[str, Any]], None] | None = None,
) -> SweepResult:
    """Validate every case, run the ones not done yet, write ``results.parquet`` and plots.

    ``backend``: ``local`` (a process pool of ``workers``, default all CPUs), ``ray`` (tasks on
    the cluster at ``ray_address``, default ``RAY_ADDRESS``, else a local Ray with ``workers``
    CPUs) or ``serial`` (in this process, for debugging). ``resume``: keep the rows of
    ``out_dir/results.parquet`` whose status is ok or diverged and run the rest. ``keep_runs``:
    each case writes its run directory ``out_dir/runs/<case_id>/``. Results are rewritten
    atomically as cases finish; Ctrl-C raises :class:`SweepInterrupted` after writing them.

    Order: the pool's workers start (in the background) while the cases are validated and the pilot
    runs; Ray is started or connected to after that, and nothing is written to ``out_dir`` before
    (a bad ``ray_address`` leaves it as it was). The plots are drawn once ``results.parquet`` holds
    every row and is synced to disk; a plot that fails is a :class:`~trackctl.errors.TrackctlWarning`
    (``plot_error``), never a lost result.
    """
    started = time.perf_counter()
    timings: dict[str, float] = {}
    if workers is not None and workers < 1:
        raise ConfigError("--workers", f"must be >= 1, got {workers}")
    if backend == "ray":
        from trackctl.sweep.backends import require_ray

        require_ray()
    sweep = spec if isinstance(spec, SweepSpec) else load_sweep(spec)
    expanded = expand_cases(sweep)
    if not expanded:
        raise ConfigError("", "the sweep has no cases")
    out = Path(out_dir) if out_dir is not None else default_sweep_dir(sweep.name)
    kept = _prepare_out(out, expanded, resume=resume, overwrite=overwrite)
    rows: dict[str, dict[str, Any]] = dict(kept)
    todo_ids = {
        c.case_id for c in expanded if c.case_id not in kept or kept[c.case_id].get("status") == "failed"
    }
    runs_dir = out / "runs" if keep_runs else None
    job = Job(unset_keys(sweep.base, sweep.unset), sweep.base_source, str(runs_dir) if runs_dir else None)
    axes = sweep.axes
    results_path = out / RESULTS_FILE
    engine = make_backend(backend, workers, ray_address) if todo_ids else None
    backend_label, n_workers = backend, 0
    plot_jobs = _planned_plots(sweep, expanded, out) if plots else []

    with engine if engine is not None else contextlib.nullcontext():
        if engine is not None:  # the pool's workers start while the cases are validated
            engine.want_plots(len(plot_jobs))
            engine.prestart(job, len(todo_ids))
        mark = time.perf_counter()
        validated = validate_cases(sweep, expanded)  # a bad case: ConfigError, nothing simulated
        timings["validate_s"] = time.perf_counter() - mark
        cases, units = validated.cases, validated.units
        todo = [c for c in cases if c.case_id in todo_ids]
        estimate = None
        if engine is not None and todo:
            mark = time.perf_counter()
            estimate, pilot_metrics = pilot_estimate(job, todo[0], validated.duration)
            timings["pilot_s"] = time.perf_counter() - mark
            _check_plot_metrics(sweep.plot, pilot_metrics)
            if backend == "ray":  # connected before anything is written: a bad address leaves --out alone
                _warn_if_too_small_for_ray(engine, todo, estimate)
                engine.start()

        out.mkdir(parents=True, exist_ok=True)
        if overwrite and not resume:
            (out / JOURNAL_FILE).unlink(missing_ok=True)
        if runs_dir is not None:
            runs_dir.mkdir(exist_ok=True)
        from trackctl.scenario.schema import dump_yaml

        (out / RESOLVED_FILE).write_text(dump_yaml(sweep.to_mapping()), encoding="utf-8")
        # the runs' progress bar over the cases: done, rate and ETA, the diverged and failed as its note
        skipped = len(cases) - len(todo)
        bar = ProgressBar(len(todo), label="sweep", unit="cases", rate_scale=1.0, rate_unit="cases/s",
                          enabled=None if progress else False, delay=0.0)  # fmt: skip
        counts = dict.fromkeys(STATUSES, 0)
        last_row = 0.0
        writer: ResultsWriter | None = None

        def record(row: dict[str, Any]) -> None:
            nonlocal last_row
            last_row = time.perf_counter()
            rows[str(row["case_id"])] = row
            assert writer is not None
            writer.add(row)  # journalled and rewritten by the writer's thread: no disk wait here
            counts[str(row["status"])] = counts.get(str(row["status"]), 0) + 1
            resumed = f"  ({skipped} resumed)" if skipped else ""
            bar.describe(f"diverged {counts['diverged']}  failed {counts['failed']}{resumed}")
            bar.update(sum(counts.values()))
            if on_row is not None:
                on_row(row)

        if engine is not None and todo:
            assert estimate is not None
            writer = ResultsWriter(out, rows, axes, sweep.name)
            run_called = time.perf_counter()
            try:
                engine.run(job, todo, estimate, record)
            except KeyboardInterrupt:
                bar.close()
                with contextlib.suppress(Exception):  # the journal holds what it could write
                    writer.close()
                write_results(results_path, list(rows.values()), axes, sweep.name, sync=True)
                raise SweepInterrupted(len(rows), len(cases), results_path) from None
            except BaseException:
                with contextlib.suppress(Exception):
                    writer.close()
                raise
            finally:
                bar.close()
            writer.close()
            backend_label, n_workers = engine.label, engine.workers
            if engine.started_at is not None:
                timings["wait_s"] = max(0.0, engine.started_at - run_called)
                timings["cases_s"] = max(0.0, last_row - engine.started_at)
        mark = time.perf_counter()
        write_results(results_path, list(rows.values()), axes, sweep.name, sync=True)
        (out / JOURNAL_FILE).unlink(missing_ok=True)  # results.parquet now holds every row, on disk
        timings["results_s"] = time.perf_counter() - mark

        ordered = tuple(sorted(rows.values(), key=lambda r: int(r["case_index"])))
        mark = time.perf_counter()
        outcome = None
        if plot_jobs:  # only now: a plot that fails (or a plotting process that dies) loses no result
            from trackctl.sweep.plots import plan_plots
            from trackctl.sweep.plotter import PlotRequest, draw_here

            jobs = plan_plots(
                ordered, axes, out, metrics=sweep.plot.metrics, x=sweep.plot.x, hue=sweep.plot.hue
            )
            request = PlotRequest(ordered, sweep.name, axis_units(axes, units, sweep.plot.units))
            try:
                outcome = engine.draw_plots(request, jobs) if engine is not None else draw_here(request, jobs)
            except KeyboardInterrupt:
                raise SweepInterrupted(len(rows), len(cases), results_path) from None
        timings["plots_s"] = time.perf_counter() - mark
    plot_error = None
    if outcome is not None and outcome.error is not None:
        total = outcome.failed + len(outcome.files)
        plot_error = f"{outcome.failed} of {total} plots not drawn ({outcome.error})"
        warnings.warn(f"{plot_error}; {results_path} is complete", TrackctlWarning, stacklevel=2)
    timings["total_s"] = time.perf_counter() - started
    return SweepResult(
        spec=sweep,
        cases=tuple(cases),
        rows=ordered,
        out_dir=out,
        results_path=results_path,
        plots=tuple(outcome.files) if outcome is not None else (),
        n_run=len(todo),
        backend=backend_label,
        workers=n_workers,
        wall_time_s=timings["total_s"],
        plot_error=plot_error,
        timings=timings,
    )


def _planned_plots(sweep: SweepSpec, cases: Sequence[Case], out: Path) -> list[Any]:
    """The plots the sweep will draw, known from its cases' axis values before anything runs."""
    from trackctl.sweep.cases import case_row
    from trackctl.sweep.plots import plan_plots

    rows = [case_row(c) for c in cases]
    return plan_plots(rows, sweep.axes, out, metrics=sweep.plot.metrics, x=sweep.plot.x, hue=sweep.plot.hue)


def _warn_if_too_small_for_ray(engine: Any, todo: Sequence[Case], estimate: Any) -> None:
    """One warning when a private local Ray would take longer to start than the cases to run."""
    from trackctl.sweep.backends import ray_startup_warning

    if not engine.starts_local_ray:
        return
    text = ray_startup_warning(len(todo), sum(estimate.cost(c) for c in todo), engine.local_cpus)
    if text is not None:
        warnings.warn(text, TrackctlWarning, stacklevel=3)


# ---------------------------------------------------------------- the summary


@dataclass(frozen=True)
class Best:
    """The sweep's best case by a metric, among the cases known to be within their drives' rating.

    ``feasible``: True, ``row`` is within the rating; None, no case's rating is known (drives without
    voltage or current limit): ``row`` is the lowest ok case, its feasibility unknown; False, no ok case
    is within the rating: ``row`` is None and ``lowest`` the lowest regardless. ``left_out``: ok cases
    not considered (out of rating, or of unknown rating while others are known).
    """

    metric: str
    row: Mapping[str, Any] | None
    feasible: bool | None
    lowest: Mapping[str, Any] | None
    left_out: int = 0


def best_case(rows: Sequence[Mapping[str, Any]], metric: str) -> Best | None:
    """The lowest ``metric`` among ok rows within the drives' rating (``within_rating``); None if no ok
    row has the metric."""
    ok = [
        r for r in rows if r.get("status") == "ok" and _is_number(r.get(metric)) and math.isfinite(r[metric])
    ]
    if not ok:
        return None

    def lowest(group: Sequence[Mapping[str, Any]]) -> Mapping[str, Any]:
        return min(group, key=lambda r: float(r[metric]))

    within = [r for r in ok if r.get("within_rating") is True]
    unknown = [r for r in ok if r.get("within_rating") is None]
    if within:
        return Best(metric, lowest(within), True, lowest(ok), len(ok) - len(within))
    if unknown and len(unknown) == len(ok):
        return Best(metric, lowest(ok), None, lowest(ok), 0)
    return Best(metric, None, False, lowest(ok), len(ok))


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _at(row: Mapping[str, Any], axes: Sequence[str]) -> str:
    values = ", ".join(f"{k}={row.get(k)!r}" for k in axes if k in row)
    return f"{values or 'the base scenario'} (case {row['case_id']})"


def _needs(row: Mapping[str, Any]) -> str:
    """``3200 V and 80 A peak``."""
    parts = [f"{float(row[k]):.4g} {u}" for k, u in (("peak_voltage", "V"), ("peak_current", "A"))
             if _is_number(row.get(k))]  # fmt: skip
    return " and ".join(parts) + " peak" if parts else "an unknown peak"


def _rating(row: Mapping[str, Any]) -> str:
    parts = [f"{float(row[k]):.4g} {u}" for k, u in (("voltage_rating", "V"), ("current_rating", "A"))
             if _is_number(row.get(k))]  # fmt: skip
    return ", ".join(parts) or "their limits"


def _saturated(row: Mapping[str, Any]) -> str:
    share: Any = row.get("saturated_fraction")
    if not _is_number(share) or share <= 0:
        return ""
    return f", at a limit {100 * float(share):.0f} % of the time"


def best_lines(result: SweepResult) -> list[str]:
    """The summary's lines about the best case (:func:`best_case` by the first plotted metric)."""
    metric = result.spec.plot.metrics[0]
    best = best_case(result.rows, metric)
    if best is None:
        return []
    axes = result.spec.axes
    if best.feasible is True and best.row is not None:
        row = best.row
        line = (f"  lowest {metric} {float(row[metric]):.4g} at {_at(row, axes)}, within the drive rating "
                f"({_needs(row)}{_saturated(row)}; the joints' lowest rating {_rating(row)})")  # fmt: skip
        if best.left_out:
            line += f"; {best.left_out} ok case(s) out of rating or of unknown rating not considered"
        return [line]
    if best.feasible is None and best.row is not None:
        row = best.row
        value = float(row[metric])
        return [f"  lowest {metric} {value:.4g} at {_at(row, axes)}: it needs {_needs(row)}, and the drives "
                "have no voltage_limit, so whether a real drive can deliver that is unknown (give them one, "
                "e.g. overrides: {drives.default.voltage_limit: 24})"]  # fmt: skip
    low = best.lowest
    assert low is not None
    return [f"  no case is within the drive rating ({_rating(low)}): none is the best; lowest {metric} "
            f"regardless {float(low[metric]):.4g} at {_at(low, axes)}, needing {_needs(low)}"]  # fmt: skip


def format_summary(result: SweepResult) -> str:
    """A few lines for stdout: counts, the best case by the first plotted metric (within the drives'
    rating, :func:`best_case`), the files."""
    counts = result.counts
    n = len(result.rows)
    resumed = n - result.n_run
    lines = [
        f"sweep {result.spec.name}: {n} cases ({result.n_run} run"
        + (f", {resumed} resumed" if resumed else "")
        + (f", on {result.backend}" if result.n_run else "")
        + f") in {result.wall_time_s:.1f} s",
        f"  ok {counts['ok']}, diverged {counts['diverged']}, failed {counts['failed']}",
        *best_lines(result),
    ]
    files = [result.results_path.name, *(p.name for p in result.plots)]
    lines.append(f"wrote {', '.join(files)} to {result.out_dir}")
    return "\n".join(lines)


def _check_plot_metrics(plot: PlotSpec, metrics: Mapping[str, Any]) -> None:
    if not metrics:
        return
    numeric = [
        k
        for k, v in flatten_metrics(metrics).items()
        if isinstance(v, int | float) and not isinstance(v, bool)
    ]
    for i, name in enumerate(plot.metrics):
        if name not in numeric and name != "wall_time_s":
            raise ConfigError(
                f"plot.metrics[{i}]", f"unknown metric {name!r}; numeric metrics: {', '.join(numeric)}"
            )


# ---------------------------------------------------------------- units for plot labels

_DRIVE_UNITS = {
    "gear": "–",
    "rotor_inertia": "kg·m²",
    "motor_damping": "N·m·s/rad",
    "motor_friction": "N·m",
    "torque_constant": "N·m/A",
    "back_emf_constant": "V·s/rad",
    "resistance": "Ω",
    "inductance": "H",
    "voltage_limit": "V",
    "current_limit": "A",
}
_SIM_UNITS = {"timestep": "s", "control_period": "s", "duration": "s", "seed": "–"}
_NAME_UNITS = (  # by the last part of a path: model parameters, model errors
    ("mass", "kg"),
    ("payload", "kg"),
    ("inertia", "kg·m²"),
    ("damping", "N·m·s/rad"),
    ("length", "m"),
    ("arm", "m"),
    ("scale", "–"),
    ("zeta", "–"),
    ("wn", "rad/s"),
)


def axis_unit(key: str, controller_units: Mapping[str, str]) -> str:
    """The unit of a scenario key for a plot label ("" if unknown, "–" if dimensionless): a
    ``controller.<key>`` from the controller's declared units, the others from the scenario schema."""
    parts = key.split(".")
    last = parts[-1]
    if parts[0] == "controller":
        return controller_units.get(".".join(parts[1:]), "")
    if parts[0] == "drives" and last in _DRIVE_UNITS:
        return _DRIVE_UNITS[last]
    if parts[0] == "sim":
        return _SIM_UNITS.get(last, "")
    for suffix, unit in _NAME_UNITS:
        if last == suffix or last.endswith(f"_{suffix}"):
            return unit
    return ""


def axis_units(
    axes: Sequence[str], controller_units: Mapping[str, str], overrides: Mapping[str, str]
) -> dict[str, str]:
    """Units of every axis (a sweep's ``plot.units`` overrides)."""
    return {key: overrides.get(key, axis_unit(key, controller_units)) for key in axes}


__all__ = [
    "Case",
    "PlotSpec",
    "Range",
    "Sampling",
    "SweepInterrupted",
    "SweepResult",
    "SweepSpec",
    "expand_cases",
    "load_sweep",
    "parse_sweep",
    "run_sweep",
]
