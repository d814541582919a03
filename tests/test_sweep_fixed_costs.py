"""Sweeps pay their fixed costs once and out of the way (issue 16, item 3; issue 17): the pool starts in
the background, the plots come after the results are safe on disk (and their failure loses nothing),
``--ray`` says when a local Ray cannot pay for itself, and a bad ``--ray-address`` writes nothing."""

from __future__ import annotations

import multiprocessing as mp
import threading
import warnings
from pathlib import Path
from typing import Any

import pyarrow.parquet as pq
import pytest
import yaml
from conftest import SWEEP_BASE, run_cli

from trackctl.errors import TrackctlWarning
from trackctl.sweep import backends as sweep_backends
from trackctl.sweep import runner as sweep_runner
from trackctl.sweep.plots import PlotJob
from trackctl.sweep.plotter import PlotRequest, Plotters
from trackctl.sweep.runner import JOURNAL_FILE, run_sweep

BASE = SWEEP_BASE
LINE = {"name": "line", "base": BASE, "grid": {"controller.kp": [5.0, 10.0, 20.0]},
        "plot": {"metrics": ["rms_error", "peak_voltage"]}}  # fmt: skip
needs_ray = pytest.mark.skipif(
    not sweep_backends.ray_available(), reason="ray is not installed (pip install 'trackctl[ray]')"
)


def plot_warnings(record: list[warnings.WarningMessage]) -> list[str]:
    return [
        str(w.message)
        for w in record
        if issubclass(w.category, TrackctlWarning) and "plots" in str(w.message)
    ]


# ---------------------------------------------------------------- plots after the results


def test_results_are_complete_and_synced_before_the_first_plot_and_survive_its_failure(tmp_path, monkeypatch):
    """The plotter fails: every row is already in results.parquet (fsynced, journal gone), one warning."""
    events: list[str] = []
    real_fsync = sweep_runner._fsync

    def fsync(path: Path, *, directory: bool = False) -> None:
        events.append(f"fsync {'dir' if directory else Path(path).name}")
        real_fsync(path, directory=directory)

    def failing_draw(self: PlotJob, rows: Any, **kwargs: Any) -> Path:
        out = self.path.parent
        table = pq.read_table(out / "results.parquet")
        events.append(f"plot after {table.num_rows} rows, journal {(out / JOURNAL_FILE).exists()}")
        raise RuntimeError("the plotter broke")

    monkeypatch.setattr(sweep_runner, "_fsync", fsync)
    monkeypatch.setattr(PlotJob, "draw", failing_draw)
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        result = run_sweep(LINE, out_dir=tmp_path, backend="serial")
    assert events[:3] == ["fsync .results.parquet.tmp", "fsync dir", "plot after 3 rows, journal False"]
    assert pq.read_table(tmp_path / "results.parquet").column("status").to_pylist() == ["ok"] * 3
    assert result.plots == () and result.plot_error is not None
    said = plot_warnings(record)
    assert len(said) == 1 and "\n" not in said[0], said
    assert said[0].startswith("2 of 2 plots not drawn (rms_error_vs_controller.kp.png: RuntimeError: the "
                              "plotter broke)") and "results.parquet is complete" in said[0]  # fmt: skip


def test_a_plot_failing_in_the_plotting_process_costs_that_plot_only(tmp_path):
    """Local pool: the plots are drawn by another process; one that cannot be written is one warning."""
    (tmp_path / "rms_error_vs_controller.kp.png").mkdir()  # savefig there fails: IsADirectoryError
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        result = run_sweep(LINE, out_dir=tmp_path, workers=2)
    assert [p.name for p in result.plots] == ["peak_voltage_vs_controller.kp.png"]
    assert (tmp_path / "peak_voltage_vs_controller.kp.png").stat().st_size > 15_000
    said = plot_warnings(record)
    assert len(said) == 1 and said[0].startswith("1 of 2 plots not drawn (rms_error_vs_controller.kp.png: ")
    assert "IsADirectoryError" in said[0]
    assert pq.read_table(tmp_path / "results.parquet").num_rows == 3


