"""``trackctl bench --end-to-end`` compares like with like: the hand-written script
(trackctl/bench/baseline_script.py) does the work of ``trackctl run`` on the default scenario and writes the
same table, metrics and recording, without importing trackctl. Nothing here is timed."""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from rerun.chunk import RrdReader

from trackctl.bench import endtoend
from trackctl.bench.endtoend import BASELINE, prepare
from trackctl.bench.phases import PHASES, Phase, PhaseTimer
from trackctl.run import run_scenario

DURATION = 0.2  # [s] of the default scenario: 200 control ticks
STDLIB = {"__future__", "argparse", "json", "time", "pathlib", "typing"}
ALLOWED = STDLIB | {"mujoco", "numpy", "pyarrow", "yaml", "rerun"}


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The default scenario at 0.2 s: prepared (model exported, scenario resolved), run by trackctl with
    its recording, and by the hand-written script with (a fresh interpreter) and without recording."""
    work = tmp_path_factory.mktemp("e2e")
    prepared = prepare(work / "prepared", overrides={"sim.duration": DURATION})
    run_scenario(str(prepared.scenario), {"sim.duration": DURATION}, out_dir=work / "trackctl", rerun=True)
    # the script as the benchmark runs it, in an interpreter that then says whether trackctl was imported
    cmd = endtoend.baseline_command(prepared, work / "baseline", rerun=True)
    probe = (
        "import runpy, sys; sys.argv = sys.argv[1:]; code = 0\n"
        "try:\n    runpy.run_path(sys.argv[0], run_name='__main__')\n"
        "except SystemExit as exc:\n    code = exc.code\n"
        "print('TRACKCTL-IMPORTED' if any(m.split('.')[0] == 'trackctl' for m in sys.modules) else 'CLEAN')\n"
        "sys.exit(code)"
    )
    done = subprocess.run(
        [sys.executable, "-c", probe, *cmd[1:]], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().splitlines()[-1] == "CLEAN"
    without = endtoend.baseline_command(prepared, work / "baseline-no-rerun", rerun=False)
    done = subprocess.run(without, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    return {
        "model": prepared.model,
        "trackctl": work / "trackctl",
        "baseline": work / "baseline",
        "baseline-no-rerun": work / "baseline-no-rerun",
    }


def test_the_script_imports_only_mujoco_numpy_pyarrow_yaml_rerun():
    tree = ast.parse(BASELINE.read_text(encoding="utf-8"))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            names.add((node.module or "").split(".")[0])
    assert names <= ALLOWED, names - ALLOWED
    assert {"mujoco", "numpy", "pyarrow", "yaml", "rerun"} <= names


def test_the_exported_model_keeps_its_meshes_beside_it(runs):
    text = runs["model"].read_text(encoding="utf-8")
    assert 'file="assets/' in text
    assert sorted(p.name for p in (runs["model"].parent / "assets").glob("*.stl"))  # copied, found


@pytest.mark.parametrize("variant", ["baseline", "baseline-no-rerun"])
def test_the_script_writes_trackctl_s_table(runs, variant):
    ours, theirs = (
        pq.read_table(runs["trackctl"] / "timeseries.parquet"),
        pq.read_table(runs[variant] / "timeseries.parquet"),
    )
    assert theirs.schema == ours.schema  # same columns, same order, same types, same metadata
    assert ours.num_rows == theirs.num_rows == round(DURATION / 0.001)
    for name in ours.column_names:
        a, b = ours[name].to_numpy(), theirs[name].to_numpy()
        np.testing.assert_allclose(b, a, rtol=1e-9, atol=1e-9, err_msg=name)
    assert np.ptp(ours["q/elbow_joint"].to_numpy()) > 1e-3  # the arm moved: the comparison means something


@pytest.mark.parametrize("variant", ["baseline", "baseline-no-rerun"])
def test_the_script_writes_trackctl_s_metrics(runs, variant):
    ours = json.loads((runs["trackctl"] / "metrics.json").read_text(encoding="utf-8"))
    theirs = json.loads((runs[variant] / "metrics.json").read_text(encoding="utf-8"))
    assert list(theirs) == list(ours)
    assert theirs["units"] == ours["units"]
    assert set(theirs["timing"]) == set(ours["timing"])
    for key, value in ours.items():
        if key in ("units", "timing"):
            continue
        if isinstance(value, dict):
            assert list(theirs[key]) == list(value), key
            np.testing.assert_allclose(
                list(theirs[key].values()), list(value.values()), rtol=1e-9, atol=1e-12
            )
        elif isinstance(value, float):
            np.testing.assert_allclose(theirs[key], value, rtol=1e-9, atol=1e-12, err_msg=key)
        else:
            assert theirs[key] == value, key


def contents(path: Path) -> dict[str, dict[str, tuple[bool, int]]]:
    """entity -> component -> (static, rows with a value) of a recording."""
    out: dict[str, dict[str, tuple[bool, int]]] = defaultdict(dict)
    for chunk in RrdReader(path).stream():
        batch = chunk.to_record_batch()
        for field in batch.schema:
            meta = field.metadata or {}
            if meta.get(b"rerun:kind") == b"data":
                component = meta[b"rerun:component"].decode()
                rows = batch.num_rows - batch.column(field.name).null_count
                static, before = out[chunk.entity_path].get(component, (chunk.is_static, 0))
                out[chunk.entity_path][component] = (static, before + rows if not chunk.is_static else 1)
    return dict(out)


def scalars(path: Path, entity: str) -> np.ndarray:
    values = []
    for chunk in RrdReader(path).stream():
        if chunk.entity_path == entity and not chunk.is_static:
            column = chunk.to_record_batch().column("Scalars:scalars")
            values += [v[0] for v in column.to_pylist() if v is not None]
    return np.array(values)


def test_the_script_records_the_same_entities_and_samples(runs):
    ours, theirs = contents(runs["trackctl"] / "recording.rrd"), contents(runs["baseline"] / "recording.rrd")
    assert set(theirs) == set(ours)
    for entity, components in ours.items():
        if entity == "/__properties":
            continue
        assert theirs[entity] == components, entity
    ticks = round(DURATION / 0.001)
    assert ours["/joints/3_elbow_joint/q"]["Scalars:scalars"] == (False, ticks)
    assert ours["/world/bodies/wrist_3_link"]["Transform3D:quaternion"] == (False, ticks)
    assert any("Mesh3D:vertex_positions" in c for c in ours.values())
    assert not (runs["baseline-no-rerun"] / "recording.rrd").exists()
    for entity in ("/joints/2_shoulder_lift_joint/voltage", "/signals/ee_des/z"):
        np.testing.assert_allclose(
            scalars(runs["baseline"] / "recording.rrd", entity),
            scalars(runs["trackctl"] / "recording.rrd", entity),
            rtol=1e-9,
            atol=1e-9,
        )


def test_every_timed_phase_names_a_function_of_trackctl():
    """The instrumented run's wrappers find what they wrap (a renamed function fails here, not in the
    benchmark); nothing is run."""
    import importlib

    def walk(phases: tuple[Phase, ...]) -> list[Phase]:
        return [q for p in phases for q in (p, *walk(p.inner))]

    for phase in walk(PHASES):
        module = vars(importlib.import_module(phase.module))
        name = phase.name
        if "[" in name:
            table, key = name.rstrip("]").split("[")
            assert callable(module[table][key]), phase
        elif "." in name:
            cls, method = name.split(".")
            assert callable(vars(module[cls])[method]), phase
        else:
            assert callable(module[name]), phase


def test_the_phase_timer_adds_up_calls_and_leaves_results_alone():
    import types

    module = types.ModuleType("trackctl_e2e_probe")
    module.twice = lambda x: 2 * x  # type: ignore[attr-defined]
    sys.modules[module.__name__] = module
    try:
        timer = PhaseTimer()
        timer.install([Phase("twice", module.__name__, "twice")])
        assert module.twice(3) == 6 and module.twice(4) == 8  # type: ignore[attr-defined]
        assert timer.seconds["twice"] >= 0.0 and timer.parents["twice"] is None
    finally:
        del sys.modules[module.__name__]


def test_the_per_second_ratio_is_the_growth_outside_the_loop_over_the_loop():
    from trackctl.bench.endtoend import OUTSIDE, GrowthRow, Sample, growth_table, phases_table
    from trackctl.bench.phases import LOOP_LABEL, STARTUP

    # T: 10 s wall, 4 s loop; T0: 3 s wall, 0.5 s loop -> outside grew 6 - 2.5 = 3.5 s over a 4 s loop
    parquet = "timeseries.parquet (a row group)"
    long = Sample(10.0, 8.0, 4.0, 100.0, {STARTUP: 0.2, LOOP_LABEL: 4.0, parquet: 1.1}, {LOOP_LABEL: 3.0})
    short = Sample(3.0, 2.0, 0.5, 50.0, {STARTUP: 0.7, LOOP_LABEL: 0.5, parquet: 0.1}, {LOOP_LABEL: 0.25})
    row = GrowthRow("--no-rerun", 500.0, [long], [short])
    assert row.ratios() == [pytest.approx(3.5 / 4.0)]
    assert row.cpu_ratios() == [pytest.approx(((8.0 - 3.0) - (2.0 - 0.25)) / 3.0)]
    assert row.phase_ratios() == [pytest.approx((1.1 - 0.1) / 4.0)]  # the work outside alone: the parquet
    assert parquet in OUTSIDE and STARTUP not in OUTSIDE and LOOP_LABEL not in OUTSIDE
    # inside Simulation._loop, but left out of its clock (wall_time_s): the blocks sent on
    assert "ee_des = kin(q_d) per distinct row" in OUTSIDE and "the blocks to the files" not in OUTSIDE
    assert "≤ 0.3: NOT met" in growth_table([row])
    assert "interpreter start" in phases_table(row)
