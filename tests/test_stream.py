"""A run's files written while it runs (trackctl.output.stream): what a streamed run writes is what a run
kept whole in memory gives, and what it keeps in memory is bounded."""

from __future__ import annotations

import json
import math
import warnings
from collections import defaultdict

import numpy as np
import pyarrow.parquet as pq
import pytest
from rerun.chunk import RrdReader

import trackctl.output.stream as stream
import trackctl.sim.loop as loop
from trackctl.errors import ConfigError, TrackctlWarning
from trackctl.run import recording_estimate, run_scenario
from trackctl.scenario.schema import load_scenario

TICKS = 800  # 0.4 s at 0.5 ms: many blocks of 64 ticks


def raw(**output) -> dict:
    return {
        "name": "streamed",
        "robot": {"model": "ur5"},
        "sim": {"timestep": 0.0005, "control_period": 0.0005, "duration": 0.4},
        "trajectory": {"type": "quintic", "waypoints": ["home", [0.3, -1.4, 1.4, -1.6, -1.5, 0.2]],
                       "times": [0, 0.4]},
        "controller": {"type": "pd", "wn": 20},
        "output": output,
    }  # fmt: skip


def series_rows(path) -> dict[str, int]:
    """Rows of each scalar series of a recording (entity -> count)."""
    rows: dict[str, int] = defaultdict(int)
    for chunk in RrdReader(path).stream():
        batch = chunk.to_record_batch()
        if "Scalars:scalars" in batch.schema.names and "sim_time" in batch.schema.names:
            rows[chunk.entity_path] += batch.num_rows
    return rows


@pytest.fixture
def small_blocks(monkeypatch):
    monkeypatch.setattr(loop, "BLOCK_TICKS", 64)
    monkeypatch.setattr(stream, "OVERVIEW_ROWS", 100)


def test_a_streamed_run_writes_every_tick_and_the_metrics_of_every_tick(tmp_path, small_blocks):
    whole = run_scenario(raw(), out_dir=None)  # kept whole in memory
    streamed = run_scenario(raw(), out_dir=tmp_path / "run")
    table = pq.read_table(tmp_path / "run" / "timeseries.parquet")
    assert (
        table.num_rows == TICKS and pq.ParquetFile(tmp_path / "run" / "timeseries.parquet").num_row_groups > 5
    )
    assert table.column_names == list(whole.timeseries)
    for key, values in whole.timeseries.items():  # to the bit, whatever the encoding
        np.testing.assert_array_equal(table.column(key).to_numpy(), values, err_msg=key)
    chunk = pq.ParquetFile(tmp_path / "run" / "timeseries.parquet").metadata.row_group(0).column(1)
    assert "BYTE_STREAM_SPLIT" in chunk.encodings and chunk.compression == "LZ4"  # float bytes split, LZ4
    written = json.loads((tmp_path / "run" / "metrics.json").read_text())
    for key, value in whole.metrics.items():
        if key == "timing":
            continue
        if isinstance(value, float):
            assert math.isclose(written[key], value, rel_tol=1e-12, abs_tol=1e-15), key
        elif isinstance(value, dict) and key != "units":
            for sub, inner in value.items():
                assert math.isclose(written[key][sub], inner, rel_tol=1e-12, abs_tol=1e-15), (key, sub)
        else:
            assert written[key] == value, key
    # in memory: the overview, every 8th tick of the 800 (at most 100 rows)
    assert len(streamed.timeseries["time"]) == 100
    np.testing.assert_array_equal(
        streamed.timeseries["q/elbow_joint"], whole.timeseries["q/elbow_joint"][::8]
    )
    # the recording has every tick of every joint signal
    rows = series_rows(tmp_path / "run" / "recording.rrd")
    assert rows["/joints/3_elbow_joint/q"] == TICKS and rows["/joints/1_shoulder_pan_joint/voltage"] == TICKS


def test_record_every_thins_the_recording_only(tmp_path, small_blocks):
    run_scenario(raw(record_every=10), out_dir=tmp_path / "run")
    assert pq.read_table(tmp_path / "run" / "timeseries.parquet").num_rows == TICKS
    assert series_rows(tmp_path / "run" / "recording.rrd")["/joints/3_elbow_joint/q"] == TICKS // 10


def test_a_failure_while_streaming_leaves_no_file_behind(tmp_path, small_blocks, monkeypatch):
    calls = {"n": 0}
    original = stream.RunFiles.write

    def failing(self, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 4:
            raise OSError(28, "No space left on device")
        original(self, *args, **kwargs)

    monkeypatch.setattr(stream.RunFiles, "write", failing)
    with pytest.raises(
        ConfigError, match=r"cannot write .*(timeseries.parquet|recording.rrd).*the disk is full"
    ):
        run_scenario(raw(), out_dir=tmp_path / "run")
    assert not (tmp_path / "run").exists() or not [p for p in (tmp_path / "run").iterdir()
                                                    if not p.name.startswith(".")]  # fmt: skip


def test_a_large_recording_is_announced_before_the_run(tmp_path, monkeypatch):
    import trackctl.run as run

    scenario = load_scenario(raw())
    monkeypatch.setattr(run, "LARGE_RECORDING", recording_estimate(scenario) / 2)
    with pytest.warns(TrackctlWarning, match=r"recording.rrd will take about .* output.record_every: \d+"):
        run_scenario(scenario, out_dir=tmp_path / "run")
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        run_scenario(scenario, out_dir=tmp_path / "quiet", rerun=False)
    assert not [w for w in seen if "recording.rrd" in str(w.message)]


def test_without_the_recording_only_the_ee_body_is_kept_and_the_table_is_the_same(
    tmp_path, small_blocks, monkeypatch
):
    """A run writing its files without the recording copies the ee site's body out of the logged rows,
    not every body's pose: its table (ee columns included) is the recorded run's to the bit."""
    signals = loop.Simulation._signals
    kept: dict[object, set[str]] = {}  # per simulation (kept alive), in the order they ran: its signals

    def spied(self, *args, **kwargs):
        out = signals(self, *args, **kwargs)
        kept.setdefault(self, set()).update(out)
        return out

    monkeypatch.setattr(loop.Simulation, "_signals", spied)
    recorded = run_scenario(raw(), out_dir=tmp_path / "with")
    plain = run_scenario(raw(), out_dir=tmp_path / "without", rerun=False)
    with_rec, without = kept.values()
    assert {"xpos", "xquat", "ee_xpos"} <= with_rec  # every body, for the recording
    assert "ee_xpos" in without and not {"xpos", "xquat"} & without
    assert not (tmp_path / "without" / "recording.rrd").exists()
    a = pq.read_table(tmp_path / "with" / "timeseries.parquet")
    b = pq.read_table(tmp_path / "without" / "timeseries.parquet")
    assert "ee/x" in a.column_names and a.equals(b)

    def physics(metrics: dict) -> dict:
        return {k: v for k, v in metrics.items() if k != "timing"}

    assert physics(recorded.metrics) == physics(plain.metrics)
