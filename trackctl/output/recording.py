"""Rerun recordings of a simulation run: writing the ``.rrd`` file and opening it in the viewer.

A run is logged once, at its end, in columns: one Arrow record batch holds every entity's
static data and one more every time series and body pose (``send_record_batch``; rerun makes
it one chunk per entity), so the Python cost barely grows with the number of series and
bodies. The file carries a blueprint laid out for trajectory tracking, so that opening it
shows the arm in 3D next to q vs q_des, tracking error, voltage and current plots.

The entity layout is described by :data:`ENTITY_PATHS`; other code (and the tests) rely on it.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import os
import re
import shutil
import signal
import subprocess
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Final, TypeVar

import mujoco
import numpy as np
import numpy.typing as npt
import pyarrow as pa
import rerun as rr
import rerun.blueprint as rrb

from trackctl.errors import ViewerError
from trackctl.output.scale import si_scale
from trackctl.output.style import ERROR, PALETTE, TASK_AXES
from trackctl.sim.robot import combined_unit, joint_units

__all__ = [
    "ENTITY_PATHS",
    "JOINT_SIGNALS",
    "TIMELINE",
    "LoggedRun",
    "RecordingWriter",
    "SeriesStyle",
    "application_id",
    "body_entity_names",
    "has_display",
    "joint_entity",
    "log_run",
    "log_series_styles",
    "open_viewer",
    "run_blueprint",
    "sanitize_entity_part",
    "viewer_command",
    "write_recording",
]

#: Name of the (duration, seconds) timeline every sample is indexed on.
TIMELINE: Final = "sim_time"

#: Per-joint signals: a column ``"<signal>/<joint>"`` goes to ``/joints/<k>_<joint>/<signal>`` (k: the joint's
#: number in the robot, from 1; :func:`joint_entity`).
JOINT_SIGNALS: Final = ("q", "q_des", "err", "dq", "dq_des", "torque", "voltage", "current")

#: The entity layout of a recording (pattern -> what is logged there).
ENTITY_PATHS: Final[Mapping[str, str]] = MappingProxyType(
    {
        "/joints/<k>_<joint>/<signal>": (
            "Scalars over sim_time for each column '<signal>/<joint>' with <signal> in "
            "q, q_des, err, dq, dq_des, torque, voltage, current (only those present); k: the joint's "
            "number in the robot (1, 2, ...), so that the viewer lists the joints in the robot's order"
        ),
        "/signals/<a>/<b>": "Scalars over sim_time for any other column 'a/b' (e.g. /signals/ee/x)",
        "/task/position_error/<x|y|z|norm>": (
            "Scalars over sim_time: the end effector's X_d − x per axis and |X_d − x| (ee_error/*), in the "
            "unit their size calls for (mm, µm: the view's title names it)"
        ),
        "/task/orientation_error/angle": (
            "Scalars over sim_time: the end effector's orientation error (ee_error/orientation), mrad or µrad"
        ),
        "/world": "3D root, static ViewCoordinates RIGHT_HAND_Z_UP (MuJoCo's world frame)",
        "/world/ee": "Points3D over sim_time: the end-effector position (columns ee/x, ee/y, ee/z)",
        "/world/ee_des": "Points3D over sim_time: the desired end-effector position (ee_des/*), if present",
        "/world/ee_path": "static LineStrips3D: the whole ee trail (and the desired one, if present)",
        "/world/bodies/<body>": (
            "Transform3D over sim_time: the body's world pose, from mj_kinematics; only bodies "
            "with a drawn geom (a bare transform shows nothing)"
        ),
        "/world/bodies/<body>/geom_<i>": (
            "static: geom i's local pose (Transform3D) and shape (Mesh3D, Boxes3D, Ellipsoids3D, "
            "Capsules3D or Cylinders3D); planes, height fields and SDFs are not drawn"
        ),
        "/events": "TextLog over sim_time: notes such as divergence",
    }
)

_T = TypeVar("_T")

_ENTITY_PART = re.compile(r"[^A-Za-z0-9_-]+")

_DESIRED_COLOR: Final = (220, 220, 220)
_EE_COLOR: Final = (255, 200, 40)
_EE_DES_COLOR: Final = (90, 200, 255)

# Geom groups the MuJoCo viewer shows by default; higher groups are usually collision geoms.
_VISIBLE_GEOM_GROUPS: Final = 3


def sanitize_entity_part(name: str) -> str:
    """Return ``name`` as one safe entity-path part (letters, digits, ``_`` and ``-`` only).

    Leading and trailing underscores are dropped too: rerun reserves paths starting with ``__``.
    """
    part = _ENTITY_PART.sub("_", name.strip()).strip("_")
    return part or "unnamed"


def application_id(recording_name: str) -> str:
    """The rerun application id of a recording: ``recording_name`` with ``-`` for unsafe characters.

    Rerun 0.41 "migrates" ids holding e.g. ``/`` or ``.`` into entry names with a hash suffix
    (and warns), so ``"trackctl/ur5"`` is written as ``"trackctl-ur5"``; the recording's name
    property keeps ``recording_name`` as given.
    """
    return re.sub(r"[^A-Za-z0-9_-]+", "-", recording_name).strip("-") or "trackctl"


def body_entity_names(model: mujoco.MjModel) -> list[str]:
    """Entity-path part of every body (``body_<id>`` for unnamed ones), unique per model."""
    names: list[str] = []
    seen: set[str] = set()
    for body_id in range(model.nbody):
        raw = model.body(body_id).name
        name = sanitize_entity_part(raw) if raw else f"body_{body_id}"
        if name in seen:
            name = f"{name}_{body_id}"
        seen.add(name)
        names.append(name)
    return names


def write_recording(
    path: Path,
    *,
    recording_name: str,
    model: mujoco.MjModel,
    times: np.ndarray,
    columns: Mapping[str, np.ndarray],
    joint_names: Sequence[str],
    qpos: np.ndarray,
    events: Sequence[tuple[float, str]] = (),
    body_poses: tuple[np.ndarray, np.ndarray] | None = None,
    space: str = "joint",
    voltage_drives: bool = True,
) -> None:
    """Write one run to the ``.rrd`` file ``path``, with its blueprint.

    Args:
        path: Output file (overwritten).
        recording_name: The recording's name; also its application id (see :func:`application_id`).
        model: Compiled model; its bodies and geoms give the 3D playback.
        times: ``(N,)`` sample times [s], logged on the duration timeline ``sim_time``.
        columns: ``(N,)`` time series keyed ``"<signal>/<joint>"`` (see :data:`JOINT_SIGNALS`)
            or anything else (``"ee/x"`` ...), which goes under ``/signals``. Infinite values
            are logged as NaN so that they do not wreck the plots' ranges.
        joint_names: Joints (in display order) whose ``<signal>/<joint>`` columns are per-joint.
        qpos: ``(N, model.nq)`` joint positions, one row per sample. Rows with non-finite
            values (a diverged run) are left out of the 3D playback.
        events: ``(time, text)`` notes logged as a text log.
        body_poses: ``(N, nbody, 3)`` world positions and ``(N, nbody, 4)`` orientations
            (w, x, y, z) of the bodies at the samples, if the caller has them (the loop logs
            them); otherwise they are computed from ``qpos`` by forward kinematics.
        space: the controller's declared space (:attr:`trackctl.controller.Controller.space`):
            ``task`` opens the viewer on the end-effector error, ``joint`` on the joints.
        voltage_drives: whether any drive is voltage-driven (else no voltage and current tabs: a torque
            drive's amplifier voltage and current stay in the file).

    Raises:
        ValueError: If the arrays' shapes do not agree.
    """
    writer = RecordingWriter(
        path, recording_name=recording_name, model=model, joint_names=joint_names, space=space,
        voltage_drives=voltage_drives,
    )  # fmt: skip
    try:
        writer.add(times, columns, qpos, body_poses)
        writer.close(events)
    finally:
        writer.disconnect()


class RecordingWriter:
    """One run's ``.rrd`` written block by block as the run goes (:mod:`trackctl.output.stream`): the
    first block with the arm's geometry, the styles and the camera, the next ones as continuations
    (only what changes over ``sim_time``); :meth:`close` adds the whole ee path, the events and the
    blueprint. Arguments as in :func:`write_recording`."""

    def __init__(
        self,
        path: Path,
        *,
        recording_name: str,
        model: mujoco.MjModel,
        joint_names: Sequence[str],
        space: str = "joint",
        voltage_drives: bool = True,
    ) -> None:
        self.model, self.joint_names = model, tuple(joint_names)
        self.space, self.voltage_drives = space, voltage_drives
        # A stream of its own (not the global one): safe to use several times in one process.
        self.rec: rr.RecordingStream | None = rr.RecordingStream(application_id(recording_name))
        self.rec.save(path)
        self.rec.send_recording_name(recording_name)
        self.logged: LoggedRun | None = None
        self.blocks = 0

    def add(
        self,
        times: np.ndarray,
        columns: Mapping[str, np.ndarray],
        qpos: np.ndarray,
        body_poses: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> None:
        """The next samples of the run (ValueError if the arrays' shapes do not agree)."""
        assert self.rec is not None, "RecordingWriter.add after close"
        t, q, series = _validated(self.model, times, columns, qpos)
        poses = _validated_poses(self.model, t.shape[0], body_poses)
        logged = _log_run(self.rec, self.model, t, q, series, self.joint_names, (), "", poses,
                          more_of=self.logged)  # fmt: skip
        if self.logged is None:
            self.logged = logged
        self.blocks += 1

    def close(
        self,
        events: Sequence[tuple[float, str]] = (),
        path: tuple[np.ndarray | None, np.ndarray | None] | None = None,
    ) -> None:
        """``events``, the blueprint and, when the run came in several blocks, the whole ee path ``path``
        (ee, ee_des: (N, 3) [m], e.g. every k-th tick; the first block drew its own); flushed."""
        assert self.rec is not None and self.logged is not None, "RecordingWriter.close before add"
        if self.blocks > 1 and path is not None:
            strips = ee_path(*path)
            if strips is not None:
                self.rec.log("/world/ee_path", strips, static=True)
        if events:
            _log_events(self.rec, events, "")
        blueprint = run_blueprint(
            dataclasses.replace(self.logged, has_events=bool(events)), self.space, self.voltage_drives
        )
        self.rec.send_blueprint(blueprint, make_active=True, make_default=True)
        self.rec.flush()

    def disconnect(self) -> None:
        """End the stream (the file is complete after :meth:`close`)."""
        if self.rec is not None:
            self.rec.disconnect()
            self.rec = None


@dataclass(frozen=True)
class LoggedRun:
    """What :func:`log_run` logged: the root, the series entities and what a blueprint needs."""

    root: str  # "" or "/<part>": every entity path of the run starts with it
    series: Mapping[str, str]  # logged time-series entity path -> column key
    eye: rrb.EyeControls3D  # a camera framing the arm and its end-effector path
    has_events: bool
    layout: _JointLayout = field(repr=False)
    task_units: Mapping[str, str] = field(default_factory=dict)  # display unit of the /task error series
    task_scales: Mapping[str, tuple[float, str]] = field(default_factory=dict)  # (factor, unit) of them
    drawn: frozenset[int] = frozenset()  # the bodies with a drawn geom (the ones given poses)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The per-joint columns' joints, in display order."""
        return tuple(j.name for j in self.layout.joints)

    def joint_path(self, joint: str, signal: str) -> str:
        """Entity path of ``signal`` of ``joint``: ``<root>/joints/<k>_<joint>/<signal>``."""
        return f"{self.root}/joints/{self.layout.by_name()[joint].entity}/{signal}"

    def unit(self, joint: str, signal: str) -> str:
        """Display unit of ``signal`` of ``joint`` (rad or m, V, A ...)."""
        return self.layout.by_name()[joint].unit(signal)


def log_run(
    rec: rr.RecordingStream,
    *,
    model: mujoco.MjModel,
    times: np.ndarray,
    columns: Mapping[str, np.ndarray],
    joint_names: Sequence[str],
    qpos: np.ndarray,
    events: Sequence[tuple[float, str]] = (),
    root: str = "",
    scales: TaskScales | None = None,
    body_poses: tuple[np.ndarray, np.ndarray] | None = None,
    more_of: LoggedRun | None = None,
) -> LoggedRun:
    """Log one run into the open stream ``rec`` under ``root`` (no blueprint), for merged recordings and
    live views.

    The entities are those of :data:`ENTITY_PATHS` with ``root`` in front (``root="/pd"`` gives
    ``/pd/joints/<k>_<joint>/<signal>``, ``/pd/world/...``); arguments as in :func:`write_recording`.
    ``root`` is sanitized part by part (``"pd gravity"`` -> ``/pd_gravity``). ``scales``: the task-space
    error's display scales (:func:`task_scales`; default: from this run's own columns). ``more_of``: the
    samples continue a run logged before (a live view's next chunk): only what changes over
    ``sim_time`` is sent, with that run's scales; the geometry and the styles were sent with it.

    Raises:
        ValueError: If the arrays' shapes do not agree.
    """
    t, q, series = _validated(model, times, columns, qpos)
    poses = _validated_poses(model, t.shape[0], body_poses)
    parts = [sanitize_entity_part(p) for p in root.split("/") if p.strip()]
    return _log_run(
        rec, model, t, q, series, joint_names, events, "".join(f"/{p}" for p in parts), poses, scales, more_of
    )


def _validated(
    model: mujoco.MjModel, times: npt.ArrayLike, columns: Mapping[str, np.ndarray], qpos: npt.ArrayLike
) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """Times, qpos and columns as float arrays of matching shapes (ValueError otherwise)."""
    t = np.asarray(times, dtype=np.float64)
    if t.ndim != 1:
        raise ValueError(f"times must be 1-D, got shape {t.shape}")
    n = t.shape[0]
    q = np.asarray(qpos, dtype=np.float64)
    if q.shape != (n, model.nq):
        raise ValueError(f"qpos must have shape ({n}, {model.nq}), got {q.shape}")
    return t, q, {key: _as_series(key, value, n) for key, value in columns.items()}


def _validated_poses(
    model: mujoco.MjModel, n: int, poses: tuple[np.ndarray, np.ndarray] | None
) -> tuple[np.ndarray, np.ndarray] | None:
    """Body poses as float arrays of shapes (n, nbody, 3) and (n, nbody, 4) (ValueError otherwise)."""
    if poses is None:
        return None
    xpos, xquat = (np.asarray(a, dtype=np.float64) for a in poses)
    if xpos.shape != (n, model.nbody, 3) or xquat.shape != (n, model.nbody, 4):
        raise ValueError(
            f"body_poses must have shapes ({n}, {model.nbody}, 3) and ({n}, {model.nbody}, 4), "
            f"got {xpos.shape} and {xquat.shape}"
        )
    return xpos, xquat


def _log_run(
    rec: rr.RecordingStream,
    model: mujoco.MjModel,
    t: np.ndarray,
    q: np.ndarray,
    series: Mapping[str, np.ndarray],
    joint_names: Sequence[str],
    events: Sequence[tuple[float, str]],
    root: str,
    poses: tuple[np.ndarray, np.ndarray] | None = None,
    scales: TaskScales | None = None,
    more_of: LoggedRun | None = None,
) -> LoggedRun:
    """Log series, world and events of validated arrays under ``root`` (``more_of``: :func:`log_run`).

    Everything static goes out in one record batch, and everything over ``sim_time`` in one more per
    distinct set of samples (one in all, unless the run diverged): rerun splits each batch into
    the same per-entity chunks that one ``log``/``send_columns`` call per entity would give.
    """
    joints = _JointLayout.build(model, joint_names)
    static, timeline = _Columns(discard=more_of is not None), _Timeline(t)
    if more_of is not None:  # a continuation: on the scales of what came before
        scales = more_of.task_scales
    scales = dict(scales) if scales is not None else task_scales(series)
    # the task-space error goes under /task only (in display units), not also under /signals
    plain = {k: v for k, v in series.items() if not k.startswith("ee_error/")}
    series_entities = _add_series(static, timeline.rows(), plain, joints, root)
    series_entities.update(_add_task_series(static, timeline.rows(), series, root, scales))
    eye, drawn = _add_world(
        static, timeline, model, q, series, root, poses, more_of.drawn if more_of else None
    )
    if more_of is not None:  # the geometry, the styles, the ee path and the camera: once
        eye = more_of.eye
    timeline.send(rec)
    static.send(rec)
    if events:
        _log_events(rec, events, root)
    units = {k: u for k, (_, u) in scales.items()}
    return LoggedRun(root, series_entities, eye, bool(events), joints, units, dict(scales), frozenset(drawn))


def open_viewer(path: Path, *, web: bool = False) -> int:
    """Open the recording ``path`` in the Rerun viewer shipped with rerun-sdk and wait for it.

    Args:
        path: An ``.rrd`` file.
        web: Serve the recording to a browser (the viewer's ``--web-viewer``) on localhost
            instead of opening a native window.

    Returns:
        The viewer's exit code.

    Raises:
        FileNotFoundError: If ``path`` does not exist.
        ViewerError: For a native window on a Linux machine without a display (no ``DISPLAY`` nor
            ``WAYLAND_DISPLAY``), before anything is started.
    """
    rrd = Path(path)
    if not rrd.is_file():
        raise FileNotFoundError(f"no recording at {rrd}")
    if not web and not has_display():
        raise ViewerError(
            f"no display to open the viewer on (DISPLAY and WAYLAND_DISPLAY are unset); "
            f"serve it to a browser instead: trackctl replay {rrd} --web"
        )
    # The viewer also starts a gRPC server (and, for web, an HTTP one): keep them on localhost.
    cmd = [*viewer_command(), str(rrd), "--bind", "127.0.0.1"]
    if web:
        cmd.append("--web-viewer")
    # its own process group: the launcher and the viewer it starts go together when trackctl is stopped
    proc = subprocess.Popen(cmd, start_new_session=True)
    try:
        return proc.wait()
    except BaseException:  # Ctrl-C or SIGTERM (the CLI turns it into KeyboardInterrupt)
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(5.0)
        except subprocess.TimeoutExpired:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGKILL)
        raise


def has_display(environ: Mapping[str, str] | None = None, platform: str | None = None) -> bool:
    """True where a native window can open: always on macOS and Windows, on Linux with an X11 or
    Wayland display."""
    env = os.environ if environ is None else environ
    if not (platform or sys.platform).startswith("linux"):
        return True
    return bool(env.get("DISPLAY") or env.get("WAYLAND_DISPLAY"))


def viewer_command() -> list[str]:
    """The command that starts the rerun viewer of this interpreter's rerun-sdk."""
    beside = Path(sys.executable).with_name("rerun")
    if beside.is_file():
        return [str(beside)]
    found = shutil.which("rerun")
    return [found] if found else [sys.executable, "-m", "rerun"]


_ONE_ROW: Final = pa.array([0, 1], pa.int32())  # list offsets of one row holding one instance


class _Columns:
    """Component columns of many entities, sent to rerun as ONE record batch (static, or over one index).

    :meth:`rerun.RecordingStream.send_record_batch` splits the batch into one chunk per entity, the
    chunks that one ``send_columns`` call (temporal) or ``log(..., static=True)`` call (static) per
    entity would give, but at the cost of a single Python call: per-entity calls made Python overhead
    the bulk of writing a recording. The arrays come from rerun's own component batches, so their
    encoding (float32 positions, packed RGBA colours...) is rerun's.
    """

    def __init__(self, index: rr.TimeColumn | None = None, *, discard: bool = False) -> None:
        """Static columns (one row per entity), or columns with one row per value of ``index``;
        ``discard``: columns that are not wanted (a live view's continuation has its statics already),
        so whoever adds to them may skip building what they would add (:attr:`discard`)."""
        self.discard = discard
        self._index = index
        self._names: set[str] = set()
        self._fields: list[pa.Field] = []
        self._arrays: list[pa.Array] = []
        self._offsets: pa.Array | None = None
        if index is not None:
            times = index.as_arrow_array()
            self._fields.append(pa.field(index.timeline_name(), times.type))
            self._arrays.append(times)
            self._offsets = pa.array(np.arange(len(times) + 1, dtype=np.int32))

    def add(self, entity: str, descriptor: rr.ComponentDescriptor, values: pa.Array) -> None:
        """Add a component of ``entity``: one instance per index row, or (static) ``values`` as one row."""
        if self.discard:
            return
        offsets = self._offsets
        if offsets is None:
            offsets = _ONE_ROW if len(values) == 1 else pa.array([0, len(values)], pa.int32())
        column = pa.ListArray.from_arrays(offsets, values)
        metadata = {
            "rerun:kind": "data",
            "rerun:entity_path": entity,
            "rerun:component": descriptor.component,
        }
        if descriptor.archetype is not None:
            metadata["rerun:archetype"] = descriptor.archetype
        if descriptor.component_type is not None:
            metadata["rerun:component_type"] = descriptor.component_type
        name = f"{entity}:{descriptor.component}"
        if name in self._names:
            raise ValueError(f"component {descriptor.component} of {entity} added twice")
        self._names.add(name)
        self._fields.append(pa.field(name, column.type, metadata=metadata))
        self._arrays.append(column)

    def add_archetypes(self, entity: str, *archetypes: rr.AsComponents) -> None:
        """Add every component of ``archetypes`` (as ``rec.log(entity, *archetypes)`` would log them)."""
        if self.discard:
            return
        for archetype in archetypes:
            for batch in archetype.as_component_batches():
                self.add(entity, batch.component_descriptor(), batch.as_arrow_array())

    def send(self, rec: rr.RecordingStream) -> None:
        """Send the columns as one record batch (nothing if there are no components or no rows)."""
        if not self._names:
            return
        batch = pa.RecordBatch.from_arrays(self._arrays, schema=pa.schema(self._fields))
        if batch.num_rows == 0:
            return
        rec.send_record_batch(batch, index=None if self._index is None else self._index.timeline_name())


class _Timeline:
    """The temporal columns of a run over ``sim_time``: one :class:`_Columns` per set of samples used.

    Series use every sample; body poses and end-effector points leave out non-finite rows, which
    (but for a diverged run) are none, so that everything usually shares one batch.
    """

    def __init__(self, t: np.ndarray) -> None:
        self._t = t
        self._batches: list[tuple[np.ndarray | None, _Columns]] = []

    def rows(self, mask: np.ndarray | None = None) -> _Columns:
        """The columns indexed by the samples where ``mask`` holds (every sample if None)."""
        if mask is not None and mask.all():
            mask = None
        for kept, columns in self._batches:
            if kept is mask or (kept is not None and mask is not None and np.array_equal(kept, mask)):
                return columns
        columns = _Columns(rr.TimeColumn(TIMELINE, duration=self._t if mask is None else self._t[mask]))
        self._batches.append((mask, columns))
        return columns

    def send(self, rec: rr.RecordingStream) -> None:
        """Send every batch."""
        for _, columns in self._batches:
            columns.send(rec)


@dataclass(frozen=True)
class SeriesStyle:
    """How a time series is drawn: its legend name, colour (rerun's default if None) and line width."""

    name: str
    color: tuple[int, int, int] | None
    width: float


def log_series_styles(rec: rr.RecordingStream, styles: Mapping[str, SeriesStyle]) -> None:
    """Log static ``SeriesLines`` styles (entity path -> style) in one call; they replace earlier ones."""
    static = _Columns()
    _add_series_styles(static, styles)
    static.send(rec)


def _add_series_styles(static: _Columns, styles: Mapping[str, SeriesStyle]) -> None:
    """Add the ``SeriesLines`` of many entities, converted by rerun in one batch per component."""
    if not styles or static.discard:
        return
    entities = list(styles)
    names = rr.components.NameBatch([s.name for s in styles.values()]).as_arrow_array()
    widths = rr.components.StrokeWidthBatch([s.width for s in styles.values()]).as_arrow_array()
    for k, entity in enumerate(entities):
        static.add(entity, rr.SeriesLines.descriptor_names(), names.slice(k, 1))
        static.add(entity, rr.SeriesLines.descriptor_widths(), widths.slice(k, 1))
    colored = {e: s.color for e, s in styles.items() if s.color is not None}
    if colored:
        colors = rr.components.ColorBatch(list(colored.values())).as_arrow_array()
        for k, entity in enumerate(colored):
            static.add(entity, rr.SeriesLines.descriptor_colors(), colors.slice(k, 1))


def scalar_array(values: np.ndarray) -> pa.Array:
    """A column of ``Scalars`` as rerun encodes it (``ScalarBatch``: float64, NaN kept, no nulls), made
    from the float64 array without the copy rerun's encoder makes of it (a 16384-tick block of the UR5
    takes ~31 ms instead of ~32–38 ms). tests/test_recording.py holds it equal to rerun's encoding."""
    return pa.array(np.ascontiguousarray(values, dtype=np.float64))


def _as_series(key: str, value: npt.ArrayLike, n: int) -> np.ndarray:
    """Column ``key`` as a float (N,) array with infinities replaced by NaN."""
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (n,):
        raise ValueError(f"column {key!r} must have shape ({n},), got {arr.shape}")
    infinite = np.isinf(arr)
    return np.where(infinite, np.nan, arr) if infinite.any() else arr  # (the column itself: read only)


@dataclass(frozen=True)
class _Joint:
    """One displayed joint: its name, entity-path part, colour and units."""

    name: str
    entity: str
    color: tuple[int, int, int]
    linear: bool  # slide joint: m, N instead of rad, N·m

    def unit(self, signal: str) -> str:
        """Display unit of ``signal`` for this joint."""
        base = signal.removesuffix("_des")
        if base in ("q", "err"):
            return "m" if self.linear else "rad"
        if base == "dq":
            return "m/s" if self.linear else "rad/s"
        return {"torque": "N" if self.linear else "N·m", "voltage": "V", "current": "A"}.get(base, "")


def joint_entity(index: int, name: str, count: int) -> str:
    """The entity name of joint number ``index`` (from 0) of ``count``: ``<index + 1>_<name>``, the number
    zero-padded to the width of ``count`` (``01_…`` of 12 joints), so that the viewer, which lists a
    plot's series by entity path, lists them in the robot's order."""
    return f"{index + 1:0{len(str(count))}d}_{sanitize_entity_part(name)}"


@dataclass(frozen=True)
class _JointLayout:
    """The joints of a recording, in display order, keyed by name."""

    joints: tuple[_Joint, ...]

    @classmethod
    def build(cls, model: mujoco.MjModel, joint_names: Sequence[str]) -> _JointLayout:
        """Give each joint a unique entity name, a palette colour and its kind."""
        joints: list[_Joint] = []
        units = joint_units(model, joint_names)
        for k, name in enumerate(joint_names):
            entity = joint_entity(k, name, len(joint_names))
            joints.append(_Joint(name, entity, PALETTE[k % len(PALETTE)], units[k] == "m"))
        return cls(tuple(joints))

    def by_name(self) -> dict[str, _Joint]:
        """Joints keyed by their (unsanitized) name."""
        return {j.name: j for j in self.joints}


def _series_entity(key: str, joints: Mapping[str, _Joint], root: str = "") -> tuple[str, _Joint | None, str]:
    """Entity path of column ``key``, with its joint and signal when it is a per-joint one."""
    prefix, sep, rest = key.partition("/")
    if sep and prefix in JOINT_SIGNALS and rest in joints:
        joint = joints[rest]
        return f"{root}/joints/{joint.entity}/{prefix}", joint, prefix
    parts = [sanitize_entity_part(p) for p in key.split("/") if p]
    return f"{root}/signals/" + "/".join(parts or ["unnamed"]), None, ""


def _add_series(
    static: _Columns,
    temporal: _Columns,
    series: Mapping[str, np.ndarray],
    layout: _JointLayout,
    root: str = "",
) -> dict[str, str]:
    """Add every column as Scalars (and its static SeriesLines style); return entity path -> column key."""
    joints = layout.by_name()
    entities: dict[str, str] = {}
    styles: dict[str, SeriesStyle] = {}
    scalars = rr.Scalars.descriptor_scalars()
    for key, values in series.items():
        entity, joint, signal = _series_entity(key, joints, root)
        if entity in entities:
            raise ValueError(f"columns {entities[entity]!r} and {key!r} map to the same entity {entity}")
        entities[entity] = key
        temporal.add(entity, scalars, scalar_array(values))
        if key.startswith("ee_des/"):  # the end effector: as q and q_des, colour vs white
            styles[entity] = SeriesStyle(key, _DESIRED_COLOR, 1.0)
        elif key.startswith("ee/") and key[3:] in ("x", "y", "z"):
            styles[entity] = SeriesStyle(key, TASK_AXES["xyz".index(key[3:])], 2.0)
        elif joint is None:
            styles[entity] = SeriesStyle(key, None, 1.5)
        elif signal.endswith("_des"):
            styles[entity] = SeriesStyle(signal, _DESIRED_COLOR, 1.0)
        elif signal == "err":
            styles[entity] = SeriesStyle(joint.name, joint.color, 1.5)
        else:
            styles[entity] = SeriesStyle(signal, joint.color, 2.0)
    _add_series_styles(static, styles)
    return entities


#: The end effector's task-space error as shown: (column, entity under /task, quantity, legend name).
_TASK_SERIES: Final = (
    ("ee_error/x", "position_error/x", "position", "e_x"),
    ("ee_error/y", "position_error/y", "position", "e_y"),
    ("ee_error/z", "position_error/z", "position", "e_z"),
    ("ee_error/position", "position_error/norm", "position", "|X_d − x|"),
    ("ee_error/orientation", "orientation_error/angle", "orientation", "angle"),
)
_TASK_COLORS: Final = (*TASK_AXES, ERROR, ERROR)
#: A display scale per task quantity: ``{"position": (factor, "µm"), "orientation": (factor, "mrad")}``.
TaskScales = Mapping[str, tuple[float, str]]


def task_scales(columns: Mapping[str, np.ndarray]) -> dict[str, tuple[float, str]]:
    """The display scale of the end effector's position error [m] and orientation error [rad] from their
    size (:func:`~trackctl.output.scale.si_scale`: µm for a micrometre error, mm for millimetres)."""
    position = [np.asarray(columns[k]) for k, _, q, _ in _TASK_SERIES if q == "position" and k in columns]
    angle = columns.get("ee_error/orientation")
    return {
        "position": si_scale(np.concatenate(position) if position else [], "m"),
        "orientation": si_scale(angle if angle is not None else [], "rad"),
    }


def _add_task_series(
    static: _Columns, temporal: _Columns, series: Mapping[str, np.ndarray], root: str, scales: TaskScales
) -> dict[str, str]:
    """The end effector's error in display units (``scales``): ``/task/position_error/{x,y,z,norm}`` and
    ``/task/orientation_error/angle``, from the columns ``ee_error/*`` [m, rad]."""
    entities: dict[str, str] = {}
    styles: dict[str, SeriesStyle] = {}
    scalars = rr.Scalars.descriptor_scalars()
    for (key, part, quantity, name), color in zip(_TASK_SERIES, _TASK_COLORS, strict=True):
        if key not in series or not np.any(np.isfinite(series[key])):
            continue
        entity = f"{root}/task/{part}"
        factor = scales[quantity][0]
        temporal.add(entity, scalars, scalar_array(series[key] * factor))
        styles[entity] = SeriesStyle(name, color, 2.2 if part.endswith(("norm", "angle")) else 1.3)
        entities[entity] = f"task/{part}"
    _add_series_styles(static, styles)
    return entities


def _add_world(
    static: _Columns,
    timeline: _Timeline,
    model: mujoco.MjModel,
    qpos: np.ndarray,
    series: Mapping[str, np.ndarray],
    root: str = "",
    poses: tuple[np.ndarray, np.ndarray] | None = None,
    drawn: frozenset[int] | None = None,
) -> tuple[rrb.EyeControls3D, set[int]]:
    """Add the arm's geometry (unless ``drawn``, the bodies that have it, says it was added before),
    body poses and end-effector path; return a camera that frames them and the bodies drawn."""
    static.add_archetypes(f"{root}/world", rr.ViewCoordinates.RIGHT_HAND_Z_UP)
    bodies = body_entity_names(model)
    drawn_now = set(drawn) if drawn is not None else _add_geoms(static, model, bodies, root)

    ok = np.all(np.isfinite(qpos), axis=1)
    site_xpos: np.ndarray | None = None
    if poses is None:
        xpos, xquat, site_xpos = _forward_kinematics(model, qpos[ok])
    else:
        xpos, xquat = poses if ok.all() else (poses[0][ok], poses[1][ok])
    # Only bodies with a drawn geom get a pose: a bare transform draws nothing in the 3D view.
    moving = timeline.rows(ok)
    translation, quaternion = rr.Transform3D.descriptor_translation(), rr.Transform3D.descriptor_quaternion()
    for body_id in sorted(drawn_now - {0}):  # the world body never moves
        entity = f"{root}/world/bodies/{bodies[body_id]}"
        moving.add(entity, translation, rr.components.Translation3DBatch(xpos[:, body_id]).as_arrow_array())
        xyzw = xquat[:, body_id][:, [1, 2, 3, 0]]
        moving.add(entity, quaternion, rr.components.RotationQuatBatch(xyzw).as_arrow_array())

    ee = _xyz(series, "ee")
    if ee is None:  # fall back on the model's ``ee`` site
        site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "ee")
        if site >= 0:
            if site_xpos is None:
                site_xpos = _forward_kinematics(model, qpos[ok])[2]
            ee = np.full((qpos.shape[0], 3), np.nan)
            ee[ok] = site_xpos[:, site]
    ee_des = _xyz(series, "ee_des")
    strips: list[np.ndarray] = []
    positions = rr.Points3D.descriptor_positions()
    for name, points, color in (("ee", ee, _EE_COLOR), ("ee_des", ee_des, _EE_DES_COLOR)):
        entity = f"{root}/world/{name}"
        if points is None:
            continue
        finite = np.all(np.isfinite(points), axis=1)
        if not static.discard:
            static.add_archetypes(
                entity, rr.Points3D.from_fields(radii=rr.Radius.ui_points(6.0), colors=color)
            )
        timeline.rows(finite).add(
            entity, positions, rr.components.Position3DBatch(points[finite]).as_arrow_array()
        )
        strips.append(points[finite])
    if static.discard:  # a continuation: no path, and the camera of the start
        return _eye(model, []), drawn_now
    path = ee_path(ee, ee_des)
    if path is not None:
        static.add_archetypes(f"{root}/world/ee_path", path)
    return _eye(model, [xpos[:, 1:], *strips]), drawn_now