def test_cli_says_a_failed_plot_in_one_line_and_exits_0(tmp_path):
    sweep_file = tmp_path / "s.yaml"
    sweep_file.write_text(yaml.safe_dump(LINE))
    out = tmp_path / "out"
    (out / "peak_voltage_vs_controller.kp.png").mkdir(parents=True)
    proc = run_cli("sweep", str(sweep_file), "--out", str(out), "--workers", "2")
    assert proc.returncode == 0, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("trackctl: warning: 1 of 2 plots not drawn"), lines
    assert "results.parquet is complete" in lines[0]
    assert pq.read_table(out / "results.parquet").num_rows == 3


CRASH_JOB = """
import os
from trackctl.sweep.plots import PlotJob


class CrashJob(PlotJob):
    def draw(self, rows, **kwargs):
        os._exit(9)
"""


def test_a_plotting_process_that_dies_costs_its_plot_only(tmp_path, monkeypatch):
    (tmp_path / "crash_job.py").write_text(CRASH_JOB)
    monkeypatch.syspath_prepend(str(tmp_path))  # the plotting processes get the parent's sys.path
    from crash_job import CrashJob  # type: ignore[import-not-found]

    rows = tuple(run_sweep(LINE, out_dir=tmp_path / "s", backend="serial", plots=False).rows)
    jobs = [CrashJob("line", "rms_error", "controller.kp", None, tmp_path / "crash.png"),
            PlotJob("line", "rms_error", "controller.kp", None, tmp_path / "fine.png")]  # fmt: skip
    plotters = Plotters(mp.get_context("forkserver"), 2)
    plotters.start(2)
    try:
        outcome = plotters.draw(PlotRequest(rows, "t", {}), jobs)
    finally:
        plotters.close()
    assert outcome.files == [tmp_path / "fine.png"] and (tmp_path / "fine.png").is_file()
    assert outcome.failed == 1 and outcome.error == "crash.png: the plotting process died (exit code 9)"


def test_plotting_processes_start_only_when_a_cpu_is_idle(monkeypatch, tmp_path):
    """The first plotting process starts while the driver waits for its workers (a fresh interpreter),
    or at once when the pool leaves a CPU free; the next ones (forked) only once a worker has run out of
    cases."""
    started: list[tuple[int, bool, bool]] = []  # (rows so far, spawned, the pool still starting)
    rows_seen: list[Any] = []
    real_start = Plotters.start
    pools: list[Any] = []
    real_run = sweep_backends.LocalPool.run

    def start(self: Plotters, count: int = 1, *, spawn: bool = False) -> None:
        pool = pools[-1]
        starting = pool._starter is not None and pool._starter.is_alive()
        started.append((len(rows_seen), spawn, starting))
        real_start(self, count, spawn=spawn)

    def run(self: Any, *args: Any) -> None:
        pools.append(self)
        real_run(self, *args)

    monkeypatch.setattr(Plotters, "start", start)
    monkeypatch.setattr(sweep_backends.LocalPool, "run", run)
    monkeypatch.setattr(sweep_backends, "default_workers", lambda: 2)
    spec = dict(LINE, grid={"controller.kp": [float(k) for k in range(1, 9)]})
    run_sweep(spec, out_dir=tmp_path / "one", workers=1, on_row=rows_seen.append)
    assert started[0][:2] == (0, True)  # one worker on two CPUs: before any row, a fresh interpreter
    for rows, spawned, starting in started:
        assert spawned == (rows == 0) and (spawned or not starting)
    started.clear()
    rows_seen.clear()
    pools.clear()
    run_sweep(spec, out_dir=tmp_path / "two", workers=2, on_row=rows_seen.append)
    for rows, spawned, starting in started:  # two workers on two CPUs: never beside two computing ones
        assert (spawned and rows == 0 and starting) or (not spawned and rows >= 1), started


# ---------------------------------------------------------------- the pool starts in the background


def test_the_pool_starts_without_blocking_the_driver(monkeypatch, tmp_path):
    """The workers are started by another thread: the driver validates the cases while the first one
    is held (as it is while the fork server imports MuJoCo), and only then is it let go."""
    release = threading.Event()
    real_start = sweep_backends.LocalPool._start
    order: list[str] = []

    def held_start(self: Any, job: Any) -> Any:
        main = threading.current_thread() is threading.main_thread()
        order.append(f"start, main thread {main}")
        release.wait(20)
        order.append("start released")
        return real_start(self, job)

    real_validate = sweep_runner.validate_cases

    def validate(*args: Any, **kwargs: Any) -> Any:
        order.append("validate")
        release.set()
        return real_validate(*args, **kwargs)

    monkeypatch.setattr(sweep_backends.LocalPool, "_start", held_start)
    monkeypatch.setattr(sweep_runner, "validate_cases", validate)
    result = run_sweep(LINE, out_dir=tmp_path, workers=2, plots=False)
    assert "start, main thread True" not in order
    assert order.index("validate") < order.index("start released")
    assert result.counts["ok"] == 3 and result.timings["cases_s"] > 0


