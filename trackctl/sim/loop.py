"""The physics loop: one tick body for every controller.

Per control tick, in this order (:meth:`Simulation.run`):

1. ``mj_step1``: position- and velocity-dependent quantities at t;
2. sensors (:class:`~trackctl.sim.hooks.Sensor`) turn the true state into what the controller sees,
   and disturbances (:class:`~trackctl.sim.hooks.Disturbance`) act for the first physics step;
3. the controller's law (:meth:`trackctl.controller.Controller.start`) writes the command at t;
4. actuation hooks (:class:`~trackctl.sim.hooks.Actuation`, e.g. a delay) change what reaches the
   drives; monitors (:class:`~trackctl.sim.hooks.Monitor`) record; the command becomes the drives'
   ``ctrl`` (:class:`~trackctl.sim.drive.CommandMap`);
5. logging: one slice assignment of a block of the data's memory (``qpos``, ``qvel``, ``ctrl``,
   ``sensordata``, body poses; :class:`trackctl.sim.arena.ArenaRows`);
6. ``mj_step2``; the command is held for the period's other physics steps (zero-order hold), with
   the disturbances acting before each;
7. the divergence check: MuJoCo's four instability warning counters, compared as raw bytes, once
   MuJoCo has warned of anything (a warning's first occurrence reaches the run's warning handler,
   :meth:`Simulation.run`); until then the tick pays one test of the handler's list. The counters are
   also compared at the end of every chunk of ticks, so that a warning that reached another handler
   (a law that set its own) still ends the run, at that chunk's end.

The body is written once (:meth:`Simulation._loop`); the optional parts (sensing, hooks, conversion,
hold) are composed into a few functions before the loop starts, so a run that needs none of them
pays one test each per tick. A law that raises ends the run: what was logged is kept and the
outcome says ``failed``. Every logged signal (joint q, q̇, voltage, current, torque, ee pose, body
poses) is derived from the logged rows after the loop, vectorised (:func:`trackctl.sim.drive.drive_signals`).

A law that runs inside MuJoCo (:class:`~trackctl.controller.EngineTable`) is stepped by MuJoCo's own
``rollout`` in C, in chunks (:meth:`Simulation._rollout`); on a warning the chunk is stepped again
one step at a time to find the tick. The loop knows no controller by name.
"""

from __future__ import annotations

import ctypes
import dataclasses
import inspect
import signal
import threading
import time
import traceback
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from functools import partial
from typing import Any

import mujoco
import numpy as np

from trackctl.controller import Controller, EngineTable, Law, ReferenceTable, Run
from trackctl.errors import ConfigError
from trackctl.scenario.reference import prepare_reference
from trackctl.sim.arena import ArenaRows, arena_view
from trackctl.sim.drive import CommandMap, drive_signals
from trackctl.sim.hooks import Actuation, Disturbance, Hook, Monitor, RunInfo, Sensor
from trackctl.sim.log import BLOCK_TICKS, Collect, Log, LogSink
from trackctl.sim.poses import site_path, site_pose
from trackctl.sim.robot import Robot

QUIET_CHUNK = 1024  # ticks a chunk of the loop when nobody is given progress reports


@dataclass
class Outcome:
    """How a run ended: ``ok``, ``diverged`` (non-finite state or a MuJoCo instability warning, at
    ``diverged_time``, ``diverged_joint``), ``failed`` (the law or a hook raised: ``failure``) or
    ``interrupted`` (Ctrl-C or SIGTERM, at ``interrupted_time``: the log holds the ticks done)."""

    log: Log
    sim_steps: int
    wall_time_s: float  # the loop's own [s]: stepping, the law, the rows (not the blocks sent on)
    diverged: bool = False
    diverged_time: float | None = None
    diverged_joint: str | None = None
    reason: str = ""
    failure: str = ""  # "Type: message" of what raised
    failed_time: float | None = None
    failed_in: str = ""  # "controller" (its own code raised) or "hook"
    interrupted_time: float | None = None  # [s] where Ctrl-C or SIGTERM stopped the loop

    @property
    def status(self) -> str:
        """``ok``, ``diverged``, ``failed`` or ``interrupted``."""
        if self.interrupted_time is not None:
            return "interrupted"
        return "failed" if self.failure else "diverged" if self.diverged else "ok"


@dataclass(frozen=True)
class Plan:
    """How the loop keeps a run's arrays current (made by :meth:`Simulation.bind`)."""

    z_live: np.ndarray  # the live qpos … qvel block (a view), or a buffer the loop fills
    vel_offset: int  # where qvel starts in it
    fill_z: bool  # no shared block: the loop copies qpos, qvel into z_live every tick
    take: bool  # q, dq are buffers filled from z (their indices are not contiguous)
    alias: bool  # the command is a view of data.ctrl: nothing to convert
    ctrl_view: np.ndarray | None  # data.ctrl of the drives, when contiguous
    ctrl_idx: np.ndarray  # data.ctrl index of each drive
    scale: np.ndarray  # command → ctrl (CommandMap.to_ctrl)
    shadow: mujoco.MjData | None  # the plant at the measured state (sensor hooks), else None


@dataclass(frozen=True)
class Binding:
    """A run's arrays and the controller's law on them, exactly as the loop uses them.

    Outside the loop (tests, notebooks): set the plant's state, call ``mj_step1`` (or ``mj_forward``),
    then :meth:`command` of a tick.
    """

    run: Run  # its ``reference`` is the block the law is bound to
    law: Law
    plan: Plan
    refresh: Callable[[int], None] | None  # what the controller sees at tick i, from the live data

    def command(self, i: int) -> np.ndarray:
        """The law's command at tick ``i`` (of the bound block) for the data's current state (a copy):
        the loop's own state refresh (sensor hooks included), then the law."""
        if isinstance(self.law, EngineTable):
            raise TypeError("the law runs inside MuJoCo: its ctrl rows are law.ctrl")
        table = self.run.reference
        if not table.first <= i < table.first + table.rows:
            raise IndexError(
                f"tick {i} is outside the bound block (ticks {table.first} … "
                f"{table.first + table.rows - 1}): Simulation.rebind(binding, block) binds another"
            )
        if self.refresh is not None:
            self.refresh(i)
        self.law(i - table.first)
        return np.array(self.run.command)


