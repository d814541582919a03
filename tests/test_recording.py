"""Tests of trackctl.output.recording: the .rrd file is valid, laid out as documented and holds the data."""

from __future__ import annotations

import subprocess
import sys
from collections import defaultdict
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pyarrow as pa
import pytest
import rerun as rr
from rerun.chunk import RrdReader

from trackctl.output import recording
from trackctl.output.recording import (
    ENTITY_PATHS,
    JOINT_SIGNALS,
    open_viewer,
    viewer_command,
    write_recording,
)

# Two hinges; a box, a capsule and two meshes (the second one so that its vertadr is not 0);
# an unnamed body, a body whose name needs sanitizing, and an ``ee`` site.
TINY_XML = """
<mujoco>
  <asset>
    <mesh name="tet" vertex="0 0 0  0.1 0 0  0 0.1 0  0 0 0.1"/>
    <mesh name="wedge" vertex="0 0 0  0.2 0 0  0 0.2 0  0 0 0.2  0.2 0.2 0"/>
  </asset>
  <worldbody>
    <geom name="floor" type="plane" size="1 1 0.1"/>
    <body name="upper arm" pos="0 0 0.1">
      <joint name="shoulder" type="hinge" axis="0 1 0"/>
      <geom type="box" size="0.05 0.05 0.2" pos="0 0 0.2" rgba="0.8 0.2 0.2 1"/>
      <body name="fore" pos="0 0 0.4">
        <joint name="elbow" type="hinge" axis="0 1 0"/>
        <geom type="capsule" fromto="0 0 0 0 0 0.3" size="0.03" rgba="0.2 0.8 0.2 1"/>
        <body pos="0 0 0.3">
          <geom type="mesh" mesh="tet" rgba="0.2 0.2 0.8 1"/>
          <geom type="mesh" mesh="wedge" pos="0 0 0.05"/>
          <site name="ee" pos="0 0 0.05"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""

JOINTS = ("shoulder", "elbow")


def rerun_cli() -> list[str]:
    """The ``rerun`` executable of the interpreter's rerun-sdk (the one ``trackctl replay`` starts)."""
    return viewer_command()


def read_recording(path: Path) -> dict[str, pa.Table]:
    """Every entity of the file's recording store as one table (temporal rows sorted by sim_time)."""
    reader = RrdReader(path)
    batches: dict[str, list[pa.RecordBatch]] = defaultdict(list)
    for chunk in reader.stream():
        batches[chunk.entity_path].append(chunk.to_record_batch())
    tables: dict[str, pa.Table] = {}
    for entity, parts in batches.items():
        table = pa.concat_tables([pa.Table.from_batches([b]) for b in parts], promote_options="permissive")
        if recording.TIMELINE in table.column_names:
            table = table.sort_by(recording.TIMELINE)
        tables[entity] = table
    return tables


def scalars_of(table: pa.Table) -> tuple[np.ndarray, np.ndarray]:
    """(times [s], values) of a Scalars entity's temporal rows."""
    rows = table.filter(pa.compute.is_valid(table["Scalars:scalars"]))
    t_ns = rows[recording.TIMELINE].cast(pa.int64()).to_numpy()
    values = np.array([v[0] for v in rows["Scalars:scalars"].to_pylist()])
    return t_ns * 1e-9, values


def non_null(table: pa.Table, column: str) -> list[Any]:
    """The non-null values of ``column`` (empty if the table lacks it)."""
    if column not in table.column_names:
        return []
    return [v for v in table[column].to_pylist() if v is not None]


@pytest.fixture(scope="module")
def tiny_model() -> mujoco.MjModel:
    """The two-link test arm."""
    return mujoco.MjModel.from_xml_string(TINY_XML)


def tiny_run(model: mujoco.MjModel, n: int = 500) -> tuple[np.ndarray, dict[str, np.ndarray], np.ndarray]:
    """Times, columns and qpos of a fake run with a known pattern."""
    t = np.arange(n) * 1e-3
    q_des = np.stack([0.5 * np.sin(2 * np.pi * t), -0.25 * t], axis=1)
    q = q_des + 0.01 * np.arange(n)[:, None] / n
    columns: dict[str, np.ndarray] = {}
    for k, joint in enumerate(JOINTS):
        columns[f"q/{joint}"] = q[:, k]
        columns[f"q_des/{joint}"] = q_des[:, k]
        columns[f"err/{joint}"] = q_des[:, k] - q[:, k]
        columns[f"voltage/{joint}"] = 12.0 * np.cos(t + k)
        columns[f"current/{joint}"] = np.full(n, 0.5 * (k + 1))
    for axis, values in zip("xyz", (t, 2 * t, 3 * t), strict=True):
        columns[f"ee/{axis}"] = values
    columns["solver/iterations"] = np.arange(n, dtype=float)
    assert model.nq == 2
    return t, columns, q


