"""Scenario files: typed, validated once at load.

A scenario is YAML (parsed with ``yaml.safe_load``: no object tags) with the
sections ``name``, ``robot``, ``drives``, ``sim``, ``trajectory``, ``controller``,
``output``. Unknown keys are rejected with the list of valid keys; every error
names the field path (``drives.default.resistance: must be > 0, got -1``).
``--set key.path=value`` overrides are applied to the raw mapping before validation.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import os
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import mujoco
import yaml

from trackctl import models, yamlfile
from trackctl.chapter.lyapunov import AnalysisConfig, parse_analysis
from trackctl.config import (
    check_keys,
    join,
    name_from_file,
    param,
    parse_dataclass,
    require_mapping,
    to_bool,
    to_float,
    to_name,
    to_plain,
    to_str,
)
from trackctl.errors import ConfigError, ModelError, TrackctlWarning, in_file
from trackctl.scenario.expect import Expectations, parse_expect
from trackctl.scenario.trajectory import Trajectory, parse_trajectory, to_mapping
from trackctl.sim.disturbance import parse_disturbances
from trackctl.sim.drive import (
    DRIVE_KEYS,
    NO_LOAD_SPEED_TOLERANCE,
    DriveConfig,
    MotorDatasheet,
    datasheet_drive,
    no_load_speed_mismatch,
    validate_drive,
)
from trackctl.sim.hooks import Hook
from trackctl.sim.robot import ModelDef, driven_joints

SECTIONS = (
    "name", "robot", "drives", "sim", "trajectory", "controller", "disturbances", "output", "expect",
    "analysis",
)  # fmt: skip


@dataclass(frozen=True)
class TrackedPoint:
    """``robot.ee``: the point whose task-space error is measured and a Cartesian controller tracks: an
    existing site, or a body with an offset in its frame [m]. trackctl puts a site ``ee`` there."""

    site: str | None = None
    body: str | None = None
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def to_mapping(self) -> dict[str, Any]:
        if self.site is not None:
            return {"site": self.site}
        return {"body": self.body, "offset": list(self.offset)}


@dataclass(frozen=True)
class RobotConfig:
    """``robot:``: a built-in model name, or a path to an MJCF (.xml) or URDF (.urdf) file (relative to
    the scenario file, or a ``package://`` URI)."""

    model: str
    params: Mapping[str, float] = field(default_factory=dict)  # model parameters (robot.<key>)
    contacts: bool = False  # link-to-link contacts; off for free-space tracking
    payload_mass: float = 0.0  # a point mass [kg] the plant carries at its `ee` site
    package_dirs: tuple[str, ...] = ()  # where package:// URIs are looked up first (URDF)
    remove_joints: tuple[str, ...] = ()  # joints of the file made rigid (e.g. a gripper's)
    ee: TrackedPoint | None = None  # the tracked point; None: the file's own site "ee", if any
    missing_drives: Literal["warn", "error"] = "warn"  # joints without a drive entry under drives:


@dataclass(frozen=True)
class SimConfig:
    """``sim:``."""

    timestep: float = 0.0005  # physics step [s]
    control_period: float = 0.001  # controller period [s], whole multiple of timestep (zero-order hold)
    duration: float = 2.0  # [s]
    integrator: Literal["euler", "implicit", "implicitfast"] = "implicitfast"
    seed: int = 0
    joint_range: Literal["warn", "error", "ignore"] = "warn"  # a reference outside a joint's range

    @property
    def substeps(self) -> int:
        """Physics steps per control period."""
        return round(self.control_period / self.timestep)


@dataclass(frozen=True)
class ControllerConfig:
    """``controller:``: ``type`` plus the controller's own parameters."""

    type: str
    params: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class OutputConfig:
    """``output:``."""

    rerun: bool = True  # write recording.rrd
    timeseries: bool = True  # write timeseries.parquet
    record_every: int = param(1, doc="recording.rrd logs every k-th control tick (the table: all)", ge=1)


@dataclass(frozen=True)
class Scenario:
    """A validated scenario."""

    name: str
    robot: RobotConfig
    joint_names: tuple[str, ...]
    drives: tuple[DriveConfig, ...]  # one per joint, defaults merged
    sim: SimConfig
    trajectory: Trajectory
    controller: ControllerConfig
    output: OutputConfig
    disturbances: tuple[Hook, ...] = ()
    raw_disturbances: tuple[Mapping[str, Any], ...] = ()
    source: str = "<dict>"
    expect: Expectations = field(
        default_factory=Expectations
    )  # bounds on the metrics (trackctl.scenario.expect)
    analysis: AnalysisConfig = field(default_factory=AnalysisConfig)  # monitors (trackctl.chapter.lyapunov)

    @property
    def base_dir(self) -> Path | None:
        """The scenario file's folder (files it names are relative to it), None for a mapping."""
        return None if self.source == "<dict>" else Path(self.source).parent

    @property
    def file(self) -> str | None:
        """The scenario file (named in its errors: :func:`trackctl.errors.in_file`), None for a mapping."""
        return None if self.source == "<dict>" else self.source

    def to_mapping(self) -> dict[str, Any]:
        """The scenario with every default filled in (``scenario.resolved.yaml``)."""
        robot: dict[str, Any] = {"model": self.robot.model, **dict(self.robot.params)}
        robot["contacts"] = self.robot.contacts
        robot["payload_mass"] = self.robot.payload_mass
        if self.robot.package_dirs:
            robot["package_dirs"] = list(self.robot.package_dirs)
        if self.robot.remove_joints:
            robot["remove_joints"] = list(self.robot.remove_joints)
        if self.robot.ee is not None:
            robot["ee"] = self.robot.ee.to_mapping()
        if self.robot.missing_drives != "warn":
            robot["missing_drives"] = self.robot.missing_drives
        return {
            "name": self.name,
            "robot": robot,
            "drives": {j: to_plain(d) for j, d in zip(self.joint_names, self.drives, strict=True)},
            "sim": to_plain(self.sim),
            "trajectory": to_mapping(self.trajectory),
            "controller": {"type": self.controller.type, **to_plain(self.controller.params)},
            "disturbances": [dict(d) for d in self.raw_disturbances],
            "output": to_plain(self.output),
            **({"expect": self.expect.to_mapping()} if self.expect else {}),
            **({"analysis": self.analysis.to_mapping()} if self.analysis.enabled else {}),
        }


# ---------------------------------------------------------------- loading


def read_yaml(path: str | Path, what: str = "scenario") -> dict[str, Any]:
    """Parse a YAML file safely and bounded (:mod:`trackctl.yamlfile`) into a mapping; ConfigError on a
    missing, oversized or non-UTF-8 file, bad YAML, an alias bomb or a duplicate key."""
    p = Path(path)
    raw = yamlfile.read_file(p, what)
    if not isinstance(raw, dict):
        raise ConfigError("", f"{p}: expected a mapping at the top level, got {type(raw).__name__}")
    return raw


def parse_override(text: str) -> tuple[str, Any]:
    """``key.path=value`` -> (path, YAML-parsed value)."""
    key, sep, value = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise ConfigError("--set", f"expected key.path=value, got {text!r}")
    try:
        parsed = yamlfile.load_text(value, f"--set {key}") if value.strip() else None
    except ConfigError as exc:
        raise ConfigError(key, f"invalid value {yamlfile.shown(value)} in --set ({exc.message})") from None
    return key, parsed


def apply_overrides(raw: Mapping[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    """A deep copy of ``raw`` with dotted-path ``overrides`` set (intermediate mappings created).

    Keys that do not exist in the schema are reported by validation afterwards.
    """
    out = copy.deepcopy(dict(raw))
    for dotted, value in overrides.items():
        parts = dotted.split(".")
        node: Any = out
        for i, part in enumerate(parts[:-1]):
            if part not in node or node[part] is None:
                node[part] = {}
            node = node[part]
            if not isinstance(node, dict):
                raise ConfigError(".".join(parts[: i + 1]), f"is not a mapping; cannot set {dotted}")
        node[parts[-1]] = value
    return out


def builtin_scenarios_dir() -> Path:
    """Folder of the scenarios shipped with trackctl."""
    import trackctl.scenarios

    return Path(trackctl.scenarios.__file__).parent


def resolve_scenario_path(name: str | Path) -> Path:
    """A scenario path as given, or the name of a shipped scenario (``ur5_quintic_pd``)."""
    p = Path(name)
    if p.is_file():
        return p
    shipped = builtin_scenarios_dir() / (p.name if p.suffix == ".yaml" else f"{p.name}.yaml")
    return shipped if shipped.is_file() else p


def _no_scenario(name: str) -> str:
    """The message for a scenario that is neither a file nor a shipped scenario's name."""
    import difflib

    shipped = sorted(p.stem for p in builtin_scenarios_dir().glob("*.yaml"))
    close = difflib.get_close_matches(Path(name).stem, shipped, n=3, cutoff=0.6)
    hint = f"; did you mean {', '.join(close)}?" if close else ""
    return (
        f"scenario file not found: {name} (a path to a YAML file, or the name of one of the "
        f"{len(shipped)} shipped scenarios: trackctl list){hint}"
    )


def load_scenario(
    source: str | Path | Mapping[str, Any], overrides: Mapping[str, Any] | None = None
) -> Scenario:
    """Load and validate a scenario from a path (or shipped name) or a mapping, with overrides."""
    if isinstance(source, Mapping):
        raw = dict(source)
        label = "<dict>"
    else:
        path = resolve_scenario_path(source)
        if not path.is_file():
            raise ConfigError("", _no_scenario(str(source)))
        raw = read_yaml(path)
        label = str(path)
    with in_file(None if label == "<dict>" else label):
        raw = apply_overrides(raw, overrides or {})
        return parse_scenario(raw, label)


def parse_scenario(raw: Mapping[str, Any], source: str = "<dict>") -> Scenario:
    """Validate a raw scenario mapping."""
    check_keys(raw, SECTIONS, "")
    for key in ("robot", "trajectory", "controller"):
        if key not in raw:
            raise ConfigError(key, "required section is missing")
    if "name" in raw:
        name = to_name(raw["name"], "name")
    else:
        name = name_from_file(Path(source).stem) if source != "<dict>" else "scenario"
    robot_cfg, model_def = _parse_robot(raw["robot"], source)
    joints = _joint_names(robot_cfg, model_def)
    drives = _parse_drives(raw.get("drives"), joints, model_def, robot_cfg.missing_drives)
    sim = parse_dataclass(SimConfig, raw.get("sim"), "sim")
    _validate_sim(sim)
    check_run_size(sim, len(joints))
    named = configurations(model_def)
    base_dir = None if source == "<dict>" else Path(source).parent
    trajectory = parse_trajectory(
        raw["trajectory"], len(joints), "trajectory", named, joint_names=joints, base_dir=base_dir
    )
    controller = _parse_controller(raw["controller"])
    output = parse_dataclass(OutputConfig, raw.get("output"), "output")
    disturbances = parse_disturbances(raw.get("disturbances"), joints, seed=sim.seed)
    raw_dist = tuple(copy.deepcopy(raw.get("disturbances") or ()))
    expect = parse_expect(raw.get("expect"), "expect")
    analysis = parse_analysis(raw.get("analysis"), len(joints))
    return Scenario(
        name, robot_cfg, joints, drives, sim, trajectory, controller, output, disturbances, raw_dist, source,
        expect=expect, analysis=analysis,
    )  # fmt: skip


def configurations(model_def: ModelDef | None) -> dict[str, tuple[float, ...]]:
    """The model's named joint configurations (``home`` included)."""
    if model_def is None:
        return {}
    named = dict(model_def.configurations)
    if model_def.home is not None:
        named.setdefault("home", tuple(model_def.home))
    return named


_ROBOT_KEYS = ("model", "contacts", "payload_mass", "ee")
_FILE_KEYS = ("package_dirs", "remove_joints", "missing_drives")  # a model file's only


def _parse_robot(raw: object, source: str) -> tuple[RobotConfig, ModelDef | None]:
    mapping = require_mapping(raw, "robot")
    if "model" not in mapping:
        raise ConfigError(
            "robot.model", f"required key is missing; built-in models: {', '.join(models.names())}"
        )
    model = to_str(mapping["model"], "robot.model")
    contacts = to_bool(mapping.get("contacts", False), "robot.contacts")
    payload = to_float(mapping.get("payload_mass", 0.0), "robot.payload_mass")
    if payload < 0:
        raise ConfigError("robot.payload_mass", f"must be >= 0 kg, got {payload!r}")
    ee = _parse_tracked_point(mapping["ee"]) if "ee" in mapping else None
    rest = {k: v for k, v in mapping.items() if k not in _ROBOT_KEYS}
    base = None if source == "<dict>" else Path(source).parent
    if model in models.names():
        model_def = models.get(model)
        check_keys(rest, [*model_def.params, *_ROBOT_KEYS], "robot")
        params = dict(model_def.params)
        for key, value in rest.items():
            params[key] = to_float(value, join("robot", key))
            if params[key] < 0:
                raise ConfigError(join("robot", key), f"must be >= 0, got {value!r}")
        return RobotConfig(model, params, contacts, payload, ee=ee), model_def
    check_keys(rest, [*_ROBOT_KEYS, *_FILE_KEYS], "robot")
    dirs = tuple(
        str(_relative(to_str(d, f"robot.package_dirs[{i}]"), base))
        for i, d in enumerate(_sequence(rest.get("package_dirs", ()), "robot.package_dirs"))
    )
    removed = tuple(
        to_str(j, f"robot.remove_joints[{i}]")
        for i, j in enumerate(_sequence(rest.get("remove_joints", ()), "robot.remove_joints"))
    )
    missing = to_str(rest.get("missing_drives", "warn"), "robot.missing_drives")
    if missing not in ("warn", "error"):
        raise ConfigError("robot.missing_drives", f"expected warn or error, got {missing!r}")
    path = _model_path(model, base, dirs)
    mode: Literal["warn", "error"] = "error" if missing == "error" else "warn"
    return RobotConfig(str(path), {}, contacts, payload, dirs, removed, ee, mode), None


def _sequence(raw: object, field: str) -> Sequence[Any]:
    if isinstance(raw, str) or not isinstance(raw, Sequence):
        raise ConfigError(field, f"expected a list, got {raw!r}")
    return raw


def _relative(path: str, base: Path | None) -> Path:
    """``path`` as written, relative to the scenario file's folder ``base`` when it is not absolute."""
    p = Path(path).expanduser()
    return p if p.is_absolute() or base is None else base / p


def _model_path(model: str, base: Path | None, dirs: Sequence[str]) -> Path:
    """The model file ``robot.model`` names: a path (relative to the scenario file) or a package:// URI."""
    from trackctl.models._urdf import package_dirs, resolve_package

    if model.startswith("package://"):
        path = resolve_package(model, package_dirs(None, [Path(d) for d in dirs]))
    else:
        path = Path(model).expanduser()
        if not path.is_absolute() and base is not None and (base / path).is_file():
            path = base / path
    if path.suffix.lower() not in (".xml", ".urdf"):
        raise ConfigError(
            "robot.model",
            f"unknown model {model!r}; expected one of {', '.join(models.names())} "
            "or a path to an .xml or .urdf file (or a package:// URI)",
        )
    if not path.is_file():
        where = f" (looked in {base} and the working directory)" if base is not None else ""
        raise ConfigError("robot.model", f"model file not found: {model}{where}")
    return path


def _parse_tracked_point(raw: object) -> TrackedPoint:
    mapping = require_mapping(raw, "robot.ee")
    check_keys(mapping, ("site", "body", "offset"), "robot.ee")
    if ("site" in mapping) == ("body" in mapping):
        raise ConfigError("robot.ee", "give either site: NAME or body: NAME (with an offset [m])")
    if "site" in mapping:
        if "offset" in mapping:
            raise ConfigError("robot.ee.offset", "an offset goes with body:, not with site:")
        return TrackedPoint(site=to_str(mapping["site"], "robot.ee.site"))
    raw_offset = mapping.get("offset", [0.0, 0.0, 0.0])
    if not isinstance(raw_offset, list | tuple) or len(raw_offset) != 3:
        raise ConfigError("robot.ee.offset", f"expected [x, y, z] in the body's frame [m], got {raw_offset}")
    x, y, z = (to_float(v, f"robot.ee.offset[{i}]") for i, v in enumerate(raw_offset))
    return TrackedPoint(body=to_str(mapping["body"], "robot.ee.body"), offset=(x, y, z))


def load_spec(robot_cfg: RobotConfig, model_def: ModelDef | None) -> mujoco.MjSpec:
    """The arm's MjSpec, without drives: a built-in's, or the file's (joints removed, the tracked point
    ``ee`` placed where ``robot.ee`` says)."""
    if model_def is not None:
        spec = model_def.build(robot_cfg.params)
    else:
        from trackctl.models._urdf import package_dirs, remove_joints, urdf_spec

        path = Path(robot_cfg.model)
        if path.suffix.lower() == ".urdf":
            spec = urdf_spec(path, package_dirs(path, [Path(d) for d in robot_cfg.package_dirs]))
        else:
            try:
                spec = mujoco.MjSpec.from_file(robot_cfg.model)
            except Exception as exc:  # MuJoCo raises ValueError with the parser's message
                raise ModelError(
                    "robot.model", f"cannot load {robot_cfg.model}: {str(exc).splitlines()[0]}"
                ) from None
        remove_joints(spec, robot_cfg.remove_joints, path.name, "robot.remove_joints")
    if robot_cfg.ee is not None:
        place_tracked_point(spec, robot_cfg.ee)
    return spec


def place_tracked_point(spec: mujoco.MjSpec, point: TrackedPoint) -> None:
    """Put the site ``ee`` at ``point`` (replacing a site ``ee`` the model has); ConfigError naming the
    sites or bodies that exist when the one named is not there."""
    if point.site is not None:
        site = spec.site(point.site)
        if site is None:
            sites = ", ".join(s.name for s in spec.sites if s.name) or "none"
            raise ConfigError("robot.ee.site", f"no site {point.site!r} in the model; its sites: {sites}")
        body, pos, quat = site.parent, list(site.pos), list(site.quat)
    else:
        body = spec.body(point.body)
        if body is None or body is spec.worldbody:
            bodies = ", ".join(b.name for b in spec.bodies if b.name and b is not spec.worldbody)
            raise ConfigError("robot.ee.body", f"no body {point.body!r} in the model; its bodies: {bodies}")
        pos, quat = list(point.offset), [1.0, 0.0, 0.0, 0.0]
    if point.site == "ee":  # the model's own: nothing to place
        return
    old = spec.site("ee")
    if old is not None:
        spec.delete(old)
    body.add_site(name="ee", pos=pos, quat=quat)


def _joint_names(robot_cfg: RobotConfig, model_def: ModelDef | None) -> tuple[str, ...]:
    if model_def is not None:
        return tuple(model_def.joints)
    spec = load_spec(robot_cfg, None)
    joints = driven_joints(spec)
    if not joints:
        raise ModelError("robot.model", f"{robot_cfg.model} has no hinge or slide joint to drive")
    return joints


def _drive_fields(raw: object, path: str) -> dict[str, Any]:
    """A drive entry's fields; a ``datasheet:`` in it is converted into the chapter's symbols, which the
    entry's own keys then override (e.g. a lower ``voltage_limit``)."""
    mapping = require_mapping(raw, path)
    check_keys(mapping, (*DRIVE_KEYS, "datasheet"), path)
    fields = {k: v for k, v in mapping.items() if k != "datasheet"}
    if "datasheet" not in mapping:
        return fields
    where = join(path, "datasheet")
    sheet = parse_dataclass(MotorDatasheet, mapping["datasheet"], where)
    for name, value in dataclasses.asdict(sheet).items():
        if not (math.isfinite(value) and (value > 0 or (name == "terminal_inductance" and value == 0))):
            raise ConfigError(join(where, name), f"must be > 0, got {value!r}")
    mismatch = no_load_speed_mismatch(sheet)
    if not 0.0 <= mismatch <= NO_LOAD_SPEED_TOLERANCE:
        ideal = sheet.nominal_voltage / (sheet.torque_constant * 1e-3) * 60.0 / (2.0 * math.pi)
        warnings.warn(
            f"{where}: no_load_speed {sheet.no_load_speed:g} rpm disagrees with nominal_voltage / "
            f"torque_constant = {ideal:.4g} rpm by {100 * mismatch:+.1f} % (expected 0 to "
            f"+{100 * NO_LOAD_SPEED_TOLERANCE:g} %, the no-load current's share): check the units "
            "(mN·m/A, rpm) and that the values are of one motor",
            TrackctlWarning,
            stacklevel=2,
        )
    return {**datasheet_drive(sheet), **fields}


def _parse_drives(
    raw: object, joints: Sequence[str], model_def: ModelDef | None, missing: str = "warn"
) -> tuple[DriveConfig, ...]:
    """Per-joint drives; precedence: model default < model joint < scenario default < scenario joint.
    A model file's joint with no entry (no ``drives.<joint>``, no ``drives.default``) gets trackctl's
    default drive with one warning naming the joints, or is refused (``robot.missing_drives: error``)."""
    mapping = require_mapping(raw, "drives")
    for key in mapping:
        if key != "default" and key not in joints:
            raise ConfigError(join("drives", key), f"unknown joint; valid keys: default, {', '.join(joints)}")
    bare = [j for j in joints if model_def is None and "default" not in mapping and j not in mapping]
    if bare:
        d = DriveConfig()
        drive = (
            f"trackctl's default drive, the chapter's single-joint rig: J_m {d.rotor_inertia:g} kg·m², "
            f"gear {d.gear:g}:1, k_a {d.torque_constant:g} N·m/A, R_a {d.resistance:g} Ω, {d.mode}"
        )
        text = f"joints {', '.join(bare)} have no drive entry (drives.default or drives.<joint>)"
        if missing == "error":
            raise ConfigError("drives", f"{text} (robot.missing_drives: error)")
        warnings.warn(f"drives: {text}: they get {drive}", TrackctlWarning, stacklevel=2)
    base = dict(model_def.drives) if model_def else {}
    out = []
    for joint in joints:
        merged: dict[str, Any] = {}
        merged.update(base.get("default", {}))
        merged.update(base.get(joint, {}))
        fields = _drive_fields(mapping.get("default"), "drives.default")
        merged.update(fields)
        merged.update(_drive_fields(mapping.get(joint), join("drives", joint)))
        # the path names where the user's value came from
        path = join("drives", joint) if joint in mapping else "drives.default"
        cfg = parse_dataclass(DriveConfig, merged, path)
        validate_drive(cfg, path)
        out.append(cfg)
    return tuple(out)


#: The smallest physics step accepted [s]: below it a run is a mistake (and would take days).
MIN_TIMESTEP = 1e-6
#: What one control tick of a run holds in memory, per joint and fixed [bytes] (the logged signals, the
#: body poses for the recording, the time series; measured 3.5–5.7 kB per tick on the 6-joint UR5).
TICK_BYTES_PER_JOINT, TICK_BYTES_FIXED = 900, 600


def physical_memory() -> int:
    """This machine's physical memory [bytes] (0 if unknown)."""
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return 0


def check_run_size(sim: SimConfig, n_joints: int) -> None:
    """Refuse, before simulating, a run whose logs would not fit in this machine's memory, with the
    estimate in the message (``sim.duration`` / ``sim.control_period`` ticks of logs)."""
    ticks = sim.duration / sim.control_period
    estimate = ticks * (TICK_BYTES_FIXED + TICK_BYTES_PER_JOINT * max(n_joints, 1))
    memory = physical_memory()
    if memory and estimate > 0.8 * memory:
        raise ConfigError(
            "sim.duration",
            f"{sim.duration:g} s at a control period of {sim.control_period:g} s is {ticks:.3g} ticks, about "
            f"{estimate / 1e9:.3g} GB of logs; this machine has {memory / 1e9:.3g} GB: shorten the run or "
            "lengthen sim.control_period",
        )


def _validate_sim(sim: SimConfig) -> None:
    for key in ("timestep", "control_period", "duration"):
        value = getattr(sim, key)
        if value <= 0:
            raise ConfigError(f"sim.{key}", f"must be > 0 s, got {value!r}")
    if sim.seed < 0:
        raise ConfigError("sim.seed", f"must be >= 0, got {sim.seed}")
    if sim.timestep < MIN_TIMESTEP:
        raise ConfigError("sim.timestep", f"must be >= {MIN_TIMESTEP:g} s, got {sim.timestep!r}")
    ratio = sim.control_period / sim.timestep
    if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio) or round(ratio) < 1:
        raise ConfigError(
            "sim.control_period",
            f"must be a whole multiple of sim.timestep ({sim.timestep!r} s), got {sim.control_period!r} s "
            f"({ratio:.6g} steps)",
        )
    if sim.duration < sim.control_period:
        raise ConfigError("sim.duration", f"must be at least one control period ({sim.control_period} s)")


def _parse_controller(raw: object) -> ControllerConfig:
    mapping = require_mapping(raw, "controller")
    if "type" not in mapping:
        raise ConfigError(
            "controller.type",
            "required key is missing: a controller's name (trackctl list) or a class of yours",
        )
    kind = to_str(mapping["type"], "controller.type")
    return ControllerConfig(kind, {k: v for k, v in mapping.items() if k != "type"})


class _Dumper(yaml.SafeDumper):
    """Block-style mappings, flow-style lists (joint vectors stay on one line)."""


_Dumper.add_representer(
    list, lambda dumper, data: dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=True)
)


def dump_yaml(mapping: Mapping[str, Any]) -> str:
    """YAML text of a plain mapping, keys in insertion order."""
    return yaml.dump(to_plain(mapping), Dumper=_Dumper, sort_keys=False, allow_unicode=True, width=110)


__all__ = [
    "ControllerConfig",
    "OutputConfig",
    "RobotConfig",
    "Scenario",
    "SimConfig",
    "load_scenario",
]