# ---------------------------------------------------------------- Ray


def test_ray_warning_text_for_a_tiny_sweep():
    from trackctl.sweep.backends import ray_startup_warning

    text = ray_startup_warning(24, 0.48, 2)
    assert text == (
        "--ray without --ray-address starts a local Ray, which takes ~7 s to start and stop, more than the "
        "24 cases need (~0.24 s on 2 CPUs): the local pool (no --ray) finishes sooner; --ray-address ADDR "
        "uses a running cluster"
    )
    assert ray_startup_warning(1000, 3000.0, 2) is None  # 25 minutes of cases repay 7 s
    assert ray_startup_warning(1, 0.01, 1) is not None and "1 case need" in str(
        ray_startup_warning(1, 0.01, 1)
    )


class _FakeRay(sweep_backends.RayBackend):
    """A RayBackend that never starts Ray: start() does nothing, run() runs the cases here."""

    def start(self) -> _FakeRay:
        self.workers, self.label = self.local_cpus, "fake ray"
        return self

    def run(self, job: Any, cases: Any, estimate: Any, on_row: Any) -> None:
        serial = sweep_backends.SerialBackend()
        serial.run(job, cases, estimate, on_row)
        self.started_at = serial.started_at


@needs_ray
def test_local_ray_for_a_tiny_sweep_is_one_warning(monkeypatch, tmp_path):
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    monkeypatch.setattr(sweep_backends, "RayBackend", _FakeRay)
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        result = run_sweep(LINE, out_dir=tmp_path / "tiny", backend="ray", workers=2, plots=False)
    said = [str(w.message) for w in record if "--ray without --ray-address" in str(w.message)]
    assert len(said) == 1 and "3 cases need" in said[0] and "on 2 CPUs" in said[0]
    assert result.backend == "fake ray"
    monkeypatch.setattr(sweep_backends, "RAY_LOCAL_STARTUP_S", 0.0)  # a sweep that repays Ray: quiet
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        run_sweep(LINE, out_dir=tmp_path / "big", backend="ray", workers=2, plots=False)
    assert not [w for w in record if "--ray without" in str(w.message)]


@needs_ray
def test_no_ray_warning_for_a_cluster_address(monkeypatch, tmp_path):
    monkeypatch.setattr(sweep_backends, "RayBackend", _FakeRay)
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        run_sweep(LINE, out_dir=tmp_path, backend="ray", ray_address="10.0.0.1:6379", plots=False)
    assert not [w for w in record if "--ray without" in str(w.message)]


@needs_ray
def test_bad_ray_address_is_exit_2_and_writes_nothing(tmp_path, monkeypatch):
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    sweep_file = tmp_path / "s.yaml"
    sweep_file.write_text(yaml.safe_dump(LINE))
    out = tmp_path / "out"
    proc = run_cli("sweep", str(sweep_file), "--out", str(out), "--ray-address", "127.0.0.1:9")
    assert proc.returncode == 2, proc.stderr
    assert "--ray-address: cannot reach a Ray head at 127.0.0.1:9" in proc.stderr, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    assert not out.exists()
    # a directory that holds results, --overwrite: left exactly as it was
    first = run_sweep(LINE, out_dir=out, backend="serial", plots=False)
    (out / JOURNAL_FILE).write_text('{"case_id": "x"}\n')
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    proc = run_cli("sweep", str(sweep_file), "--out", str(out), "--overwrite", "--ray-address", "127.0.0.1:9")
    assert proc.returncode == 2, proc.stderr
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert len(first.rows) == 3


@needs_ray
def test_ray_address_local_would_start_a_ray_and_is_refused(tmp_path):
    proc = run_cli("sweep", "single_joint_gains", "--out", str(tmp_path / "o"), "--ray-address", "local")
    assert proc.returncode == 2 and "'local' would start a new Ray" in proc.stderr, proc.stderr
    assert not (tmp_path / "o").exists()