class Simulation:
    """Steps a robot under a controller along a trajectory, with the scenario's hooks."""

    def __init__(
        self,
        robot: Robot,
        controller: Controller,
        trajectory: Any,
        *,
        control_period: float,
        duration: float,
        data: mujoco.MjData | None = None,
        hooks: Sequence[Hook] = (),
        block_ticks: int = BLOCK_TICKS,
    ) -> None:
        self.robot = robot
        self.controller = controller
        self.model = robot.model
        self.data = data if data is not None else mujoco.MjData(self.model)
        self.substeps = round(control_period / self.model.opt.timestep)
        self.control_period = self.substeps * self.model.opt.timestep
        self.n_ticks = round(duration / self.control_period)
        self.times = np.arange(self.n_ticks) * self.control_period
        # Blocks of the reference and of the law: a run with hooks (their buffers and the reference
        # they read span the run), a law inside the engine (its ctrl rows, stepped in C) and one whose
        # start is not written for blocks get one.
        whole = bool(hooks) or controller.runs_in_engine() or not controller.blockwise()
        self.block_ticks = max(1, self.n_ticks) if whole else max(1, int(block_ticks))
        # joint reference (for a Cartesian trajectory its 9.6.1 conversion) and task reference
        self.reference = prepare_reference(
            trajectory, robot, self.times, controller.ik_options(), repr(controller.name),
            task=controller.uses_task_reference(), block_ticks=self.block_ticks,
        )  # fmt: skip
        self.reference_metrics = self.reference.metrics  # notes on the conversion (metrics.json)
        # every body's pose in each row of the log (the recording's 3D playback, a live view); without
        # it the log keeps the ee site's body only (the ee columns), and copies a seventh as much
        self.log_bodies = True
        self.q0 = trajectory.initial()
        self.commands = CommandMap.from_drives(robot.drives)
        self.hooks = tuple(hooks)
        for hook in self.hooks:
            hook.bind(self.model, robot.joint_names, robot.dof_adr)
        self._disturbances = tuple(h for h in self.hooks if isinstance(h, Disturbance))
        self._sensors = tuple(h for h in self.hooks if isinstance(h, Sensor))
        self._actuation = tuple(h for h in self.hooks if isinstance(h, Actuation))
        self._monitors = tuple(h for h in self.hooks if isinstance(h, Monitor))
        self._logs_torque = any(h.applies_torque for h in self._disturbances)
        nj = len(robot.joint_names)
        self._dist_now = np.zeros(nj)
        self._dist_acc = np.zeros(nj)
        self._dist_log = np.zeros((self.n_ticks if self._logs_torque else 0, nj))
        self._meas_log = np.zeros((self.n_ticks if self._sensors else 0, 2 * nj))
        self._arena_rows: tuple[tuple[tuple[str, ...], int], ArenaRows] | None = None
        self._roller: Any = None
        self._logged: tuple[ArenaRows, bool, np.ndarray] | None = None  # the run's rows, for log_rows
        self._base = 0  # the tick of the first row in the log buffer (the loop's blocks)

    def reset(self) -> None:
        """Arm at rest at the trajectory's initial configuration."""
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        d.qpos[self.robot.qpos_adr] = self.q0
        mujoco.mj_forward(m, d)

    _WARNINGS = (
        (int(mujoco.mjtWarning.mjWARN_BADQACC), "dof", "bad acceleration"),
        (int(mujoco.mjtWarning.mjWARN_BADQVEL), "dof", "bad velocity"),
        (int(mujoco.mjtWarning.mjWARN_BADQPOS), "qpos", "bad position"),
        (int(mujoco.mjtWarning.mjWARN_BADCTRL), "actuator", "non-finite or huge command"),
    )

    def _unstable(self, d: mujoco.MjData) -> bool:
        w = d.warning
        return bool(w[self._WARNINGS[0][0]].number or w[self._WARNINGS[1][0]].number
                    or w[self._WARNINGS[2][0]].number or w[self._WARNINGS[3][0]].number)  # fmt: skip

    def _diagnose(self, outcome: Outcome, rows: int) -> None:
        """Fill in when, which joint and why the run became unstable after ``rows`` ticks (MuJoCo's
        warning info)."""
        d, robot = self.data, self.robot
        outcome.diverged = True
        # the end of the tick that raised the warning (d.time restarts when MuJoCo resets the data)
        outcome.diverged_time = float(self.times[rows - 1] + self.control_period) if rows else float(d.time)
        joint = robot.joint_names[0]
        for index, kind, text in self._WARNINGS:
            if d.warning[index].number:
                info = int(d.warning[index].lastinfo)
                if kind == "actuator":
                    hits = np.nonzero(robot.actuator_ids == info)[0]
                elif kind == "dof":
                    hits = np.nonzero(robot.dof_adr == info)[0]
                else:
                    hits = np.nonzero(robot.qpos_adr == info)[0]
                if hits.size:
                    joint = robot.joint_names[int(hits[0])]
                outcome.reason = f"MuJoCo warned of a {text} (the simulation is unstable)"
                break
        outcome.diverged_joint = joint

    def _disturb(self, d: mujoco.MjData) -> None:
        """Every disturbance acts for the physics step from ``d.time``; their torque is summed for the log."""
        d.qfrc_applied[:] = 0.0
        for dist in self._disturbances:
            dist.apply(d.time, d)
        if self._logs_torque:
            np.take(d.qfrc_applied, self.robot.dof_adr, out=self._dist_now, mode="clip")
            self._dist_acc += self._dist_now

    def extra_columns(self, rows: int) -> dict[str, np.ndarray]:
        """Time-series columns of the hooks: ``disturbance/<joint>`` (applied torque, mean over each
        control period [N·m]), ``q_meas/<joint>``, ``dq_meas/<joint>`` (what the controller saw)
        and each hook's own ``columns(rows)``."""
        names = self.robot.joint_names
        cols: dict[str, np.ndarray] = {}
        if self._logs_torque:
            cols.update({f"disturbance/{n}": self._dist_log[:rows, j] for j, n in enumerate(names)})
        if self._sensors:
            nj = len(names)
            cols.update({f"q_meas/{n}": self._meas_log[:rows, j] for j, n in enumerate(names)})
            cols.update({f"dq_meas/{n}": self._meas_log[:rows, nj + j] for j, n in enumerate(names)})
        for hook in self.hooks:
            cols.update(hook.columns(rows))
        return cols

    def extra_metrics(self, rows: int) -> dict[str, Any]:
        """The hooks' metrics (e.g. the Lyapunov monitor's)."""
        out: dict[str, Any] = {}
        for hook in self.hooks:
            out.update(hook.metrics(rows))
        return out

    def run(
        self,
        progress: Callable[[float], None] | None = None,
        *,
        log: bool = True,
        watch: Callable[[int], None] | None = None,
        sink: LogSink | None = None,
    ) -> Outcome:
        """Run to the end, until divergence or until the law raises; return the log and how it ended.

        ``progress`` gets the fraction done and ``watch`` the ticks done, after every chunk of about
        1/200 of the run (a live view reads them with :meth:`log_rows`). The log goes to ``sink`` in
        blocks of at most :data:`~trackctl.sim.log.BLOCK_TICKS` ticks as the run goes (default
        :class:`~trackctl.sim.log.Collect`: the whole log); the outcome holds ``sink.log()``.
        ``log=False`` skips the logging (the outcome's log then has no rows): only for measuring what
        logging costs (``trackctl bench``).

        While it runs, MuJoCo's warning handler (one for the whole process) is this run's: a run finds
        a divergence at its tick through it, and at the end of a chunk of ticks otherwise (a law that
        sets its own handler; runs in several threads of one process, whose warnings reach whichever
        handler was set last). Run simulations side by side in processes, as the sweeps do.
        """
        self.reset()
        # MuJoCo's default warning handler prints and appends to ./MUJOCO_LOG.TXT; collect
        # the messages instead and report them with the outcome.
        warnings: list[str] = []
        previous_handler = mujoco.get_mju_user_warning()
        mujoco.set_mju_user_warning(warnings.append)
        try:
            outcome = self._loop(progress, log, watch, sink if sink is not None else Collect(), warnings)
        finally:
            mujoco.set_mju_user_warning(previous_handler)
        if warnings and outcome.diverged:
            outcome.reason += f" — MuJoCo: {warnings[0]}"
        return outcome

    # ------------------------------------------------------------------ binding the run

    def bind(self, table: ReferenceTable | None = None) -> Binding:
        """Start a run: the hooks bound and given their per-run buffers, the run's arrays
        (:class:`~trackctl.controller.Run`), the controller's law on them (its ``reset``, then ``start``
        on the first block of the reference, or on ``table``) and how the loop keeps them current. What
        :meth:`run` uses, and what tests and notebooks call."""
        m, d, robot = self.model, self.data, self.robot
        q_ref = self.reference.table(0).q if self.hooks else np.zeros((0, len(robot.joint_names)))
        info = RunInfo(self.n_ticks, self.control_period, float(m.opt.timestep), q_ref)
        for hook in self.hooks:  # once per run: a hook's state never carries over to the next run
            hook.bind(m, robot.joint_names, robot.dof_adr)
            hook.begin(info)
        self._dist_acc[:] = 0.0
        nj = len(robot.joint_names)
        qadr, vadr = np.asarray(robot.qpos_adr), np.asarray(robot.dof_adr)
        view = arena_view(d, "qpos", "qvel")
        if view is not None:
            z_live, vel_offset = view
            fill_z = False
        else:  # no shared block: the loop copies qpos, qvel into a buffer of the same layout
            z_live, vel_offset = np.zeros(m.nq + m.nv), m.nq
            fill_z = True
        q_index, dq_index = qadr.copy(), vel_offset + vadr
        sensed = bool(self._sensors)
        z = z_live.copy() if sensed else z_live

        def part(index: np.ndarray) -> tuple[np.ndarray, bool]:
            a = int(index[0]) if len(index) else 0
            if np.array_equal(index, np.arange(a, a + len(index))):
                return z[a : a + len(index)], False
            return np.zeros(len(index)), True  # filled by np.take each tick

        q, take_q = part(q_index)
        dq, take_dq = part(dq_index)
        # the command goes straight into data.ctrl when nothing needs it on the way
        aid = np.asarray(robot.actuator_ids)
        ctrl_idx = np.asarray(m.actuator_ctrladr[aid])
        c0 = int(ctrl_idx[0]) if nj else 0
        contiguous = bool(np.array_equal(ctrl_idx, np.arange(c0, c0 + nj))) and bool(
            np.all(m.actuator_ctrlnum[aid] == 1)
        )
        scale = self.commands.to_ctrl
        alias = contiguous and bool(np.all(scale == 1.0)) and not self._actuation and not self._monitors
        command = d.ctrl[c0 : c0 + nj] if alias else np.zeros(nj)
        if not sensed and not fill_z:
            z_live.flags.writeable = False  # the live state: laws read it, nobody writes it
            if not (take_q or take_dq):
                q.flags.writeable = False
                dq.flags.writeable = False
        shadow = mujoco.MjData(m) if sensed else None
        block = table if table is not None else self.reference.table(0)
        run = Run(m, shadow if shadow is not None else d, block, z, q_index, dq_index, q, dq, command)
        plan = Plan(
            z_live, vel_offset, fill_z, take_q or take_dq, alias,
            d.ctrl[c0 : c0 + nj] if contiguous else None, ctrl_idx, scale, shadow,
        )  # fmt: skip
        refresh = self._refresh(run, plan)
        self.controller.reset()
        law = self.controller.start(run)
        if (
            isinstance(law, EngineTable)
            and self.controller.blockwise()
            and not self.controller.runs_in_engine()
        ):
            raise ConfigError(  # (one that is not blockwise gets the whole run: its table fits)
                "controller.type",
                f"{type(self.controller).__qualname__}.start returned an EngineTable, which needs the "
                "whole run: a law inside the engine declares runs_in_engine() -> True",
            )
        if isinstance(law, EngineTable):
            hooks = [h.kind for h in (*self._sensors, *self._actuation, *self._monitors)]
            if hooks:
                raise ConfigError(
                    "controller.engine",
                    "a controller running inside the engine sees the true state and acts at once: it "
                    f"cannot be combined with these hooks of the scenario: {', '.join(dict.fromkeys(hooks))}",
                )
            if law.ctrl.shape != (self.n_ticks, m.nu):
                raise ValueError(
                    f"EngineTable.ctrl must have shape ({self.n_ticks}, {m.nu}), got {law.ctrl.shape}"
                )
        return Binding(run, law, plan, refresh)

    def rebind(self, bound: Binding, block: int) -> Binding:
        """The same run's law on block ``block`` of the reference (the controller's ``start`` on it; its
        per-run state goes on): what the loop does when the run enters that block."""
        run = dataclasses.replace(bound.run, reference=self.reference.table(block))
        return Binding(run, self.controller.start(run), bound.plan, bound.refresh)

    def _refresh(self, run: Run, plan: Plan) -> Callable[[int], None] | None:
        """What the controller sees at tick ``i``, from the live data: z (when it is no view of the data),
        the sensors' changes and the plant at the measured state; None when the views are all of it."""
        m, d = self.model, self.data
        nj = len(self.robot.joint_names)
        z, z_live, q, dq = run.z, plan.z_live, run.q, run.dq
        q_index, dq_index, take, nq, vel = run.q_index, run.dq_index, plan.take, m.nq, plan.vel_offset
        sensors, meas_log, shadow, fill_z = self._sensors, self._meas_log, plan.shadow, plan.fill_z
        if not (fill_z or take or sensors):
            return None

        def refresh(i: int) -> None:
            if fill_z:
                z_live[:nq] = d.qpos
                z_live[vel:] = d.qvel
            if sensors:
                np.copyto(z, z_live)
                if take:
                    np.take(z, q_index, out=q, mode="clip")
                    np.take(z, dq_index, out=dq, mode="clip")
                for sensor in sensors:
                    sensor.measure(i, q, dq)
                if take:
                    z[q_index] = q
                    z[dq_index] = dq
                meas_log[i, :nj] = q
                meas_log[i, nj:] = dq
                if shadow is not None:  # the plant at what the sensors report
                    shadow.time = d.time
                    shadow.qpos[:] = d.qpos
                    shadow.qvel[:] = d.qvel
                    shadow.act[:] = d.act
                    shadow.qpos[q_index] = q
                    shadow.qvel[dq_index - vel] = dq
                    mujoco.mj_fwdPosition(m, shadow)
                    mujoco.mj_fwdVelocity(m, shadow)
            elif take:
                np.take(z, q_index, out=q, mode="clip")
                np.take(z, dq_index, out=dq, mode="clip")

        return refresh

    # ------------------------------------------------------------------ the loop

    def _warning_probe(self) -> tuple[Any, bytes]:
        """An object whose ``raw`` bytes change when one of the divergence warnings is raised."""
        d = self.data
        indices = sorted(index for index, _, _ in self._WARNINGS)
        number, lastinfo = d.warning.number, d.warning.lastinfo
        first, count = indices[0], len(indices)
        for index in indices:  # lastinfo means nothing without a count: clear it so zero bytes = none
            if not number[index]:
                lastinfo[index] = 0
        adjacent = indices == list(range(first, first + count))
        if adjacent and number.strides == (8,) and number.ctypes.data == lastinfo.ctypes.data + 4:
            probe = (ctypes.c_char * (8 * count)).from_address(lastinfo.ctypes.data + 8 * first)
            return probe, bytes(8 * count)

        class _Numbers:  # fallback: the counts themselves (a copy per tick)
            @property
            def raw(self) -> bytes:
                return bytes(number[indices].tobytes())

        return _Numbers(), bytes(np.zeros(count, dtype=number.dtype).tobytes())

    def _stages(self, bound: Binding, logging_more: Sequence[tuple[np.ndarray, np.ndarray]],
                copy_force: bool, force_rows: np.ndarray) -> tuple[Any, Any, Any, Any]:  # fmt: skip
        """The optional parts of a tick, composed once: before the law, after it (hooks; the command to
        ``ctrl``), after ``mj_step2``."""
        m, d, run, plan = self.model, self.data, bound.run, bound.plan
        substeps = self.substeps
        disturb = self._disturb if self._disturbances else None
        engine = isinstance(bound.law, EngineTable)
        refresh = bound.refresh
        pre: Callable[[int], None] | None = refresh
        post = hold = None
        if disturb is not None:

            def sense_and_disturb(i: int) -> None:
                if refresh is not None:
                    refresh(i)
                disturb(d)

            pre = sense_and_disturb

        convert = not engine and not plan.alias
        actuation, monitors, command = self._actuation, self._monitors, run.command
        ctrl_full, ctrl_view, ctrl_idx, scale = d.ctrl, plan.ctrl_view, plan.ctrl_idx, plan.scale
        to_ctrl: Callable[[], Any] | None = None  # the command as the dcmotors' ctrl
        if convert and ctrl_view is not None:
            to_ctrl = partial(np.multiply, command, scale, ctrl_view)  # C-level: no Python frame a tick
        elif convert:

            def to_ctrl() -> None:
                ctrl_full[ctrl_idx] = command * scale

        if actuation or monitors or logging_more:
            convert_in_post = to_ctrl

            def post(i: int, row: int) -> None:  # row: the tick's row of the log buffer
                for hook in actuation:  # e.g. a control delay
                    hook.transmit(i, command)
                for monitor in monitors:
                    monitor.record(i, d)
                if convert_in_post is not None:
                    convert_in_post()
                for buf, span in logging_more:
                    buf[row] = span

            to_ctrl = None

        force, logs_torque = d.actuator_force, self._logs_torque
        dist_acc, dist_log, step, step1, step2 = (
            self._dist_acc,
            self._dist_log,
            mujoco.mj_step,
            mujoco.mj_step1,
            mujoco.mj_step2,
        )
        if copy_force or substeps > 1 or logs_torque:

            def hold(i: int, row: int) -> None:
                if copy_force:
                    force_rows[row] = force
                for _ in range(substeps - 1):  # zero-order hold of the command
                    if disturb is None:
                        step(m, d)
                    else:
                        step1(m, d)
                        disturb(d)
                        step2(m, d)
                if logs_torque:  # mean applied disturbance torque over this control period
                    np.multiply(dist_acc, 1.0 / substeps, out=dist_log[i])
                    dist_acc[:] = 0.0

        return pre, post, to_ctrl, hold

    def _signals(
        self, arena: ArenaRows, first: int, count: int, sensed: bool, force_rows: np.ndarray, stride: int = 1
    ) -> dict[str, np.ndarray]:
        """The logged MjData arrays of ticks ``first`` … ``first + count``, every ``stride``-th
        (:meth:`_log`'s ``signals``)."""
        robot = self.robot

        def rows(name: str, lag: int = 0) -> np.ndarray:
            return arena.field(name, count, first + lag, copy=name in ("qpos", "xpos", "xquat"))

        signals = {name: rows(name) for name in ("qpos", "qvel", "ctrl", "act")}
        signals["force"] = (
            rows("sensordata", 1)[:, robot.force_sensors]
            if sensed else force_rows[first : first + count, np.asarray(robot.actuator_ids)]
        )  # fmt: skip
        if self.log_bodies:
            signals.update(self._poses(rows("xpos"), rows("xquat")))
        elif robot.ee_site >= 0:  # the ee site's body alone, out of views of every body's rows
            nbody = self.model.nbody
            xpos = arena.field("xpos", count, first, copy=False).reshape(count, nbody, 3)
            xquat = arena.field("xquat", count, first, copy=False).reshape(count, nbody, 4)
            signals.update(self._poses(xpos, xquat, views=True))
        if stride > 1:
            signals = {k: np.ascontiguousarray(v[::stride]) for k, v in signals.items()}
        return signals

    def initial_log(self) -> Log:
        """The log of one tick at the initial state, before any step (what a live view shows first)."""
        self.reset()
        d, robot = self.data, self.robot
        signals: dict[str, np.ndarray] = {
            "qpos": np.array(d.qpos).reshape(1, -1), "qvel": np.array(d.qvel).reshape(1, -1),
            "ctrl": np.array(d.ctrl).reshape(1, -1), "act": np.array(d.act).reshape(1, -1),
            "force": np.zeros((1, len(robot.joint_names))),
        }  # fmt: skip
        signals.update(self._poses(np.array(d.xpos).reshape(1, -1, 3), np.array(d.xquat).reshape(1, -1, 4)))
        return self._log(1, signals)

    def _poses(self, xpos: np.ndarray, xquat: np.ndarray, *, views: bool = False) -> dict[str, np.ndarray]:
        """The pose signals of the log from every body's (rows, nbody, 3) and (rows, nbody, 4): those
        arrays when the bodies are logged, and the ee site's body's (``ee_xpos``, ``ee_xquat``; copied
        when ``views``: the arrays are views of a buffer that is written again)."""
        out = {"xpos": xpos, "xquat": xquat} if self.log_bodies else {}
        if self.robot.ee_site >= 0:
            body = int(self.model.site_bodyid[self.robot.ee_site])
            pos, quat = xpos[:, body], xquat[:, body]
            out["ee_xpos"], out["ee_xquat"] = (pos.copy(), quat.copy()) if views else (pos, quat)
        return out

    def log_rows(self, first: int, last: int, stride: int = 1) -> Log:
        """The log of ticks ``first`` … ``last`` (every ``stride``-th) while the run goes on (a ``watch``
        callback of :meth:`run` reads the ticks done so far; a tick's drive torque arrives with the next)."""
        if self._logged is None:
            raise RuntimeError("log_rows: no logged run in progress")
        arena, sensed, force_rows = self._logged
        base = self._base  # the tick of the buffer's first row: older ticks went to the sink
        if first < base:
            first += -(-(base - first) // stride) * stride  # on the same grid
        first, last = first - base, max(last - base, first - base)
        signals = self._signals(arena, first, last - first, sensed, force_rows, stride)
        return self._log(len(signals["qpos"]), signals, first + base, stride)

    def _loop(
        self,
        progress: Callable[[float], None] | None,
        logging: bool,
        watch: Callable[[int], None] | None,
        sink: LogSink,
        warned: list[str],
    ) -> Outcome:
        """The ticks of a run (module docstring); ``warned``: the messages MuJoCo's warning handler has
        received during the run (non-empty once any warning was raised)."""
        m, d, robot = self.model, self.data, self.robot
        rows, substeps = self.n_ticks, self.substeps
        try:
            bound = self.bind()
        except ConfigError:
            raise
        except Exception as exc:  # the controller's start (a plug-in's own code) raised: nothing ran
            empty = self._log(0, None)
            if logging:
                sink.add(empty, 0)
                empty = sink.log()
            failed = Outcome(empty, 0, 0.0, failure=_one_line(exc), failed_time=0.0)
            failed.failed_in = self._culprit(exc)
            return failed
        tick: Callable[[int], None]  # the law of the current block, on its rows
        if isinstance(bound.law, EngineTable):
            if not self.hooks:
                outcome = self._rollout(bound.law.ctrl, progress, logging)
                if outcome is not None:
                    if logging:  # stepped in C, logged whole: one block
                        sink.add(outcome.log, 0)
                        outcome.log = sink.log()
                    return outcome
            table_rows, ctrl_full = list(bound.law.ctrl), d.ctrl

            def tick(i: int) -> None:  # the engine's law stepped here: its row of ctrl
                ctrl_full[:] = table_rows[i]

        else:
            tick = bound.law

        # --- logging: one row per tick of the data's block qpos … xquat (one span, or a few).
        # The drives' torque comes with the block through their actuatorfrc sensors, a tick late
        # (mj_step2 computes it): one copy per tick. With several steps per tick the sensor holds
        # the last step's torque, not the first's: then actuator_force is copied after mj_step2.
        sensed = robot.force_sensors is not None and substeps == 1
        logs_poses = self.log_bodies or robot.ee_site >= 0  # every body's, or the ee site's body's
        names = ["qpos", "qvel", "ctrl", "act"] + (["xpos", "xquat"] if logs_poses else [])
        # The rows go to the sink in blocks of ticks (those of the reference's blocks, shifted by one:
        # a tick's drive torque comes with the next row): the buffer holds one block and a chunk.
        ref_block = self.block_ticks  # the law is bound again at every multiple of this
        log_block = min(ref_block, BLOCK_TICKS)
        # chunks: where progress is reported, and where a block may end; with nobody to report to,
        # fewer chunk boundaries (each costs ~1 µs of bookkeeping)
        reported = progress is not None or watch is not None
        chunk = min(max(1, rows // 200) if reported else QUIET_CHUNK, log_block)
        capacity = min(rows, log_block) + chunk + 1
        arena = self._arena(names + (["sensordata"] if sensed else []), capacity if logging else 0)
        pairs = arena.pairs if logging else []
        one_span = len(pairs) == 1
        buf0, span0 = pairs[0] if one_span else (np.zeros((1, 1)), np.zeros(1))
        copy_force = logging and not sensed
        force_rows = np.zeros((capacity if copy_force else 0, m.nactuator))
        pre, post, to_ctrl, hold = self._stages(bound, [] if one_span else pairs, copy_force, force_rows)
        probe, clear = self._warning_probe()
        # the counters are tested every tick once MuJoCo has warned (its handler appends to ``warned``),
        # or from the start if they moved before the loop
        alarm: list[Any] = warned if probe.raw == clear else ["a warning before the loop"]
        step1, step2 = mujoco.mj_step1, mujoco.mj_step2
        self._logged = (arena, sensed, force_rows) if logging else None  # log_rows reads them meanwhile
        base = self._base = 0  # the tick of the buffer's first row

        aside = [0.0]  # [s] spent on the blocks (deriving, the sink): not the loop's time

        def emit(count: int) -> None:  # the buffer's first ``count`` rows, ticks base …, to the sink
            began = time.perf_counter()
            block = self._log(count, self._signals(arena, 0, count, sensed, force_rows), base)
            try:
                sink.add(block, base)
            except Exception as exc:  # the run's (e.g. a full disk), not the law's: it ends the run
                raise _SinkFailed(exc) from exc
            aside[0] += time.perf_counter() - began

        def shift(keep: int) -> None:  # the buffer's rows from ``keep`` on start it again
            nonlocal base
            for buf, _ in pairs:
                buf[0] = buf[keep]
            if copy_force:
                force_rows[0] = force_rows[keep]
            base = self._base = base + keep

        done, i = 0, 0
        diverged = interrupted = stepping = False  # stepping: in the ticks (tick i is not done)
        late = False  # the divergence was found at a chunk's end, not at its tick
        failure, culprit = "", ""
        offset = 0  # the tick of the law's row 0 (its block's first)
        start = time.perf_counter()
        try:
            first = 0
            while first < rows:
                if first and first % ref_block == 0:  # the next block of the reference: the law on it
                    began = time.perf_counter()
                    bound = self.rebind(bound, first // ref_block)
                    tick = bound.law  # type: ignore[assignment]
                    offset = first
                    aside[0] += time.perf_counter() - began
                last = min(rows, first + chunk, (first // ref_block + 1) * ref_block)
                stepping = True
                for i in range(first, last):
                    step1(m, d)
                    if pre is not None:
                        pre(i)
                    tick(i - offset)
                    if post is not None:
                        post(i, i - base)
                    if to_ctrl is not None:
                        to_ctrl()
                    if one_span:
                        buf0[i - base] = span0
                    step2(m, d)
                    if hold is not None:
                        hold(i, i - base)
                    if alarm and probe.raw != clear:
                        diverged = True
                        done = i + 1
                        break
                stepping = False
                if diverged:
                    break
                if probe.raw != clear:  # a warning that reached another handler: found at the chunk's end
                    diverged = late = True
                    done = last
                    break
                done = last
                if progress is not None:
                    progress(last / rows)
                if watch is not None:
                    watch(last)
                if logging and last - base >= max(log_block, 2) and last < rows:
                    # a block is full: all but the last tick (whose drive torque comes with the next
                    # row) to the sink; that tick's row starts the buffer again
                    with _interrupts_held() as held:  # the block reaches the sink whole or not at all
                        emit(last - 1 - base)
                        shift(last - 1 - base)
                    if held:
                        raise KeyboardInterrupt
                first = last
        except _SinkFailed as failed:
            self._logged = None
            raise failed.error from None
        except KeyboardInterrupt:  # Ctrl-C (or SIGTERM, which the CLI turns into it): keep what was done
            done, interrupted = i if stepping else done, True
            self._dist_acc[:] = 0.0
        except Exception as exc:  # the law (a plug-in's own code) or a hook raised: the run ends here
            done = i if stepping else done  # (a block's start that raised: every tick before it ran)
            failure, culprit = _one_line(exc), self._culprit(exc)
            self._dist_acc[:] = 0.0
        if logging and sensed:  # what arrives a tick late: the last tick's torque
            arena.store("sensordata", done - base)
        self._logged = None
        wall = time.perf_counter() - start - aside[0]  # the loop's own: stepping, the law, logging rows
        if logging:
            with _interrupts_held() as held:
                emit(done - base)
            interrupted = interrupted or bool(held)  # the run's end: it stops here all the same
        outcome = Outcome(sink.log() if logging else self._log(0, None), done * substeps, wall)
        if interrupted:
            outcome.interrupted_time = float(self.times[done]) if done < rows else float(d.time)
        elif failure:
            outcome.failure, outcome.failed_in = failure, culprit
            outcome.failed_time = float(self.times[done]) if done < rows else float(d.time)
        elif diverged:
            self._diagnose(outcome, done)
            if late:
                outcome.reason += (
                    " (found at the end of a chunk of ticks: the warning did not reach this run's MuJoCo "
                    "warning handler, so it was raised at this time or earlier)"
                )
        return outcome

    def _culprit(self, exc: BaseException) -> str:
        """``controller`` if the exception was raised in the controller's own code, else ``hook``."""
        files = {
            inspect.getsourcefile(cls)
            for cls in type(self.controller).__mro__
            if cls.__module__ != "builtins"
        }
        frames = traceback.extract_tb(exc.__traceback__)
        return "controller" if any(f.filename in files for f in frames) else "hook"

    def _arena(self, names: list[str], rows: int) -> ArenaRows:
        """Row buffers for this run (reused from the previous run when they fit: no new pages)."""
        cached = self._arena_rows
        if cached is not None and cached[0] == (tuple(names), rows):
            arena: ArenaRows = cached[1]
            return arena
        arena = ArenaRows(self.data, names, rows)
        self._arena_rows = ((tuple(names), rows), arena)
        return arena

    def _log(
        self, rows: int, signals: Mapping[str, np.ndarray] | None, first: int = 0, stride: int = 1
    ) -> Log:
        """The time series of ``rows`` ticks from ``first`` on (every ``stride``-th) from the logged rows
        (vectorised).

        ``signals`` (None: logging was off): ``qpos``, ``qvel``, ``ctrl``, ``act`` of each tick,
        ``force`` (rows, n), the drives' motor torque K·i over the tick's first step; when the body poses
        are logged, ``xpos`` (rows, nbody, 3), ``xquat`` (rows, nbody, 4); and the pose of the ee site's
        body, ``ee_xpos`` (rows, 3), ``ee_xquat`` (rows, 4).
        """
        m, robot = self.model, self.robot
        nj = len(robot.joint_names)
        aid = np.asarray(robot.actuator_ids)
        ee = robot.ee_site
        if signals is None:
            zeros, ref = np.zeros((rows, nj)), self.reference.rows(0, rows)
            return Log(
                self.times[:rows], zeros, zeros, ref.q, ref.dq, ref.ddq, zeros, zeros, zeros,
                zeros, np.zeros((rows, m.nq)), None, rows,
            ).truncate()  # fmt: skip
        qpos, qvel, force = signals["qpos"], signals["qvel"], signals["force"]
        voltage, unclipped, motor_torque = drive_signals(m, aid, signals["ctrl"], qpos, qvel, signals["act"])
        gear = np.array([dr.gear for dr in robot.drives])
        k = np.array([dr.k for dr in robot.drives])
        torque_mode = np.array([dr.mode == "torque" for dr in robot.drives])
        # the command as the controller gave it: joint torque (torque drives) or voltage
        command = np.where(torque_mode, gear * motor_torque, unclipped)
        body_xpos, body_xquat = signals.get("xpos"), signals.get("xquat")
        ee_body_pos, ee_body_quat = signals.get("ee_xpos"), signals.get("ee_xquat")
        ee_pos = ee_quat = None
        if ee_body_pos is not None and ee_body_quat is not None and ee >= 0:
            ee_pos, ee_quat = site_pose(m, ee, ee_body_pos, ee_body_quat)
        ref = self.reference.rows(first, rows, stride)  # copies
        ee_des = ee_quat_des = None
        if ref.x is not None and ref.quat is not None:
            ee_des, ee_quat_des = ref.x, ref.quat
        elif ee >= 0:  # X_d = kin(q_d) of the logged rows only
            ee_des, ee_quat_des = site_path(m, ee, robot.qpos_adr, ref.q)
        return Log(
            time=self.times[first : first + rows * stride : stride].copy(),
            q=np.ascontiguousarray(qpos[:, robot.qpos_adr]), dq=np.ascontiguousarray(qvel[:, robot.dof_adr]),
            q_des=ref.q, dq_des=ref.dq, ddq_des=ref.ddq,
            torque=force * gear, voltage=voltage, current=force / k, command=command,
            qpos=np.ascontiguousarray(qpos), ee=ee_pos, rows=rows, ee_quat=ee_quat,
            ee_des=ee_des, ee_quat_des=ee_quat_des,
            body_xpos=body_xpos, body_xquat=body_xquat,
        ).truncate()  # fmt: skip

    # ------------------------------------------------------------------ the engine loop

    def _rollout(
        self, table: np.ndarray, progress: Callable[[float], None] | None, logging: bool
    ) -> Outcome | None:
        """A controller inside the engine: its ``ctrl`` table stepped by MuJoCo's ``rollout``.

        The loop runs in C, in chunks (progress, instability); the state and sensor data of
        every step are recorded by MuJoCo (the pose and force sensors give the body poses and
        the drives' torque at each step's state). None when the model lacks the pose sensors.
        """
        from mujoco import rollout

        m, d, robot = self.model, self.data, self.robot
        poses = robot.pose_sensors
        if robot.force_sensors is None or (poses is None and (self.log_bodies or robot.ee_site >= 0)):
            return None
        rows, substeps = self.n_ticks, self.substeps
        spec = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)
        size = mujoco.mj_stateSize(m, spec)
        steps = rows * substeps
        states = np.zeros((steps + 1, size))  # row j: the state before step j
        sensors = np.zeros((steps, m.nsensordata))  # row j: the sensors of step j (its state, its torque)
        mujoco.mj_getState(m, d, states[0], spec)
        probe, clear = self._warning_probe()
        chunk = max(512, -(-rows // 20))  # ticks per rollout call (progress reports)
        if self._roller is None:
            self._roller = rollout.Rollout(nthread=0)  # no thread pool: this process steps it
        done, diverged = 0, False
        start = time.perf_counter()
        for first in range(0, rows, chunk):
            last = min(rows, first + chunk)
            controls = table[first:last] if substeps == 1 else np.repeat(table[first:last], substeps, axis=0)
            a, b = first * substeps, last * substeps
            warm = np.array(d.qacc_warmstart)
            self._roller.rollout(
                m, d, states[a], controls[None], initial_warmstart=warm[None],
                state=states[None, a + 1 : b + 1], sensordata=sensors[None, a:b],
            )  # fmt: skip
            if probe.raw != clear:  # find the tick: step it again one by one
                done = self._replay(table, states, sensors, first, last, warm, probe, clear)
                diverged = True
                break
            done = last
            if progress is not None:
                progress(last / rows)
        signals = None
        if logging:
            tick_states = states[: done * substeps : substeps]  # views: the state at each tick
            data = sensors[: done * substeps : substeps]  # the sensors of each tick's first step
            nq, nv, na = m.nq, m.nv, m.na
            signals = {
                "qpos": tick_states[:, 1 : 1 + nq], "qvel": tick_states[:, 1 + nq : 1 + nq + nv],
                "act": tick_states[:, 1 + nq + nv : 1 + nq + nv + na], "ctrl": table[:done],
                "force": data[:, robot.force_sensors],
            }  # fmt: skip
            if poses is not None:
                xpos = np.zeros((done, m.nbody, 3))
                xquat = np.zeros((done, m.nbody, 4))
                xquat[:, 0, 0] = 1.0  # the world
                xpos[:, 1:] = data[:, (poses[1:, 0, None] + np.arange(3)).ravel()].reshape(done, -1, 3)
                xquat[:, 1:] = data[:, (poses[1:, 1, None] + np.arange(4)).ravel()].reshape(done, -1, 4)
                signals.update(self._poses(xpos, xquat))
        outcome = Outcome(self._log(done, signals), done * substeps, time.perf_counter() - start)
        if diverged:
            self._diagnose(outcome, done)
        return outcome

    def _replay(
        self, table: np.ndarray, states: np.ndarray, sensors: np.ndarray, first: int, last: int,
        warm: np.ndarray, probe: Any, clear: bytes,
    ) -> int:  # fmt: skip
        """Step ticks ``first`` … ``last`` again from the recorded state, one by one; return the
        number of ticks up to and including the one that raised a warning."""
        m, d, substeps = self.model, self.data, self.substeps
        spec = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)
        d.warning.number[:] = 0
        d.warning.lastinfo[:] = 0
        mujoco.mj_setState(m, d, states[first * substeps], spec)
        d.qacc_warmstart[:] = warm
        for i in range(first, last):
            d.ctrl[:] = table[i]
            for k in range(substeps):
                j = i * substeps + k
                mujoco.mj_step(m, d)
                sensors[j] = d.sensordata
                mujoco.mj_getState(m, d, states[j + 1], spec)
            if probe.raw != clear:
                return i + 1
        return last


@contextmanager
def _interrupts_held() -> Iterator[list[int]]:
    """Ctrl-C and SIGTERM held while the body runs (in the main thread): the signals that came are in
    the list it gives, for the caller to act on after. A block is then sent to the sink whole or not at
    all (an interrupt inside a parquet row group would leave half of it, and the rest sent again)."""
    held: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield held
        return
    previous = {s: signal.signal(s, lambda signum, _frame: held.append(signum)) for s in _HELD_SIGNALS}
    try:
        yield held
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler if handler is not None else signal.SIG_DFL)


_HELD_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class _SinkFailed(Exception):
    """The log's sink raised (the run's files: a full disk): it ends the run as an error, not as the law's
    failure."""

    def __init__(self, error: Exception) -> None:
        super().__init__(str(error))
        self.error = error


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0] if text else ''}".rstrip(": ")
