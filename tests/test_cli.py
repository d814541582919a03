"""The CLI: outputs of a run, exit codes and one-line errors for bad input."""

from __future__ import annotations

import json
import subprocess
import sys

import pyarrow.parquet as pq
import pytest
import yaml
from conftest import BLOWUP
from rerun.chunk import RrdReader

from trackctl.scenario.schema import builtin_scenarios_dir

METRIC_KEYS = {
    "scenario", "robot", "controller", "status", "rms_error", "rms_error_per_joint", "max_abs_error",
    "final_error", "peak_voltage", "peak_current", "peak_torque", "saturated_fraction", "sim_steps",
    "timing",
}  # fmt: skip
SIGNALS = ("q", "q_des", "dq", "dq_des", "err", "torque", "voltage", "current")


def write(tmp_path, raw: dict, name: str = "s.yaml"):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(raw))
    return path


def small() -> dict:
    return {
        "name": "small",
        "robot": {"model": "planar2"},
        "sim": {"duration": 0.2},
        "trajectory": {"type": "quintic", "waypoints": [[0, 0], [0.3, -0.2]], "times": [0, 0.2]},
        "controller": {"type": "pd", "wn": 20, "zeta": 1},
    }


def test_run_writes_the_four_files_with_the_specified_contents(tmp_path, cli):
    out = tmp_path / "run"
    proc = cli("run", str(write(tmp_path, small())), "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert "shoulder" in proc.stdout and "real_time_factor" in proc.stdout
    for name in ("metrics.json", "timeseries.parquet", "recording.rrd", "scenario.resolved.yaml"):
        assert (out / name).is_file(), name
    metrics = json.loads((out / "metrics.json").read_text())
    assert set(metrics) >= METRIC_KEYS
    assert set(metrics["timing"]) == {"wall_time_s", "real_time_factor"}  # the machine's part, apart
    assert metrics["status"] == "ok" and set(metrics["rms_error_per_joint"]) == {"shoulder", "elbow"}
    assert metrics["sim_steps"] == 400
    table = pq.read_table(out / "timeseries.parquet")
    expected = {"time", "ee/x", "ee/y", "ee/z"} | {f"{s}/{j}" for s in SIGNALS for j in ("shoulder", "elbow")}
    assert expected <= set(table.column_names)
    assert table.num_rows == 200  # one row per control update (1 ms over 0.2 s)
    # the recording: valid, and the run's signals and bodies under the documented entity paths
    verify = subprocess.run(
        [sys.executable, "-m", "rerun", "rrd", "verify", str(out / "recording.rrd")],
        capture_output=True,
        check=False,
    )
    assert verify.returncode == 0, verify.stderr
    entities = {chunk.entity_path for chunk in RrdReader(out / "recording.rrd").stream()}
    for entity in ("1_shoulder", "2_elbow"):
        for signal in ("q", "q_des", "err", "voltage", "current", "torque"):
            assert f"/joints/{entity}/{signal}" in entities
    assert {"/world/bodies/link1", "/world/bodies/link2", "/world/ee", "/world/ee_path"} <= entities
    # the resolved scenario reproduces the run exactly
    again = tmp_path / "again"
    proc = cli("run", str(out / "scenario.resolved.yaml"), "--out", str(again), "--no-rerun", "--quiet")
    assert proc.returncode == 0 and proc.stdout == ""
    assert json.loads((again / "metrics.json").read_text())["rms_error"] == metrics["rms_error"]


def test_shipped_scenario_by_name_and_set_override(tmp_path, cli):
    out = tmp_path / "o"
    proc = cli("run", "single_joint_step", "--out", str(out), "--set", "sim.duration=0.1", "--no-rerun")
    assert proc.returncode == 0, proc.stderr
    assert json.loads((out / "metrics.json").read_text())["sim_steps"] == 200
    assert not (out / "recording.rrd").exists()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["run", "nope.yaml"], "scenario file not found: nope.yaml"),
        (["run", "{bad}"], "scenario file not found"),
        (["run", "ur5_quintc_pd"], "shipped scenarios: trackctl list); did you mean ur5_quintic_pd"),
        (["run", "single_joint_step", "--set", "controller.kpp=1"], "controller.kpp: unknown key"),
        (["run", "single_joint_step", "--set", "sim.durration=1"], "sim.durration: unknown key"),
        (["run", "single_joint_step", "--set", "drives.default.resistance=-1"],
         "drives.default.resistance: must be > 0, got -1"),
        (["run", "single_joint_step", "--set", "novalue"], "--set: expected key.path=value"),
        (["model", "ur6", "--export", "x.xml"], "unknown model 'ur6'"),
        (["replay", "/nonexistent/run"], "no recording at"),
        (["run"], "the following arguments are required"),
    ],
)  # fmt: skip
def test_bad_input_exits_2_with_one_line_and_no_traceback(tmp_path, cli, args, message):
    proc = cli(*args, cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert message in proc.stderr
    assert "Traceback" not in proc.stderr
    assert not list(tmp_path.glob("runs/*")), "nothing may be written for invalid input"


def test_invalid_yaml_names_the_line(tmp_path, cli):
    path = tmp_path / "broken.yaml"
    path.write_text("name: x\nrobot: [unclosed\n")
    proc = cli("run", str(path))
    assert proc.returncode == 2 and "invalid YAML (line" in proc.stderr and "Traceback" not in proc.stderr


@pytest.mark.parametrize(
    ("key", "value", "field"),
    [
        ("controller", {"type": "pd", "kpp": 1}, "controller.kpp"),  # found while loading
        ("robot", {"model": "planar2", "ee": {"body": "nope"}}, "robot.ee.body"),  # found while building
    ],
)
def test_an_error_in_a_scenario_file_names_the_file_and_the_field(tmp_path, cli, key, value, field):
    raw = small()
    raw[key] = value
    path = write(tmp_path, raw)
    proc = cli("run", str(path), "--out", str(tmp_path / "out"))
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"trackctl: error: {path}: {field}: "), lines
    assert not (tmp_path / "out").exists()