def ee_path(ee: np.ndarray | None, ee_des: np.ndarray | None) -> rr.LineStrips3D | None:
    """The end effector's whole path ``ee`` and the desired one ``ee_des`` ((N, 3) [m]) as the static
    ``/world/ee_path`` draws them: yellow and cyan; None without either."""
    strips, colors = [], []
    for points, color in ((ee, _EE_COLOR), (ee_des, _EE_DES_COLOR)):
        if points is not None:
            strips.append(points[np.all(np.isfinite(points), axis=1)])
            colors.append(color)
    return rr.LineStrips3D(strips, colors=colors, radii=rr.Radius.ui_points(1.5)) if strips else None


def _eye(model: mujoco.MjModel, points: Sequence[np.ndarray]) -> rrb.EyeControls3D:
    """A camera above the front-right of the arm that sees ``points`` (bodies, ee path) whole."""
    clouds = [p for p in points if p.size]
    extent = float(model.stat.extent)
    if clouds:
        # Per coordinate: numpy reduces a (..., 3) array over its leading axes slowly (3-long inner loops).
        lo = np.nanmin([[np.nanmin(c[..., k]) for k in range(3)] for c in clouds], axis=0)
        hi = np.nanmax([[np.nanmax(c[..., k]) for k in range(3)] for c in clouds], axis=0)
        flat = np.isin(model.geom_type, [mujoco.mjtGeom.mjGEOM_PLANE, mujoco.mjtGeom.mjGEOM_HFIELD])
        margin = float(np.max(model.geom_rbound[~flat], initial=0.0))
        center, radius = (lo + hi) / 2.0, float(np.linalg.norm(hi - lo)) / 2.0 + margin
    else:
        center, radius = np.asarray(model.stat.center, dtype=np.float64), extent
    radius = max(radius, extent, 0.15)
    direction = np.array([1.3, -1.6, 0.9])
    direction /= np.linalg.norm(direction)
    return rrb.EyeControls3D(
        position=center + 1.8 * radius * direction, look_target=center, eye_up=[0.0, 0.0, 1.0]
    )