@pytest.fixture(scope="module")
def tiny_file(tmp_path_factory: pytest.TempPathFactory, tiny_model: mujoco.MjModel) -> Path:
    """A recording of the fake run, with two events."""
    path = tmp_path_factory.mktemp("rec") / "tiny.rrd"
    t, columns, q = tiny_run(tiny_model)
    write_recording(
        path,
        recording_name="tiny_test",
        model=tiny_model,
        times=t,
        columns=columns,
        joint_names=JOINTS,
        qpos=q,
        events=[(0.1, "started"), (0.25, "diverged at t=0.25 s, joint elbow")],
    )
    return path


def test_rrd_verify_accepts_the_file(tiny_file: Path) -> None:
    """The viewer's own loader reads the file without error."""
    result = subprocess.run(
        [*rerun_cli(), "rrd", "verify", str(tiny_file)], capture_output=True, text=True, timeout=60
    )
    assert result.returncode == 0, result.stderr


def test_file_holds_a_recording_and_a_blueprint(tiny_file: Path) -> None:
    """One recording store named after the run, plus the blueprint."""
    reader = RrdReader(tiny_file)
    [store] = reader.recordings()
    assert store.application_id == "tiny_test"
    assert [b.application_id for b in reader.blueprints()] == ["tiny_test"]


def test_entity_layout(tiny_file: Path, tiny_model: mujoco.MjModel) -> None:
    """Series, world and geometry entities sit where ENTITY_PATHS says."""
    entities = set(read_recording(tiny_file))
    for k, joint in enumerate(JOINTS):  # numbered in the robot's order: the viewer lists them so
        for signal in ("q", "q_des", "err", "voltage", "current"):
            assert f"/joints/{k + 1}_{joint}/{signal}" in entities
        for absent in ("dq", "dq_des", "torque"):  # not among the columns
            assert f"/joints/{k + 1}_{joint}/{absent}" not in entities
    assert {"/signals/ee/x", "/signals/ee/y", "/signals/ee/z", "/signals/solver/iterations"} <= entities
    assert {"/world", "/world/ee", "/world/ee_path", "/events"} <= entities
    assert "/world/ee_des" not in entities

    tip = tiny_model.nbody - 1
    assert tiny_model.body(tip).name == ""
    bodies = {"/world/bodies/upper_arm", "/world/bodies/fore", f"/world/bodies/body_{tip}"}
    assert bodies <= entities
    assert not any(" " in e for e in entities)
    geoms = {e for e in entities if "/geom_" in e}
    # The floor plane is not drawn; the box, the capsule and both meshes are.
    assert geoms == {
        f"/world/bodies/upper_arm/geom_{1}",
        f"/world/bodies/fore/geom_{2}",
        f"/world/bodies/body_{tip}/geom_{3}",
        f"/world/bodies/body_{tip}/geom_{4}",
    }
    assert set(JOINT_SIGNALS) >= {"q", "q_des", "err", "voltage", "current"}
    assert "/world/bodies/<body>/geom_<i>" in ENTITY_PATHS


def test_scalar_values_round_trip(tiny_file: Path, tiny_model: mujoco.MjModel) -> None:
    """A column reads back with its times and values, and per-joint/other columns keep theirs."""
    t, columns, _ = tiny_run(tiny_model)
    tables = read_recording(tiny_file)

    t_read, q_read = scalars_of(tables["/joints/2_elbow/q"])
    np.testing.assert_allclose(t_read, t, atol=1e-9)
    np.testing.assert_array_equal(q_read, columns["q/elbow"])
    assert q_read[100] == pytest.approx(-0.025 + 0.002)

    _, current = scalars_of(tables["/joints/1_shoulder/current"])
    np.testing.assert_array_equal(current, np.full(500, 0.5))
    _, iterations = scalars_of(tables["/signals/solver/iterations"])
    np.testing.assert_array_equal(iterations, np.arange(500.0))

    assert non_null(tables["/joints/2_elbow/q"], "SeriesLines:names") == [["q"]]
    assert non_null(tables["/joints/2_elbow/err"], "SeriesLines:names") == [["elbow"]]


