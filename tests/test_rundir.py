"""trackctl.output.rundir: a run's directory is checked before simulating, locked for the run, cleared
whole by --overwrite, and written file by file under temporary names; metrics.json marks a complete run;
readers refuse what is not one, in one line."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time

import pytest

from trackctl.cli.main import main
from trackctl.errors import ConfigError
from trackctl.output.rundir import PART_SUFFIX, RunDirectory, read_metrics, read_timeseries
from trackctl.run import run_scenario
from trackctl.scenario.schema import builtin_scenarios_dir

SHORT = {"sim.duration": 0.2}


def test_a_second_run_into_a_locked_directory_is_refused(tmp_path):
    with RunDirectory(tmp_path / "r"), pytest.raises(ConfigError, match="is being written by another run"):
        run_scenario("single_joint_step", SHORT, out_dir=tmp_path / "r", rerun=False)
    run_scenario("single_joint_step", SHORT, out_dir=tmp_path / "r", rerun=False)  # free again
    assert (tmp_path / "r" / "metrics.json").is_file()


def test_overwrite_replaces_the_whole_previous_run(tmp_path):
    out = tmp_path / "r"
    run_scenario("single_joint_step", SHORT, out_dir=out)
    (out / "report.png").write_bytes(b"old")  # a file of the previous run that the new one does not write
    (out / "notes.txt").write_text("mine")  # not trackctl's: kept
    run_scenario("single_joint_step", SHORT, out_dir=out, rerun=False, overwrite=True)
    assert not (out / "recording.rrd").exists() and not (out / "report.png").exists()
    assert (out / "notes.txt").read_text() == "mine"
    assert not list(out.glob(f"*{PART_SUFFIX}"))


@pytest.mark.parametrize("where", ["under_a_file", "too_long"])
def test_an_output_location_that_cannot_be_written_is_refused_before_simulating(tmp_path, capsys, where):
    (tmp_path / "afile").write_text("x")
    out = tmp_path / "afile" / "run" if where == "under_a_file" else tmp_path / ("a" * 300)
    start = time.perf_counter()
    code = main(["run", "ur5_quintic_pd", "--set", "sim.duration=60", "--out", str(out), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and err[0].startswith("trackctl: error: --out: cannot write to")
    assert time.perf_counter() - start < 5.0  # refused before a minute of simulation


def test_no_room_for_the_outputs_is_refused_before_simulating(tmp_path):
    with pytest.raises(ConfigError, match=r"MB free; this run's outputs need about"):
        RunDirectory(tmp_path / "r", estimate_bytes=10**18).claim()


def test_a_file_that_fails_while_written_leaves_no_file_under_its_name(tmp_path):
    directory = RunDirectory(tmp_path / "r")
    directory.claim()
    with pytest.raises(RuntimeError), directory.write("timeseries.parquet") as part:
        part.write_bytes(b"PAR1 half")
        raise RuntimeError("killed mid-write")
    assert not (tmp_path / "r" / "timeseries.parquet").exists()
    assert not list((tmp_path / "r").glob(f"*{PART_SUFFIX}"))
    directory.release()


def test_a_full_disk_is_one_line_naming_the_file(tmp_path, monkeypatch):
    import errno

    directory = RunDirectory(tmp_path / "r")
    directory.claim()
    with (
        pytest.raises(
            ConfigError, match=r"cannot write .*metrics.json: No space left on device \(the disk is full\)"
        ),
        directory.write("metrics.json"),
    ):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
    assert not (tmp_path / "r" / "metrics.json").exists()  # the run is marked incomplete
    directory.release()


def test_readers_refuse_what_is_not_a_complete_run(tmp_path, capsys):
    partial = tmp_path / "partial"
    partial.mkdir()
    (partial / "timeseries.parquet").write_bytes(b"PAR1")  # as a kill -9 mid-write could leave elsewhere
    shutil.copy(builtin_scenarios_dir() / "single_joint_step.yaml", partial / "scenario.resolved.yaml")
    with pytest.raises(ConfigError, match="is not a complete run"):
        read_metrics(partial)
    (partial / "metrics.json").write_text("{}")
    with pytest.raises(ConfigError, match=r"timeseries\.parquet: not a readable Parquet file"):
        read_timeseries(partial)
    for command in (
        ["analyze", str(partial)],
        ["compare", str(partial), str(partial), "--out", str(tmp_path / "c")],
    ):
        assert main(command) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "not a readable Parquet file" in err[0]


def test_an_interrupted_loop_keeps_what_was_logged(tmp_path):
    """Ctrl-C (or SIGTERM, which the CLI turns into the same) during the loop: the run stops there, its
    outputs so far are written, and metrics.json says where it stopped."""

    def interrupt(fraction: float) -> None:
        if fraction > 0.3:
            raise KeyboardInterrupt

    out = tmp_path / "r"
    result = run_scenario(
        "single_joint_step", {"sim.duration": 2.0}, out_dir=out, rerun=False, progress=interrupt
    )
    metrics = json.loads((out / "metrics.json").read_text())
    assert result.metrics["status"] == metrics["status"] == "interrupted"
    assert 0.5 < metrics["interrupted_at_s"] < 1.0
    assert read_timeseries(out).num_rows == metrics["sim_steps"] // 2  # two steps per control tick


def test_sigterm_ends_a_run_promptly_with_one_line(tmp_path):
    out = tmp_path / "r"
    proc = subprocess.Popen(  # ~15 s: still running a second after its lock
        [sys.executable, "-m", "trackctl", "run", "single_joint_step", "--set", "sim.duration=600",
         "--out", str(out), "--no-rerun", "--quiet"],
        stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 60
        while not (out / ".trackctl.lock").exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(1.0)
        proc.send_signal(signal.SIGTERM)
        code = proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    err = proc.stderr.read().strip().splitlines() if proc.stderr else []
    assert code == 130 and len(err) == 1 and err[0].startswith("trackctl: interrupted"), err
    if (out / "metrics.json").exists():  # it was in the loop: what ran is kept, marked
        assert json.loads((out / "metrics.json").read_text())["status"] == "interrupted"
