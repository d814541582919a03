"""``trackctl compare``: metrics table, error overlay plot and merged rerun recording of several runs."""

from __future__ import annotations

import contextlib
import io
import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from blueprints import read_blueprint
from matplotlib.image import imread
from pictures import saved_figures
from rerun.chunk import RrdReader

from trackctl.cli.main import main
from trackctl.output.compare import compare_table, load_runs
from trackctl.output.recording import viewer_command
from trackctl.run import run_scenario

RUNS = {"pd": "planar2_quintic_pd", "pd_gravity": "planar2_quintic_pd_gravity"}


def rerun_cli() -> list[str]:
    """The ``rerun`` executable of the interpreter's rerun-sdk (the one ``trackctl replay`` starts)."""
    return viewer_command()


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Two short planar2 runs (pd, pd_gravity) written to disk."""
    base = tmp_path_factory.mktemp("runs")
    for name, scenario in RUNS.items():
        run_scenario(scenario, {"sim.duration": 0.3}, out_dir=base / name)
    return {name: base / name for name in RUNS}


@pytest.fixture(scope="module")
def compared(runs: dict[str, Path], tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    """``trackctl compare`` of the two runs: (out dir, stdout)."""
    out = tmp_path_factory.mktemp("cmp") / "out"
    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout):
        code = main(["compare", str(runs["pd"]), str(runs["pd_gravity"]), "--out", str(out)])
    assert code == 0
    return out, stdout.getvalue()


def test_table_values_equal_the_runs_metrics(runs, compared):
    out, stdout = compared
    data = json.loads((out / "compare.json").read_text())
    assert [r["name"] for r in data["runs"]] == ["pd", "pd_gravity"]
    labels = [r["label"] for r in data["runs"]]
    assert labels == ["pd", "pd_gravity"]  # directory name == controller: no "(controller)" suffix
    table = {row["metric"]: row["values"] for row in data["table"]}
    for name, directory in runs.items():
        metrics = json.loads((directory / "metrics.json").read_text())
        assert table["rms_error"][name] == metrics["rms_error"]
        assert table["peak_voltage"][name] == metrics["peak_voltage"]
        assert table["controller"][name] == metrics["controller"]
        for joint, value in metrics["rms_error_per_joint"].items():
            assert table[f"rms_error_per_joint.{joint}"][name] == value
        assert table["timing.wall_time_s"][name] == metrics["timing"]["wall_time_s"]  # nothing left out here
    assert table["rms_error"]["pd"] != table["rms_error"]["pd_gravity"]
    # the same numbers on stdout and in the Markdown table
    rms_line = next(line for line in stdout.splitlines() if line.startswith("rms_error "))
    assert (
        f"{table['rms_error']['pd']:.4g}" in rms_line
        and f"{table['rms_error']['pd_gravity']:.4g}" in rms_line
    )
    markdown = (out / "compare.md").read_text()
    assert markdown.startswith("| metric | unit | pd | pd_gravity |")
    assert "| `rms_error` | rad |" in markdown


def test_the_terminal_table_gives_units_and_keeps_the_metrics_json_names(compared):
    _, stdout = compared
    header, _rule, *lines = stdout.splitlines()
    assert header.split()[:4] == ["metric", "unit", "pd", "pd_gravity"]
    cells = {line.split()[0]: line.split()[1:] for line in lines if line and not line.startswith("wrote")}
    assert cells["rms_error"][0] == "rad" and cells["peak_voltage"][0] == "V"
    assert cells["rms_error_per_joint.shoulder"][0] == "rad"
    assert cells["timing.wall_time_s"][0] == "s"
    assert not any(key.startswith("units") for key in cells), "the units table is a column, not rows"


def test_error_plot_is_written_and_readable(compared, runs, tmp_path):
    out, _ = compared
    image = imread(out / "compare_error.png")
    assert image.shape[0] > 300 and image.shape[1] > 600
    assert np.std(image[..., :3]) > 0.05  # not blank
    from trackctl.output.compare import write_error_plot
    from trackctl.output.figures import layout_problems

    # four runs with long names: the legend under the plots takes as many rows as it needs
    copies = []
    for k in range(4):
        target = tmp_path / f"a_rather_long_run_directory_name_{k}"
        shutil.copytree(runs["pd" if k % 2 else "pd_gravity"], target)
        copies.append(target)
    with saved_figures() as figures:
        write_error_plot(load_runs(copies), tmp_path / "four.png")
        write_error_plot(load_runs([runs["pd"], runs["pd_gravity"]]), tmp_path / "two.png")
    for fig in figures:
        assert [str(p) for p in layout_problems(fig)] == []
    _four, two = figures
    assert [ax.get_ylabel() for ax in two.axes] == ["e [mrad]", "e [mrad]"]  # planar2's errors are mrad


def test_runs_of_different_lengths_are_said(runs, tmp_path, capsys):
    longer = tmp_path / "longer"
    run_scenario(RUNS["pd"], {"sim.duration": 0.4}, out_dir=longer)
    assert main(["compare", str(runs["pd"]), str(longer), "--out", str(tmp_path / "cmp"), "--no-rerun"]) == 0
    err = capsys.readouterr().err
    assert "trackctl: warning: the runs last different times (pd 0.3 s, longer (pd) 0.4 s)" in err


def test_merged_recording_is_valid_and_holds_both_subtrees(compared):
    out, _ = compared
    path = out / "compare.rrd"
    proc = subprocess.run(
        [*rerun_cli(), "rrd", "verify", str(path)], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 0, proc.stderr
    reader = RrdReader(path)
    [store] = reader.recordings()
    assert store.application_id == "trackctl-compare"
    assert len(list(reader.blueprints())) == 1
    entities = {chunk.entity_path for chunk in reader.stream()}
    for run in RUNS:
        for entity in ("1_shoulder", "2_elbow"):
            for signal in ("q", "q_des", "err", "voltage", "current"):
                assert f"/{run}/joints/{entity}/{signal}" in entities
        assert f"/{run}/world" in entities and f"/{run}/world/ee" in entities
        assert any(e.startswith(f"/{run}/world/bodies/") and "/geom_" in e for e in entities)
    assert not any(e.startswith(("/joints", "/world")) for e in entities), (
        "every run lives under its own root"
    )


def test_merged_recording_values_are_the_runs_columns(runs, compared):
    out, _ = compared
    reader = RrdReader(out / "compare.rrd")
    values = []
    for chunk in reader.stream():
        if chunk.entity_path == "/pd_gravity/joints/2_elbow/err":
            batch = chunk.to_record_batch()
            if "Scalars:scalars" in batch.schema.names:
                values += [v[0] for v in batch.column("Scalars:scalars").to_pylist() if v is not None]
    run = load_runs([runs["pd_gravity"]])[0]
    np.testing.assert_array_equal(np.array(values), run.timeseries["err/elbow"])


def test_same_directory_names_get_unique_runs(runs, tmp_path):
    other = tmp_path / "again" / "pd"
    shutil.copytree(runs["pd"], other)
    loaded = load_runs([runs["pd"], other])
    assert [r.name for r in loaded] == ["pd", "pd_2"]
    table = compare_table(loaded)
    assert table.value("rms_error", 0) == table.value("rms_error", 1)


def test_bad_input_exits_2(runs, tmp_path, capsys):
    assert main(["compare", str(runs["pd"])]) == 2
    assert "at least two run directories" in capsys.readouterr().err
    assert main(["compare", str(runs["pd"]), str(tmp_path)]) == 2
    assert "is not a complete run (no metrics.json)" in capsys.readouterr().err
    out = tmp_path / "cmp"
    assert main(["compare", str(runs["pd"]), str(runs["pd_gravity"]), "--out", str(out), "--no-rerun"]) == 0
    assert not (out / "compare.rrd").exists()
    assert main(["compare", str(runs["pd"]), str(runs["pd_gravity"]), "--out", str(out)]) == 2
    assert "already holds a comparison" in capsys.readouterr().err


# ---------------------------------------------------------------- task-space runs


@pytest.fixture(scope="module", params=["ur5_circle_cartesian_decoupled", "panda_line_cartesian_decoupled"])
def task_runs(request, tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    """Two task-space runs of one shipped scenario, ω_n = 20 and 10 rad/s (UR5: 6 joints, Panda: 7)."""
    base = tmp_path_factory.mktemp("task")
    dirs = []
    for wn in (20.0, 10.0):
        out = base / f"wn{wn:g}"
        run_scenario(request.param, {"controller.wn": wn}, out_dir=out)
        dirs.append(out)
    return dirs


def test_compare_of_task_space_runs_overlays_their_cartesian_error_first(task_runs, tmp_path):
    from trackctl.output.compare import write_error_plot
    from trackctl.output.figures import layout_problems

    runs = load_runs(task_runs)
    assert [r.space for r in runs] == ["task", "task"]
    with saved_figures() as figures:
        write_error_plot(runs, tmp_path / "compare_error.png")
    [fig] = figures
    assert [str(p) for p in layout_problems(fig)] == []
    position, orientation = fig.axes[0], fig.axes[1]
    assert position.get_ylabel() == "|X_d − x| [µm]" and orientation.get_ylabel().startswith("angle [")
    for run, line in zip(runs, position.get_lines()[:2], strict=True):
        np.testing.assert_allclose(line.get_ydata(), run.timeseries["ee_error/position"] * 1e6)
    table = compare_table(runs)
    assert [m for m, _ in table.rows[5:8]] == ["ee_rms_error", "ee_max_error", "ee_rms_orientation_error"]
    assert table.units["ee_rms_error"] == "m"
    # the slower servo tracks worse, by about (20/10)² at the same path
    rms = table.value("ee_rms_error", 1) / table.value("ee_rms_error", 0)
    assert 1.5 < rms < 4.5


def test_the_merged_recording_of_task_space_runs_opens_on_their_cartesian_error(task_runs, tmp_path):
    out = tmp_path / "cmp"
    assert main(["compare", *map(str, task_runs), "--out", str(out)]) == 0
    root = read_blueprint(out / "compare.rrd")
    comparison = root.tabs()[0]
    assert comparison[:2] == ["task-space error", "tracking error"]
    [position, orientation] = next(
        c for c in root.children[1].children if c.name == "task-space error"
    ).views()
    names = [r.name for r in load_runs(task_runs)]
    assert position.contents == [f"/{n}/task/position_error/norm" for n in names]
    assert orientation.contents == [f"/{n}/task/orientation_error/angle" for n in names]
