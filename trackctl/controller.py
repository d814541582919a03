"""The controller contract: what a control law declares, when it runs and what it may touch.

A controller is a class derived from :class:`Controller`. It never owns or steps the simulator: at
each control tick the loop (:mod:`trackctl.sim.loop`) hands it the measured state at time t (read
after ``mj_step1``) and the reference at t, and it writes one command per controlled joint into
:attr:`Run.command`: the terminal voltage U_a [V] where the joint's drive is in ``voltage`` mode,
the joint torque [N·m] where it is in ``torque`` mode (:class:`trackctl.sim.drive.CommandMap`, in
:attr:`Plant.commands`, turns a joint torque into either). The command is held until the next tick.

Lifecycle of one run, in order:

1. **parameters**: the scenario's ``controller:`` mapping (without ``type``) is parsed by the framework
   into the class's :attr:`~Controller.Params`, a frozen dataclass (:func:`trackctl.config.parse_dataclass`):
   unknown keys and bad values are refused with the field path (``controller.kp[2]: ...``).
2. **configure**, ``__init__(params, plant)``: check the parameters against the compiled plant, resolve
   gains (ω_n, ζ → k_p, k_v with J_eff from the model), build a model of one's own. The plant is
   read-only and no live array exists yet.
3. **spec edit**, :meth:`~Controller.edit_spec`: engine-side setup (the dcmotor's on-board PD, MuJoCo's
   gravity compensation) on the plant's spec before the final compile.
4. **start**, :meth:`~Controller.reset` once per run (per-run state: an integral, counters), then
   :meth:`~Controller.start` ``(run)`` for every block of ticks: bind the block's arrays and return
   the law on them, a function ``law(j)`` for the block's row j (control tick
   ``run.reference.first + j``), or an :class:`EngineTable` for a law that runs inside MuJoCo
   (:meth:`~Controller.runs_in_engine`). A block has at most
   :data:`~trackctl.sim.log.BLOCK_TICKS` ticks, so that what a law derives from its reference (its
   F[i] rows, a table of commands) stays the same size however long the run. State that lives across
   blocks belongs to the controller, reset in ``reset``, never made in ``start``; nor does ``start``
   read the plant's state (for a later block, ``run.data`` is the previous tick's, after
   ``mj_step2``). A run with hooks (disturbances, sensors, actuation, monitors), a law inside the
   engine, and a controller whose :meth:`~Controller.blockwise` is False get the whole run as one
   block (``start`` once, ``law(i)`` for tick i).
5. **update**, ``law(j)``: every control tick.
6. **after the run**: :meth:`~Controller.metrics` (extra entries of ``metrics.json``) and
   :meth:`~Controller.describe` (the resolved parameters, ``scenario.resolved.yaml``).

The law is written once, either as :meth:`~Controller.update` ``(state, ref, out)`` (the default
``start`` calls it with views the loop keeps current) or as ``start`` returning a function bound to
the run's arrays (the fast form); a class overriding both is refused. Tests and notebooks call the
law the same way the loop does (:meth:`trackctl.sim.loop.Simulation.bind`).

After the spec edit, a controller writes :attr:`Run.command` and nothing else: neither the model nor
the data.

Every capability is declared below with its default; nothing outside asks a controller by name.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar, Literal

import mujoco
import numpy as np

from trackctl.chapter.design import JointLoop
from trackctl.config import param, parameter_table, to_plain
from trackctl.sim.drive import CommandMap, DriveConfig

Space = Literal["joint", "task"]
GainUnits = Literal["voltage", "torque", "acceleration"]


# ---------------------------------------------------------------- what a controller sees


@dataclass(frozen=True)
class Plant:
    """What a controller may know when it is configured (read-only; no live arrays yet).

    ``model`` is the compiled plant (never to be written); a model-based controller that needs its
    own, possibly wrong, model compiles one from a copy of ``spec``. Vectors follow ``joint_names``.
    """

    model: mujoco.MjModel
    spec: mujoco.MjSpec
    joint_names: tuple[str, ...]
    joint_dofs: np.ndarray  # dof index of each controlled joint
    qpos_adr: np.ndarray  # qpos index of each controlled joint
    drives: tuple[DriveConfig, ...]
    control_period: float  # T_c [s]
    q0: np.ndarray  # initial configuration [rad] (m for slides)
    ee_site: int = -1  # the tracked site (``ee``), -1 without one
    base_dir: Path | None = None  # the scenario file's folder (files named relative to it), None: cwd
    commands: CommandMap = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "commands", CommandMap.from_drives(self.drives))

    @property
    def n_joints(self) -> int:
        """Number of controlled joints."""
        return len(self.joint_names)

    @property
    def gears(self) -> np.ndarray:
        """1/n per joint [-]."""
        return np.array([d.gear for d in self.drives])


@dataclass(frozen=True)
class ReferenceTable:
    """The reference on a block of consecutive control ticks, one row per tick (read-only arrays).

    Row j is tick ``first + j`` (time ``times[j]``). Joint part (n = controlled joints): ``q`` [rad],
    ``dq`` [rad/s], ``ddq`` [rad/s²] of shape (rows, n). Task part of the ``ee`` site (None without
    one, or when the controller does not read it): ``x`` (rows, 3) [m], ``quat`` (rows, 4)
    [w, x, y, z], ``dx``, ``ddx`` (rows, 6) [m/s, rad/s; m/s², rad/s²].
    """

    times: np.ndarray  # (rows,) tick times [s]
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    x: np.ndarray | None = None
    quat: np.ndarray | None = None
    dx: np.ndarray | None = None
    ddx: np.ndarray | None = None
    first: int = 0  # the tick of row 0

    @property
    def rows(self) -> int:
        """Number of control ticks in the block."""
        return int(self.times.shape[0])

    @property
    def has_task(self) -> bool:
        """True if the task part is present."""
        return self.x is not None and self.quat is not None and self.dx is not None and self.ddx is not None


@dataclass(frozen=True)
class Run:
    """The arrays of one run, handed to :meth:`Controller.start` (once per block of ticks: ``reference``
    is the block's) and kept current by the loop.

    ``data`` is the plant at the *measured* state, valid after ``mj_step1`` (kinematics, mass matrix
    and its factorisation, ``qfrc_bias``): the live data, or, when sensor hooks change what the
    controller sees, a copy the loop keeps at the measured state. A law may read it, never write it.

    ``z`` is the measured state vector: the controlled joints' positions are ``z[q_index]`` and
    velocities ``z[dq_index]``, so a linear feedback of the state is one product ``W @ z``; ``q`` and
    ``dq`` are those values as (n,) arrays (views into ``z`` where the indices are contiguous). Other
    entries of ``z`` are zero or belong to joints the controller does not drive. ``command`` (n,) is
    where the law writes its command; it may be a view of ``data.ctrl`` itself.
    """

    model: mujoco.MjModel
    data: mujoco.MjData
    reference: ReferenceTable
    z: np.ndarray
    q_index: np.ndarray
    dq_index: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    command: np.ndarray


@dataclass
class State:
    """Measured state at time t, for :meth:`Controller.update` (arrays reused: do not keep them).

    ``data`` is :attr:`Run.data`: the plant at the measured state after ``mj_step1`` (kinematics,
    Jacobians, mass matrix, ``qfrc_bias``), to read, never to write.
    """

    t: float
    q: np.ndarray  # joint positions [rad]
    dq: np.ndarray  # joint velocities [rad/s]
    data: mujoco.MjData | None = None


def _empty() -> np.ndarray:
    return np.zeros(0)


@dataclass
class Reference:
    """Reference at time t, for :meth:`Controller.update` (rows of the :class:`ReferenceTable`).

    The task part (9.6) is the ``ee`` site's desired pose in the world frame: given by a Cartesian
    trajectory (line, circle), by forward kinematics of the joint reference otherwise; size 0
    without an ``ee`` site.
    """

    q: np.ndarray  # q_d [rad]
    dq: np.ndarray  # dq_d [rad/s]
    ddq: np.ndarray  # ddq_d [rad/s²]
    x: np.ndarray = field(default_factory=_empty)  # X_d (3,): ee position [m]
    quat: np.ndarray = field(default_factory=_empty)  # (4,): ee orientation [w, x, y, z]
    dx: np.ndarray = field(default_factory=_empty)  # Ẋ_d (6,): [v [m/s]; ω [rad/s]]
    ddx: np.ndarray = field(default_factory=_empty)  # Ẍ_d (6,): [a [m/s²]; α [rad/s²]]


@dataclass(frozen=True)
class EngineTable:
    """A law that runs inside MuJoCo: the plant's whole ``ctrl`` for every tick, shape (rows, nu).

    The loop then steps MuJoCo's own ``rollout`` with it (no Python per tick); such a law sees the
    true state and acts at once, so it cannot be combined with sensor, delay or monitor hooks.
    """

    ctrl: np.ndarray


Law = Callable[[int], None] | EngineTable


# ---------------------------------------------------------------- the declared linear model


_UNITS: Mapping[tuple[str, bool], tuple[str, str, str]] = {  # (units, slide) -> kp, kv, ki
    ("voltage", False): ("V/rad", "V·s/rad", "V/(rad·s)"),
    ("voltage", True): ("V/m", "V·s/m", "V/(m·s)"),
    ("torque", False): ("N·m/rad", "N·m·s/rad", "N·m/(rad·s)"),
    ("torque", True): ("N/m", "N·s/m", "N/(m·s)"),
    ("acceleration", False): ("1/s²", "1/s", "1/s³"),
    ("acceleration", True): ("1/s²", "1/s", "1/s³"),
}


@dataclass(frozen=True)
class JointServo:
    """One joint's closed loop in the chapter's terms (9.1–9.3), for analysis.

    ``loop`` is the loop in joint-side torque units (:class:`trackctl.chapter.design.JointLoop`:
    m q̈ + (b + b_emf) q̇ + k q = u + τ_d). ``kp``, ``kv``, ``ki`` are the gains as the controller uses
    them, in ``units``: ``voltage`` (V/rad, V·s/rad, V/(rad·s): U_a = (k_p e + k_v ė + k_i ∫e)/n),
    ``torque`` (N·m/rad, ...) or ``acceleration`` (1/s², 1/s, 1/s³: a unit-mass servo through the
    model, 9.2.2). ``j_eff``, ``f_eff`` are the motor-side inertia [kg·m²] and friction [N·m·s/rad]
    (J_eff = n² M_ii(q0), 9.1.1). ``cancelled_spring`` is the (k, q₂, q₃) of the spring force
    k x + q₂ x² + q₃ x³ that the law's model part cancels (9.4).
    """

    loop: JointLoop
    kp: float
    kv: float
    units: GainUnits
    j_eff: float
    f_eff: float
    ki: float = 0.0
    slide: bool = False
    cancelled_spring: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def gain_units(self) -> tuple[str, str, str]:
        """Units of k_p, k_v, k_i."""
        return _UNITS[(self.units, self.slide)]


@dataclass(frozen=True)
class LinearModel:
    """The closed loop a controller means, per joint (:class:`JointServo`).

    ``gravity_compensated``: the law cancels G(q) (the linear prediction then has no gravity load;
    otherwise gravity along the reference acts as the disturbance T_G of 9.1.4). ``fixed_spring``:
    the law's restoring torque is a constant spring K e and damper per joint (PD, PID, the partitioned
    law's α k_p), so that V = ½ q̇ᵀD q̇ + ½ eᵀK e (+ U_g) is its energy function (9.7); False for a
    law that scales its servo by the model's D(q) (computed torque): its error equation is the
    same decoupled loop, but its torque is no fixed spring.
    """

    joints: tuple[JointServo, ...]
    gravity_compensated: bool = False
    fixed_spring: bool = True

    @property
    def stiffness(self) -> np.ndarray:
        """Joint-torque-space stiffness K [N·m/rad] per joint: the loop's k_p (the V of 9.7)."""
        return np.array([j.loop.kp for j in self.joints])

    def gain_units(self) -> dict[str, str]:
        """Units of ``kp``, ``kv``, ``ki`` (joined with ``|`` where the joints differ)."""
        out: dict[str, str] = {}
        for k, key in enumerate(("kp", "kv", "ki")):
            units = dict.fromkeys(j.gain_units[k] for j in self.joints)
            out[key] = " | ".join(units)
        return out


# ---------------------------------------------------------------- the 9.6.1 conversion's options

#: A Cartesian pose error this large [m] / [rad] after the iterations: the sample is not reachable.
UNREACHABLE = 1e-6


@dataclass(frozen=True)
class IKOptions:
    """Settings of the 9.6.1 conversion of a Cartesian trajectory to the joint reference
    (:mod:`trackctl.scenario.ik`), as a controller declares them (:meth:`Controller.ik_options`)."""

    damping: float = param(1e-3, unit="m | rad", ge=0.0, doc="λ of J⁺ = Jᵀ (J Jᵀ + λ² I)⁻¹ (Jacobian units)")
    iterations: int = param(50, ge=1, doc="maximum Newton iterations per sample")
    tolerance: float = param(
        1e-10, unit="m | rad", gt=0.0, lt=UNREACHABLE, doc="pose error at which the iterations stop"
    )
    null_gain: float = param(1.0, unit="1/s", ge=0.0, doc="k_N: posture pull toward q0 (redundant arms)")
    orientation: bool = param(True, doc="convert the orientation too (6-D task); false: position only")


# ---------------------------------------------------------------- the contract


@dataclass(frozen=True)
class NoParams:
    """A controller without parameters."""


class Controller:
    """Base of every controller: each capability with its default (module docstring)."""

    #: Registered name (``trackctl list``); a plug-in's defaults to its class name.
    name: ClassVar[str] = ""
    #: The frozen dataclass of the scenario's ``controller:`` keys, parsed by the framework.
    Params: ClassVar[type] = NoParams
    #: What the controller tracks: ``joint`` (q_d) or ``task`` (the ``ee`` pose X_d, 9.6). The
    #: recording, report, metrics and ``compare`` lead with that space's error.
    space: ClassVar[Space] = "joint"

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if cls.update is not Controller.update and cls.start is not Controller.start:
            where = {
                m: next(c.__qualname__ for c in cls.__mro__ if m in vars(c)) for m in ("update", "start")
            }
            raise TypeError(
                f"{cls.__qualname__} defines both update() (in {where['update']}) and start() (in "
                f"{where['start']}): write the law once (update: the simple form; start: the bound form)"
            )
        if not cls.name:
            cls.name = cls.__name__

    def __init__(self, params: Any, plant: Plant) -> None:
        """Configure: keep the parsed ``params`` (a ``Params``); subclasses resolve what they need."""
        self.params = params
        self.plant = plant

    # ---- build time

    def edit_spec(self, spec: mujoco.MjSpec) -> bool:
        """Engine-side setup on the plant's spec before the final compile; True if it changed the spec
        (the plant is then compiled again). Default: nothing."""
        del spec
        return False

    # ---- the law (one of the two)

    def reset(self) -> None:
        """Once per run, before the first :meth:`start`: reset per-run state (an integral, counters),
        so that a second run of the same simulation starts afresh. Default: nothing."""

    def blockwise(self) -> bool:
        """True if :meth:`start` may be called for every block of ticks (module docstring: the law binds
        one block's rows and its per-run state is reset in :meth:`reset`), so that the run's memory does
        not grow with its length; False: ``start`` is called once, on the whole run as one block.
        Default: True for a law written as :meth:`update` (the base class's ``start`` binds each
        block), False for a class with its own ``start`` (written for one call a run) until it returns
        True here."""
        return type(self).start is Controller.start

    def runs_in_engine(self) -> bool:
        """True if :meth:`start` returns an :class:`EngineTable` (MuJoCo steps the law): the loop then
        gives it the whole run as one block, whose ``ctrl`` rows it steps in C. Default: False."""
        return False

    def start(self, run: Run) -> Law:
        """Bind a block's arrays and return the law ``law(j)`` for its rows (or an :class:`EngineTable`):
        called for every block of the run (module docstring), after one :meth:`reset`.

        Default: a law that refreshes a :class:`State` and a :class:`Reference` (views of the run's
        arrays) and calls :meth:`update`.
        """
        if type(self).update is Controller.update:
            raise TypeError(f"{type(self).__qualname__} defines neither update() nor start()")
        table, data, out, update = run.reference, run.data, run.command, self.update
        state = State(0.0, run.q, run.dq, run.data)
        rq, rdq, rddq = table.q, table.dq, table.ddq
        ref = Reference(rq[0], rdq[0], rddq[0])
        if not table.has_task:

            def law(i: int) -> None:
                state.t = data.time
                ref.q, ref.dq, ref.ddq = rq[i], rdq[i], rddq[i]
                update(state, ref, out)

            return law
        rx, rquat, rdx, rddx = table.x, table.quat, table.dx, table.ddx
        assert rx is not None and rquat is not None and rdx is not None and rddx is not None

        def law_task(i: int) -> None:
            state.t = data.time
            ref.q, ref.dq, ref.ddq = rq[i], rdq[i], rddq[i]
            ref.x, ref.quat, ref.dx, ref.ddx = rx[i], rquat[i], rdx[i], rddx[i]
            update(state, ref, out)

        return law_task

    def update(self, state: State, ref: Reference, out: np.ndarray) -> None:
        """Write the command for time ``state.t`` into ``out`` (V or N·m per joint; no allocation)."""
        raise NotImplementedError(f"{type(self).__qualname__} defines neither update() nor start()")

    # ---- what it tells about itself

    def describe(self) -> dict[str, Any]:
        """Resolved parameters, written to ``scenario.resolved.yaml`` (re-running it repeats the run).
        Default: the parsed parameters without the unset (None) ones."""
        if not dataclasses.is_dataclass(self.params):
            return {}
        plain = to_plain(self.params)
        return {k: v for k, v in plain.items() if v is not None}

    def metrics(self) -> dict[str, Any]:
        """Extra entries of ``metrics.json`` after the run (e.g. ``singular_fraction``). Default: none."""
        return {}

    def metric_units(self) -> dict[str, str]:
        """The scalar entries :meth:`metrics` adds, with their units ("" for none): ``expect:`` may bound
        them. Default: none."""
        return {}

    def linear_model(self) -> LinearModel | None:
        """The closed loop per joint in the chapter's units (:class:`LinearModel`), from which
        ``trackctl analyze`` predicts a run, the Lyapunov monitor takes its stiffness and sweeps their
        gain units. Default: None (no linear model)."""
        return None

    def parameter_units(self) -> dict[str, str]:
        """Unit of each parameter key (sweep axes, tables): the ``Params`` fields' declared units (nested
        ones as ``model_error.payload_mass``), with ``kp``/``kv``/``ki`` from the linear model where there
        is one (V/rad for a voltage PD, N·m/rad for a torque PD, 1/s² through a model)."""
        units: dict[str, str] = {}
        for row in parameter_table(self.Params):
            units[row.name] = row.unit
            if dataclasses.is_dataclass(row.default):  # a nested mapping, e.g. model_error
                units.update(
                    {f"{row.name}.{sub.name}": sub.unit for sub in parameter_table(type(row.default))}
                )
        model = self.linear_model()
        if model is not None and model.joints:
            units.update({k: v for k, v in model.gain_units().items() if k in units})
        return units

    def uses_task_reference(self) -> bool:
        """True if the law reads the task part of the reference (``ReferenceTable.x``, ``quat``, ``dx``,
        ``ddx``; ``Reference.x`` … in :meth:`update`). For a joint trajectory that part is then computed
        for every tick, block by block, by forward kinematics (X_d = kin(q_d), Ẋ_d = J q̇_d,
        Ẍ_d = J q̈_d + J̇ q̇_d, 9.6); otherwise only the desired ee path X_d is computed, for the logged
        rows. A Cartesian trajectory always gives it. Default: ``space == "task"``."""
        return self.space == "task"

    def ik_options(self) -> IKOptions | None:
        """How a Cartesian trajectory becomes the loop's joint reference (9.6.1). Default None: the
        default conversion, done when the trajectory is Cartesian. A controller that exists to make
        the conversion explicit (``ik_joint``) returns its options and then needs a Cartesian
        trajectory."""
        return None