def test_scalar_columns_are_encoded_as_rerun_encodes_them() -> None:
    """The recording builds its Scalars columns itself (no copy): they equal rerun's own encoding."""
    for values in (np.linspace(-1.0, 1.0, 7), np.array([1.0, np.nan, 3.0]), np.arange(6.0)[::2], np.zeros(0)):
        ours, theirs = recording.scalar_array(values), rr.components.ScalarBatch(values).as_arrow_array()
        assert ours.type == theirs.type and ours.null_count == theirs.null_count == 0
        assert (
            ours.to_numpy(zero_copy_only=False).tobytes() == theirs.to_numpy(zero_copy_only=False).tobytes()
        )


def test_body_poses_follow_qpos(tiny_file: Path, tiny_model: mujoco.MjModel) -> None:
    """Each body has one world pose per sample, equal to MuJoCo's forward kinematics."""
    _, _, q = tiny_run(tiny_model)
    table = read_recording(tiny_file)["/world/bodies/fore"]
    translations = np.array(non_null(table, "Transform3D:translation")).reshape(-1, 3)
    quaternions = np.array(non_null(table, "Transform3D:quaternion")).reshape(-1, 4)
    assert translations.shape == (500, 3)

    data = mujoco.MjData(tiny_model)
    data.qpos[:] = q[321]
    mujoco.mj_kinematics(tiny_model, data)
    body = tiny_model.body("fore").id
    np.testing.assert_allclose(translations[321], data.xpos[body], atol=1e-6)
    w, x, y, z = data.xquat[body]
    np.testing.assert_allclose(quaternions[321], [x, y, z, w], atol=1e-6)


def test_geometry_is_static_and_complete(tiny_file: Path, tiny_model: mujoco.MjModel) -> None:
    """Geoms carry their shape and local pose; the second mesh uses its own vertices."""
    tables = read_recording(tiny_file)
    tip = tiny_model.nbody - 1
    box = tables["/world/bodies/upper_arm/geom_1"]
    assert non_null(box, "Boxes3D:half_sizes") == [[pytest.approx([0.05, 0.05, 0.2])]]
    assert recording.TIMELINE not in box.column_names  # static
    np.testing.assert_allclose(non_null(box, "Transform3D:translation")[0], [[0.0, 0.0, 0.2]], atol=1e-6)

    capsule = tables["/world/bodies/fore/geom_2"]
    assert non_null(capsule, "Capsules3D:lengths") == [[pytest.approx(0.3)]]
    assert non_null(capsule, "Capsules3D:radii") == [[pytest.approx(0.03)]]

    wedge = tables[f"/world/bodies/body_{tip}/geom_4"]
    [positions] = non_null(wedge, "Mesh3D:vertex_positions")
    [indices] = non_null(wedge, "Mesh3D:triangle_indices")
    mesh = tiny_model.geom_dataid[4]
    start, count = tiny_model.mesh_vertadr[mesh], tiny_model.mesh_vertnum[mesh]
    expected = np.unique(np.asarray(tiny_model.mesh_vert[start : start + count], dtype=np.float32), axis=0)
    np.testing.assert_array_equal(np.unique(np.array(positions, dtype=np.float32), axis=0), expected)
    assert len(indices) == tiny_model.mesh_facenum[mesh]


def test_end_effector_path_and_events(tiny_file: Path, tiny_model: mujoco.MjModel) -> None:
    """The ee moves over time, its whole trail is static, and events are a text log."""
    t, _, _ = tiny_run(tiny_model)
    tables = read_recording(tiny_file)
    points = np.array(non_null(tables["/world/ee"], "Points3D:positions")).reshape(-1, 3)
    np.testing.assert_allclose(points, np.stack([t, 2 * t, 3 * t], axis=1), atol=1e-6)
    [strips] = non_null(tables["/world/ee_path"], "LineStrips3D:strips")
    assert len(strips) == 1 and len(strips[0]) == len(t)

    events = tables["/events"]
    assert non_null(events, "TextLog:text") == [["started"], ["diverged at t=0.25 s, joint elbow"]]
    np.testing.assert_allclose(events[recording.TIMELINE].cast(pa.int64()).to_numpy(), [1e8, 2.5e8])