def _xyz(series: Mapping[str, np.ndarray], prefix: str) -> np.ndarray | None:
    """Stack columns ``<prefix>/x``, ``/y``, ``/z`` into (N, 3), or None if one is missing."""
    keys = [f"{prefix}/{axis}" for axis in "xyz"]
    if not all(k in series for k in keys):
        return None
    return np.stack([series[k] for k in keys], axis=1)


def _forward_kinematics(model: mujoco.MjModel, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Body positions (M, nbody, 3), quaternions (M, nbody, 4; w x y z) and site positions per row."""
    data = mujoco.MjData(model)
    m = qpos.shape[0]
    xpos = np.empty((m, model.nbody, 3))
    xquat = np.empty((m, model.nbody, 4))
    site_xpos = np.empty((m, model.nsite, 3))
    for row in range(m):
        data.qpos[:] = qpos[row]
        mujoco.mj_kinematics(model, data)
        xpos[row] = data.xpos
        xquat[row] = data.xquat
        site_xpos[row] = data.site_xpos
    return xpos, xquat, site_xpos


def _add_geoms(static: _Columns, model: mujoco.MjModel, bodies: Sequence[str], root: str = "") -> set[int]:
    """Add every drawable geom (static) under its body, with its local pose and colour.

    Returns:
        The ids of the bodies with a drawn geom.
    """
    drawn: set[int] = set()
    groups = np.asarray(model.geom_group)
    visible = groups < _VISIBLE_GEOM_GROUPS
    if not visible.any():  # a model with only "hidden" groups: show them all rather than nothing
        visible[:] = True
    for geom_id in range(model.ngeom):
        if not visible[geom_id]:
            continue
        rgba = _geom_rgba(model, geom_id)
        if rgba[3] == 0:
            continue
        shape = _geom_shape(model, geom_id, rgba)
        if shape is None:
            continue
        body_id = int(model.geom_bodyid[geom_id])
        drawn.add(body_id)
        w, x, y, z = model.geom_quat[geom_id]
        static.add_archetypes(
            f"{root}/world/bodies/{bodies[body_id]}/geom_{geom_id}",
            rr.Transform3D(translation=model.geom_pos[geom_id], quaternion=rr.Quaternion(xyzw=[x, y, z, w])),
            shape,
        )
    return drawn


def _geom_rgba(model: mujoco.MjModel, geom_id: int) -> np.ndarray:
    """The geom's colour as uint8 RGBA: its material's when its own rgba is MuJoCo's default."""
    rgba = np.asarray(model.geom_rgba[geom_id], dtype=np.float64)
    mat = model.geom_matid[geom_id]
    if mat >= 0 and np.allclose(rgba, (0.5, 0.5, 0.5, 1.0)):
        rgba = np.asarray(model.mat_rgba[mat], dtype=np.float64)
    return np.clip(np.round(rgba * 255.0), 0, 255).astype(np.uint8)


def _geom_shape(model: mujoco.MjModel, geom_id: int, rgba: np.ndarray) -> rr.AsComponents | None:
    """The rerun archetype drawing geom ``geom_id`` in its own frame, or None if not drawn."""
    kind = model.geom_type[geom_id]
    size = model.geom_size[geom_id]
    solid = rr.components.FillMode.Solid
    geom = mujoco.mjtGeom
    if kind == geom.mjGEOM_BOX:
        return rr.Boxes3D(half_sizes=[size], colors=[rgba], fill_mode=solid)
    if kind == geom.mjGEOM_SPHERE:
        return rr.Ellipsoids3D(half_sizes=[[size[0]] * 3], colors=[rgba], fill_mode=solid)
    if kind == geom.mjGEOM_ELLIPSOID:
        return rr.Ellipsoids3D(half_sizes=[size], colors=[rgba], fill_mode=solid)
    if kind == geom.mjGEOM_CAPSULE:  # rerun's runs from the origin along +z; MuJoCo's is centred
        return rr.Capsules3D(
            lengths=[2.0 * size[1]],
            radii=[size[0]],
            translations=[[0.0, 0.0, -size[1]]],
            colors=[rgba],
            fill_mode=solid,
        )
    if kind == geom.mjGEOM_CYLINDER:
        return rr.Cylinders3D(lengths=[2.0 * size[1]], radii=[size[0]], colors=[rgba], fill_mode=solid)
    if kind == geom.mjGEOM_MESH and model.geom_dataid[geom_id] >= 0:
        return _mesh(model, int(model.geom_dataid[geom_id]), rgba)
    return None  # plane, height field, SDF


def _mesh(model: mujoco.MjModel, mesh_id: int, rgba: np.ndarray) -> rr.Mesh3D:
    """Mesh ``mesh_id`` (already in its geom's frame) with MuJoCo's per-corner normals."""
    v0, nv = model.mesh_vertadr[mesh_id], model.mesh_vertnum[mesh_id]
    f0, nf = model.mesh_faceadr[mesh_id], model.mesh_facenum[mesh_id]
    verts = np.asarray(model.mesh_vert[v0 : v0 + nv], dtype=np.float32)
    faces = np.asarray(model.mesh_face[f0 : f0 + nf], dtype=np.int64)
    n0, nn = model.mesh_normaladr[mesh_id], model.mesh_normalnum[mesh_id]
    if nn > 0:
        # Unshare the vertices so that each triangle corner gets MuJoCo's normal (sharp edges stay sharp).
        normals = np.asarray(model.mesh_normal[n0 : n0 + nn], dtype=np.float32)
        corner_normals = normals[np.asarray(model.mesh_facenormal[f0 : f0 + nf], dtype=np.int64)]
        return rr.Mesh3D(
            vertex_positions=verts[faces].reshape(-1, 3),
            vertex_normals=corner_normals.reshape(-1, 3),
            triangle_indices=np.arange(3 * nf, dtype=np.uint32).reshape(-1, 3),
            albedo_factor=rgba,
        )
    return rr.Mesh3D(
        vertex_positions=verts,
        vertex_normals=_vertex_normals(verts, faces),
        triangle_indices=faces.astype(np.uint32),
        albedo_factor=rgba,
    )


def _vertex_normals(verts: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted vertex normals of a triangle mesh."""
    tri = verts[faces]
    face_n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    normals = np.zeros_like(verts)
    for corner in range(3):
        np.add.at(normals, faces[:, corner], face_n)
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    unit: np.ndarray = np.divide(normals, length, out=np.zeros_like(normals), where=length > 0)
    return unit


def _log_events(rec: rr.RecordingStream, events: Sequence[tuple[float, str]], root: str = "") -> None:
    """Log the events as one text-log column."""
    rec.send_columns(
        f"{root}/events",
        indexes=[rr.TimeColumn(TIMELINE, duration=[float(time) for time, _ in events])],
        columns=rr.TextLog.columns(text=[text for _, text in events], level=["INFO"] * len(events)),
    )


def _grid_columns(count: int) -> int:
    """Columns of a grid of ``count`` per-joint plots: one row up to 3, else two rows."""
    return count if count <= 3 else math.ceil(count / 2)


def run_blueprint(logged: LoggedRun, space: str = "joint", voltage_drives: bool = True) -> rrb.Blueprint:
    """The viewer layout of one logged run (:func:`write_recording`'s, a live view's)."""
    return _blueprint(
        logged.layout, set(logged.series), eye=logged.eye, has_events=logged.has_events, space=space,
        task_units=logged.task_units, voltage_drives=voltage_drives,
    )  # fmt: skip


def _blueprint(
    layout: _JointLayout,
    present: set[str],
    *,
    eye: rrb.EyeControls3D,
    has_events: bool,
    space: str = "joint",
    task_units: Mapping[str, str] | None = None,
    voltage_drives: bool = True,
) -> rrb.Blueprint:
    """The viewer layout: the arm in 3D on the left, tabs of tracking and drive plots on the right.

    ``present`` holds the logged time-series entity paths. A task-space run (``space``) opens on the
    end-effector error (in ``task_units``); its joint plots, as a joint-space run shows them, are the
    next tab. Without voltage drives (``voltage_drives``) the voltage and current tabs are left out.
    """
    ee_signals = ("/signals/ee/", "/signals/ee_des/")
    has_signals = any(e.startswith("/signals/") and not e.startswith(ee_signals) for e in present)
    legend = rrb.PlotLegend(corner=rrb.components.Corner2D.RightTop)
    hidden = rrb.PlotLegend(visible=False)

    def path(joint: _Joint, signal: str) -> str:
        return f"/joints/{joint.entity}/{signal}"

    def per_joint(title: str, signals: Sequence[str]) -> rrb.Container | None:
        """A grid with one plot per joint of ``signals`` (e.g. q with q_des; the tab's title says which
        colour is which, so the legends stay off the curves)."""
        views: list[rrb.Container | rrb.View] = []
        for joint in layout.joints:
            contents = [path(joint, s) for s in signals if path(joint, s) in present]
            if contents:
                views.append(
                    rrb.TimeSeriesView(
                        name=f"{joint.name} [{joint.unit(signals[0])}]", contents=contents, plot_legend=hidden
                    )
                )
        if not views:
            return None
        return rrb.Grid(*views, grid_columns=_grid_columns(len(views)), name=title)

    def all_joints(title: str, signal: str) -> rrb.View | None:
        """One plot with ``signal`` of every joint."""
        contents = [path(j, signal) for j in layout.joints if path(j, signal) in present]
        if not contents:
            return None
        unit = combined_unit([j.unit(signal) for j in layout.joints])
        return rrb.TimeSeriesView(name=f"{title} [{unit}]", contents=contents, plot_legend=legend)

    tracking: list[rrb.Container | rrb.View | None] = [
        per_joint("Position: q (colour) vs q_des (white)", ("q", "q_des")),
        per_joint("Velocity: dq (colour) vs dq_des (white)", ("dq", "dq_des")),
    ]
    drive: list[rrb.Container | rrb.View | None] = [
        all_joints("Tracking error", "err"),
        per_joint("Voltage", ("voltage",)) if voltage_drives else None,
        per_joint("Current", ("current",)) if voltage_drives else None,
        per_joint("Torque", ("torque",)),
        rrb.TimeSeriesView(
            name="Other signals", origin="/signals", contents=["+ /signals/**", "- /signals/ee/**",
                                                               "- /signals/ee_des/**"], plot_legend=legend,
        ) if has_signals else None,
    ]  # fmt: skip
    groups = (("Tracking", _present(tracking)), ("Error and drive", _present(drive)))
    joint_groups = [rrb.Tabs(*tabs, name=name) for name, tabs in groups if tabs]
    ee_axes = _ee_axes(present)
    if space == "task" and "/task/position_error/norm" in present:
        units = dict(task_units or {"position": "mm", "orientation": "mrad"})
        position = _series_view(
            f"End-effector position error X_d − x [{units['position']}]",
            [f"/task/position_error/{a}" for a in ("x", "y", "z", "norm")],
            present,
            legend,
        )
        rotation = _series_view(
            f"End-effector orientation error [{units['orientation']}]",
            ["/task/orientation_error/angle"],
            present,
            None,
        )
        task = rrb.Vertical(*_present([position, rotation]), name="Task space")
        joints = rrb.Vertical(*joint_groups, row_shares=[3, 2][: len(joint_groups)], name="Joints")
        tabs: list[rrb.Container | rrb.View] = [task, joints, *([ee_axes] if ee_axes is not None else [])]
        plots = [rrb.Tabs(*tabs, name="Task space")]
    else:
        if ee_axes is not None and joint_groups:  # the end effector, beside the joints' tracking
            drive_tabs: list[rrb.Container | rrb.View] = [*_present(drive), ee_axes]
            joint_groups[-1] = rrb.Tabs(*drive_tabs, name="Error and drive")
        plots = joint_groups
    world = rrb.Spatial3DView(
        name="Arm (3D): end effector yellow, desired cyan", origin="/world", eye_controls=eye
    )
    left: rrb.Container | rrb.View = world
    if has_events:
        left = rrb.Vertical(world, rrb.TextLogView(name="Events", origin="/events"), row_shares=[5, 1])
    root: rrb.Container = (
        rrb.Horizontal(left, rrb.Vertical(*plots, row_shares=[3, 2][: len(plots)]), column_shares=[2, 3])
        if plots
        else rrb.Horizontal(left)
    )
    return rrb.Blueprint(
        root,
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(timeline=TIMELINE, state="collapsed"),
    )


def _series_view(
    name: str, contents: Sequence[str], present: set[str], legend: rrb.PlotLegend | None
) -> rrb.View | None:
    """One plot of the ``contents`` that were logged (None if none was); no legend for a single series."""
    shown = [c for c in contents if c in present]
    if not shown:
        return None
    return rrb.TimeSeriesView(name=name, contents=shown, plot_legend=legend or rrb.PlotLegend(visible=False))


def _ee_axes(present: set[str]) -> rrb.Container | None:
    """x, y, z of the end effector (colour) against the desired ones (white), one plot per axis."""
    views: list[rrb.Container | rrb.View] = []
    for axis in "xyz":
        contents = [c for c in (f"/signals/ee/{axis}", f"/signals/ee_des/{axis}") if c in present]
        if contents:
            views.append(
                rrb.TimeSeriesView(
                    name=f"ee {axis} [m]", contents=contents, plot_legend=rrb.PlotLegend(visible=False)
                )
            )
    return (
        rrb.Grid(*views, grid_columns=3, name="End-effector position (colour) vs desired (white)")
        if views
        else None
    )


def _present(items: Sequence[rrb.Container | rrb.View | None]) -> list[rrb.Container | rrb.View]:
    """The blueprint parts that are not None."""
    return [item for item in items if item is not None]