def test_config_errors_keep_their_file_across_processes():
    """Sweeps send errors between processes: the file named survives pickling; an inner file wins."""
    import pickle

    from trackctl.errors import ConfigError, in_file

    with pytest.raises(ConfigError) as info, in_file("outer.yaml"), in_file("inner.yaml"):
        raise ConfigError("sim.duration", "must be > 0, got -1")
    again = pickle.loads(pickle.dumps(info.value))
    assert str(again) == "inner.yaml: sim.duration: must be > 0, got -1" and again.field == "sim.duration"
    assert str(ConfigError("", "x.csv: bad", "x.csv")) == "x.csv: bad"  # not named twice


def test_existing_run_is_not_overwritten(tmp_path, cli):
    out = tmp_path / "run"
    assert (
        cli(
            "run", "single_joint_step", "--set", "sim.duration=0.05", "--out", str(out), "--no-rerun"
        ).returncode
        == 0
    )
    before = (out / "metrics.json").read_text()
    proc = cli("run", "single_joint_step", "--set", "sim.duration=0.1", "--out", str(out), "--no-rerun")
    assert proc.returncode == 2 and "already holds a run" in proc.stderr
    assert (out / "metrics.json").read_text() == before


def test_diverging_run_exits_3_and_keeps_partial_outputs(tmp_path, cli):
    out = tmp_path / "run"
    proc = cli("run", str(write(tmp_path, BLOWUP)), "--out", str(out))
    assert proc.returncode == 3
    assert "diverged at t = " in proc.stderr and "joint joint" in proc.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "diverged" and metrics["diverged_joint"] == "joint"
    rows = pq.read_table(out / "timeseries.parquet").num_rows
    assert 0 < rows < 1000  # stopped early, logged so far
    assert (out / "recording.rrd").is_file()


def test_list_names_everything_shipped(cli):
    proc = cli("list")
    assert proc.returncode == 0
    for stem in (p.stem for p in builtin_scenarios_dir().glob("*.yaml")):
        assert stem in proc.stdout
    assert "ur5" in proc.stdout and "pd" in proc.stdout


def test_the_command_leaves_its_objects_to_the_exit_and_a_caller_alone():
    """As the process (argv from sys.argv) it freezes the GC's objects before exiting; called with
    arguments (a notebook, a test) it leaves the caller's collector as it was."""
    code = (
        "import gc, sys; from trackctl.cli.main import main; "
        "main(['list']); print(gc.get_freeze_count(), file=sys.stderr); "
        "sys.argv = ['trackctl', 'list']; main(); print(gc.get_freeze_count(), file=sys.stderr)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    called, process = (int(v) for v in out.stderr.splitlines()[-2:])
    assert called == 0 and process > 0