def test_ee_falls_back_on_the_site_and_handles_divergence(tmp_path: Path, tiny_model: mujoco.MjModel) -> None:
    """Without ee/* columns the ``ee`` site is used; NaN rows leave the 3D playback, inf becomes NaN."""
    t, columns, q = tiny_run(tiny_model, n=50)
    q = q.copy()
    q[40:] = np.nan
    columns = {"q/shoulder": np.where(np.arange(50) >= 45, np.inf, columns["q/shoulder"])}
    path = tmp_path / "diverged.rrd"
    write_recording(
        path, recording_name="div", model=tiny_model, times=t, columns=columns, joint_names=JOINTS, qpos=q
    )
    tables = read_recording(path)
    ee = np.array(non_null(tables["/world/ee"], "Points3D:positions")).reshape(-1, 3)
    assert ee.shape == (40, 3)
    data = mujoco.MjData(tiny_model)
    data.qpos[:] = q[7]
    mujoco.mj_kinematics(tiny_model, data)
    np.testing.assert_allclose(ee[7], data.site("ee").xpos, atol=1e-6)
    assert len(non_null(tables["/world/bodies/fore"], "Transform3D:translation")) == 40
    _, values = scalars_of(tables["/joints/1_shoulder/q"])
    assert np.isnan(values[45:]).all() and np.isfinite(values[:45]).all()
    assert "/events" not in tables


def component_columns(path: Path, entities: set[str]) -> dict[tuple[str, str], tuple[Any, ...]]:
    """(entity, component) -> (static?, arrow type, archetype, component type, rows) for ``entities``.

    ``rows`` are the non-null (time, value) pairs in time order; for static data, only the last row
    written, (None, value), since it shadows the earlier ones in the viewer.
    """
    found: dict[tuple[str, str], tuple[Any, ...]] = {}
    rows: dict[tuple[str, str], list[tuple[Any, Any]]] = defaultdict(list)
    for chunk in RrdReader(path).stream():
        if chunk.entity_path not in entities:
            continue
        batch = chunk.to_record_batch()
        times = batch.column(recording.TIMELINE).cast(pa.int64()).to_pylist() if not chunk.is_static else None
        for field in batch.schema:
            meta = field.metadata or {}
            if meta.get(b"rerun:kind") != b"data":
                continue
            key = (chunk.entity_path, meta[b"rerun:component"].decode())
            archetype, component_type = meta.get(b"rerun:archetype"), meta.get(b"rerun:component_type")
            found[key] = (chunk.is_static, str(field.type), archetype, component_type)
            values = batch.column(field.name).to_pylist()
            if times is None:
                rows[key] = [(None, values[-1])]
            else:
                rows[key] += [(time, v) for time, v in zip(times, values, strict=True) if v is not None]
    return {key: (*found[key], sorted(rows[key], key=lambda r: r[0] or 0)) for key in found}


def packed(rgb: tuple[int, int, int]) -> int:
    """A colour as rerun stores it: 0xRRGGBBAA, opaque."""
    r, g, b = rgb
    return (r << 24) | (g << 16) | (b << 8) | 0xFF


def test_every_series_has_every_sample_and_its_style(tiny_file: Path, tiny_model: mujoco.MjModel) -> None:
    """All columns arrive whole (no decimation), each with the static legend name, colour and width."""
    t, columns, _ = tiny_run(tiny_model)
    tables = read_recording(tiny_file)
    shoulder, elbow = recording.PALETTE[0], recording.PALETTE[1]
    expected = {  # column -> (entity, name, colour or None, width)
        "q/shoulder": ("/joints/1_shoulder/q", "q", shoulder, 2.0),
        "q_des/elbow": ("/joints/2_elbow/q_des", "q_des", recording._DESIRED_COLOR, 1.0),
        "err/elbow": ("/joints/2_elbow/err", "elbow", elbow, 1.5),
        "current/elbow": ("/joints/2_elbow/current", "current", elbow, 2.0),
        "ee/y": ("/signals/ee/y", "ee/y", recording.TASK_AXES[1], 2.0),  # y: the task axis colour
        "solver/iterations": ("/signals/solver/iterations", "solver/iterations", None, 1.5),
    }
    for key, values in columns.items():
        signal, _, joint = key.partition("/")
        entity = (
            f"/joints/{JOINTS.index(joint) + 1}_{joint}/{signal}" if joint in JOINTS else f"/signals/{key}"
        )
        times, logged = scalars_of(tables[entity])
        np.testing.assert_allclose(times, t, atol=1e-9, err_msg=key)
        np.testing.assert_array_equal(logged, values, err_msg=key)
        assert len(non_null(tables[entity], "SeriesLines:names")) == 1, key
    styles = component_columns(tiny_file, {entity for entity, *_ in expected.values()})
    for entity, name, color, width in expected.values():
        static, *_, rows = styles[(entity, "SeriesLines:names")]
        assert static and rows == [(None, [name])]
        assert styles[(entity, "SeriesLines:widths")][-1] == [(None, [width])]
        if color is None:  # rerun picks one
            assert (entity, "SeriesLines:colors") not in styles
        else:
            assert styles[(entity, "SeriesLines:colors")][-1] == [(None, [packed(color)])]


# A link with a capsule; below it a flange with only a site, a body with only a collision geom
# (group 3, not shown), and one with a fully transparent geom.
BARE_BODIES_XML = """
<mujoco>
  <worldbody>
    <body name="link">
      <joint name="j" axis="0 0 1"/>
      <geom type="capsule" fromto="0 0 0 0 0 0.3" size="0.03"/>
      <body name="flange" pos="0 0 0.3"><site name="ee"/></body>
      <body name="collision" pos="0 0 0.3"><geom type="sphere" size="0.05" group="3"/></body>
      <body name="clear" pos="0 0 0.3"><geom type="sphere" size="0.05" rgba="1 1 1 0"/></body>
    </body>
  </worldbody>
</mujoco>
"""


def test_bodies_without_drawn_geoms_get_no_pose(tmp_path: Path) -> None:
    """Only bodies with something to draw carry a Transform3D (a bare one draws nothing)."""
    model = mujoco.MjModel.from_xml_string(BARE_BODIES_XML)
    n = 30
    t = np.arange(n) * 1e-3
    q = np.linspace(0.0, 1.0, n)[:, None]
    path = tmp_path / "bare.rrd"
    write_recording(
        path, recording_name="bare", model=model, times=t, columns={"q/j": q[:, 0]}, joint_names=["j"], qpos=q
    )
    tables = read_recording(path)
    assert len(non_null(tables["/world/bodies/link"], "Transform3D:translation")) == n
    bodies = {e for e in tables if e.startswith("/world/bodies/")}
    assert bodies == {"/world/bodies/link", "/world/bodies/link/geom_0"}
    assert "/world/bodies/<body>" in ENTITY_PATHS and "drawn geom" in ENTITY_PATHS["/world/bodies/<body>"]
    assert len(non_null(tables["/world/ee"], "Points3D:positions")) == n  # the site still gives the ee


def test_batched_chunks_match_rerun_s_own_logging(tmp_path: Path, tiny_model: mujoco.MjModel) -> None:
    """The record batches give the same components (types, descriptors, values) as log/send_columns."""
    t, columns, q = tiny_run(tiny_model, n=40)
    ours = tmp_path / "ours.rrd"
    write_recording(
        ours, recording_name="eq", model=tiny_model, times=t, columns=columns, joint_names=JOINTS, qpos=q
    )
    data = mujoco.MjData(tiny_model)
    fore = tiny_model.body("fore").id
    xpos, xquat = np.empty((len(t), 3)), np.empty((len(t), 4))
    for row in range(len(t)):
        data.qpos[:] = q[row]
        mujoco.mj_kinematics(tiny_model, data)
        xpos[row], xquat[row] = data.xpos[fore], data.xquat[fore][[1, 2, 3, 0]]
    ee = np.stack([columns[f"ee/{axis}"] for axis in "xyz"], axis=1)
    box = recording._geom_shape(tiny_model, 1, recording._geom_rgba(tiny_model, 1))
    assert box is not None

    reference = tmp_path / "reference.rrd"
    rec = rr.RecordingStream("eq")
    rec.save(reference)
    index = [rr.TimeColumn(recording.TIMELINE, duration=t)]
    rec.send_columns(
        "/joints/2_elbow/q", indexes=index, columns=rr.Scalars.columns(scalars=columns["q/elbow"])
    )
    q_style = rr.SeriesLines(names="q", colors=recording.PALETTE[1], widths=2.0)
    rec.log("/joints/2_elbow/q", q_style, static=True)
    rec.log(
        "/signals/ee/x", rr.SeriesLines(names="ee/x", colors=recording.TASK_AXES[0], widths=2.0), static=True
    )
    rec.send_columns("/signals/ee/x", indexes=index, columns=rr.Scalars.columns(scalars=columns["ee/x"]))
    pose = rr.Transform3D.columns(translation=xpos, quaternion=xquat)
    rec.send_columns("/world/bodies/fore", indexes=index, columns=pose)
    rec.send_columns("/world/ee", indexes=index, columns=rr.Points3D.columns(positions=ee))
    ee_style = rr.Points3D.from_fields(radii=rr.Radius.ui_points(6.0), colors=recording._EE_COLOR)
    rec.log("/world/ee", ee_style, static=True)
    unrotated = rr.Quaternion(xyzw=[0, 0, 0, 1])
    geom_pose = rr.Transform3D(translation=tiny_model.geom_pos[1], quaternion=unrotated)
    rec.log("/world/bodies/upper_arm/geom_1", geom_pose, box, static=True)
    rec.log("/world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    rec.flush()
    rec.disconnect()

    entities = {
        "/joints/2_elbow/q",
        "/signals/ee/x",
        "/world/bodies/fore",
        "/world/ee",
        "/world/bodies/upper_arm/geom_1",
        "/world",
    }
    expected = component_columns(reference, entities)
    assert len(expected) >= 15
    assert component_columns(ours, entities) == expected


def test_series_styles_can_be_replaced(tmp_path: Path, tiny_model: mujoco.MjModel) -> None:
    """log_series_styles after log_run wins over the run's own styles (as compare's per-run colours)."""
    t, columns, q = tiny_run(tiny_model, n=10)
    path = tmp_path / "restyled.rrd"
    rec = rr.RecordingStream("restyled")
    rec.save(path)
    logged = recording.log_run(
        rec, model=tiny_model, times=t, columns=columns, joint_names=JOINTS, qpos=q, root="/run a"
    )
    assert logged.joint_path("elbow", "q") == "/run_a/joints/2_elbow/q"
    styles = {e: recording.SeriesStyle("run a", (10, 20, 30), 1.8) for e in logged.series}
    recording.log_series_styles(rec, styles)
    rec.flush()
    rec.disconnect()
    found = component_columns(path, {"/run_a/joints/2_elbow/q", "/run_a/signals/ee/x"})
    for entity in ("/run_a/joints/2_elbow/q", "/run_a/signals/ee/x"):
        assert found[(entity, "SeriesLines:names")][-1] == [(None, ["run a"])]
        assert found[(entity, "SeriesLines:colors")][-1] == [(None, [packed((10, 20, 30))])]
        assert found[(entity, "SeriesLines:widths")][-1] == [(None, [pytest.approx(1.8)])]


def test_two_writes_in_one_process_stay_separate(tmp_path: Path, tiny_model: mujoco.MjModel) -> None:
    """Each call writes its own file; the global recording is left alone."""
    t, columns, q = tiny_run(tiny_model, n=20)
    for name in ("first", "second"):
        write_recording(
            tmp_path / f"{name}.rrd",
            recording_name=name,
            model=tiny_model,
            times=t,
            columns={"q/elbow": columns["q/elbow"] + (name == "second")},
            joint_names=JOINTS,
            qpos=q,
        )
    assert rr.get_global_data_recording() is None
    _, first = scalars_of(read_recording(tmp_path / "first.rrd")["/joints/2_elbow/q"])
    _, second = scalars_of(read_recording(tmp_path / "second.rrd")["/joints/2_elbow/q"])
    np.testing.assert_allclose(second - first, 1.0)
    assert RrdReader(tmp_path / "second.rrd").recordings()[0].application_id == "second"


def test_recording_name_becomes_a_valid_application_id(tmp_path: Path, tiny_model: mujoco.MjModel) -> None:
    """A name with ``/`` (as the runner gives, "trackctl/<scenario>") is stored as a clean id."""
    t, _, q = tiny_run(tiny_model, n=5)
    path = tmp_path / "named.rrd"
    write_recording(
        path, recording_name="trackctl/ur5.v2", model=tiny_model, times=t, columns={}, joint_names=(), qpos=q
    )
    assert RrdReader(path).recordings()[0].application_id == "trackctl-ur5-v2"
    properties = read_recording(path)["/__properties"]
    assert non_null(properties, "RecordingInfo:name") == [["trackctl/ur5.v2"]]


def test_shape_mismatch_is_rejected(tmp_path: Path, tiny_model: mujoco.MjModel) -> None:
    """Columns and qpos must have one row per sample."""
    t, columns, q = tiny_run(tiny_model, n=10)
    kwargs = {"recording_name": "bad", "model": tiny_model, "times": t, "joint_names": JOINTS}
    with pytest.raises(ValueError, match="q/elbow"):
        write_recording(tmp_path / "a.rrd", columns={"q/elbow": np.zeros(9)}, qpos=q, **kwargs)
    with pytest.raises(ValueError, match="qpos"):
        write_recording(tmp_path / "b.rrd", columns=columns, qpos=q[:, :1], **kwargs)


def chain_xml(n_joints: int) -> str:
    """A serial chain of ``n_joints`` hinges with capsule links and an ``ee`` site."""
    body = '<site name="ee" pos="0 0 0.2"/>'
    for k in reversed(range(n_joints)):
        axis = "0 0 1" if k % 2 == 0 else "0 1 0"
        body = (
            f'<body name="link{k}" pos="0 0 {0.2 if k else 0.0}">'
            f'<joint name="j{k}" axis="{axis}"/>'
            f'<geom type="capsule" fromto="0 0 0 0 0 0.2" size="0.04"/>{body}</body>'
        )
    return f"<mujoco><worldbody>{body}</worldbody></mujoco>"


def test_seven_joints_twenty_thousand_samples(tmp_path: Path) -> None:
    """A long 7-joint run is written with every series and body entity."""
    model = mujoco.MjModel.from_xml_string(chain_xml(7))
    joints = [f"j{k}" for k in range(7)]
    n = 20_000
    t = np.arange(n) * 1e-3
    q = 0.5 * np.sin(t[:, None] + np.arange(7))
    columns = {f"{signal}/{j}": q[:, k] for k, j in enumerate(joints) for signal in JOINT_SIGNALS}
    columns |= {f"ee/{axis}": t for axis in "xyz"} | {f"ee_des/{axis}": t for axis in "xyz"}
    path = tmp_path / "seven.rrd"
    write_recording(
        path, recording_name="seven", model=model, times=t, columns=columns, joint_names=joints, qpos=q
    )
    assert path.stat().st_size > 0
    tables = read_recording(path)
    joint_entities = {e for e in tables if e.startswith("/joints/")}
    assert len(joint_entities) == 7 * len(JOINT_SIGNALS)
    assert len({e for e in tables if e.startswith("/signals/")}) == 6
    assert len({e for e in tables if e.startswith("/world/bodies/") and "/geom_" not in e}) == 7
    assert len({e for e in tables if "/geom_" in e}) == 7
    assert {"/world/ee", "/world/ee_des", "/world/ee_path"} <= set(tables)
    assert len(non_null(tables["/joints/7_j6/torque"], "Scalars:scalars")) == n


def test_open_viewer_runs_the_bundled_viewer(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The viewer gets the file (and --web-viewer on localhost for web); its exit code is returned."""
    calls: list[list[str]] = []

    class FakePopen:
        def __init__(self, cmd: list[str], start_new_session: bool) -> None:
            assert start_new_session  # its own process group, stopped with trackctl
            calls.append(cmd)
            self.pid = -1

        def wait(self, timeout: float | None = None) -> int:
            return 3

    rrd = tmp_path / "x.rrd"
    rrd.write_bytes(b"")
    monkeypatch.setattr(subprocess, "Popen", FakePopen)
    monkeypatch.setenv("DISPLAY", ":0")
    assert open_viewer(rrd) == 3
    assert open_viewer(rrd, web=True) == 3
    native, web = calls
    assert Path(native[0]).name in ("rerun", Path(sys.executable).name)
    assert str(rrd) in native and "--web-viewer" not in native and "127.0.0.1" in native
    assert "--web-viewer" in web and web[web.index("--bind") + 1] == "127.0.0.1"
    with pytest.raises(FileNotFoundError):
        open_viewer(tmp_path / "missing.rrd")


def test_replay_without_a_display_says_so_in_one_line_and_names_web(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from trackctl.cli.main import main

    started: list[list[str]] = []
    monkeypatch.setattr(subprocess, "run", lambda cmd, check: started.append(cmd))
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(sys, "platform", "linux")
    rrd = tmp_path / "recording.rrd"
    rrd.write_bytes(b"")
    assert main(["replay", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and err.startswith("trackctl: error: no display to open the viewer on")
    assert err.endswith(f"trackctl replay {rrd} --web")
    assert started == []  # nothing was started
    assert recording.has_display({"WAYLAND_DISPLAY": "wayland-0"}, "linux")
    assert recording.has_display({}, "darwin") and not recording.has_display({}, "linux")


# ---------------------------------------------------------------- what the viewer opens on


def test_a_task_space_run_opens_on_its_cartesian_error_with_the_joints_a_tab_away(tmp_path: Path) -> None:
    from blueprints import read_blueprint

    from trackctl.run import run_scenario

    result = run_scenario("ur5_circle_cartesian_decoupled", {"sim.duration": 0.5}, out_dir=tmp_path / "task")
    root = read_blueprint(tmp_path / "task" / "recording.rrd")
    world, plots = root.children
    assert world.kind == "view" and world.name.startswith("Arm (3D)")
    [tabs] = [plots] if plots.kind == "tabs" else plots.children
    # three tabs: the task-space error, the joints as a joint-space run shows them, the ee position
    assert [t.name for t in tabs.children] == [
        "Task space",
        "Joints",
        "End-effector position (colour) vs desired (white)",
    ]
    assert [t[0] for t in tabs.children[1].tabs()] == [
        "Position: q (colour) vs q_des (white)",
        "Tracking error [rad]",
    ]
    position, orientation = tabs.children[0].views()
    # the error's size (tens of µm over 0.5 s) picks the unit
    peak = np.nanmax(result.timeseries["ee_error/position"])
    assert 1e-6 < peak < 1e-4
    assert position.name == "End-effector position error X_d − x [µm]"
    assert orientation.name.endswith("[µrad]") or orientation.name.endswith("[nrad]")
    assert position.contents == [f"/task/position_error/{a}" for a in ("x", "y", "z", "norm")]
    assert orientation.contents == ["/task/orientation_error/angle"]
    tables = read_recording(tmp_path / "task" / "recording.rrd")
    _, norm = scalars_of(tables["/task/position_error/norm"])
    np.testing.assert_allclose(norm, result.timeseries["ee_error/position"] * 1e6)  # in µm
    assert not [e for e in tables if e.startswith("/signals/ee_error/")]  # logged once, under /task
    # torque drives: no voltage or current tab (the amplifier's are still in the file)
    assert "Voltage" not in {t for group in tabs.children[1].tabs() for t in group}
    assert "/joints/1_shoulder_pan_joint/voltage" in tables


def test_joints_are_numbered_so_the_viewer_lists_them_in_the_robots_order(tmp_path: Path) -> None:
    """The viewer sorts a plot's series by entity path (naturally: 2 before 10); UR5's joints are not
    alphabetical (shoulder_pan, shoulder_lift, elbow, ...), so their entities carry the joint's number."""
    import re

    from trackctl.run import run_scenario

    result = run_scenario("ur5_quintic_pd", {"sim.duration": 0.05}, out_dir=tmp_path / "ur5")
    entities = {e for e in read_recording(tmp_path / "ur5" / "recording.rrd") if e.endswith("/err")}
    order = sorted(entities, key=lambda e: [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", e)])
    assert [e.split("/")[2].split("_", 1)[1] for e in order] == list(result.robot.joint_names)
    assert recording.joint_entity(9, "joint10", 12) == "10_joint10"
    assert recording.joint_entity(1, "joint2", 12) == "02_joint2"  # sorts before 10 in plain order too
    assert recording.joint_entity(1, "a b", 6) == "2_a_b"


def test_the_3d_view_looks_at_the_arm_from_just_far_enough(tiny_model: mujoco.MjModel) -> None:
    """The camera aims at the middle of the arm and its path, 1.8 bounding radii away: the 3D panel is
    taller than wide (the left third of a 16:10 window), so its horizontal field is narrower than the
    60° vertical one, and from 1.3 radii a long arm (the Z1's gripper) left the panel."""
    points = np.array([[[0.0, 0.0, 0.0], [0.4, 0.2, 0.6]], [[0.1, 0.0, 0.0], [np.nan, np.nan, np.nan]]])
    eye = recording._eye(tiny_model, [points])
    target = np.asarray(eye.look_target.as_arrow_array().to_pylist()[0])
    position = np.asarray(eye.position.as_arrow_array().to_pylist()[0])
    np.testing.assert_allclose(target, [0.2, 0.1, 0.3], atol=1e-6)  # the middle, NaN rows ignored
    margin = float(np.max(tiny_model.geom_rbound))
    radius = max(np.linalg.norm([0.4, 0.2, 0.6]) / 2 + margin, float(tiny_model.stat.extent), 0.15)
    assert np.linalg.norm(position - target) == pytest.approx(1.8 * radius, rel=1e-6)
    assert position[2] > target[2]  # from above


def test_replay_web_stops_its_viewer_on_sigterm(tmp_path):
    """``trackctl replay --web`` is stopped by SIGTERM with its viewer (launcher and binary: one process
    group): nothing is left listening on the viewer's ports."""
    import signal
    import socket
    import subprocess
    import sys
    import time

    from trackctl.run import run_scenario

    run_scenario("single_joint_step", {"sim.duration": 0.2}, out_dir=tmp_path / "r")

    def listening(port: int) -> bool:
        with socket.socket() as s:
            return s.connect_ex(("127.0.0.1", port)) == 0

    if listening(9090):
        pytest.skip("another viewer holds port 9090")
    proc = subprocess.Popen([sys.executable, "-m", "trackctl", "replay", str(tmp_path / "r"), "--web"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)  # fmt: skip
    try:
        deadline = time.monotonic() + 30
        while not listening(9090) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert listening(9090)
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=20) == 130
        deadline = time.monotonic() + 10
        while listening(9090) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not listening(9090) and not listening(9876)
    finally:
        if proc.poll() is None:
            proc.kill()
