"""The loop: the controller sees the state at t, zero-order hold, user controllers by import path."""

from __future__ import annotations

import textwrap

import mujoco
import numpy as np
import pytest
from conftest import BLOWUP

from trackctl import run_scenario
from trackctl.errors import ConfigError
from trackctl.run import build_simulation
from trackctl.scenario.schema import load_scenario
from trackctl.sim.arena import ArenaRows, arena_view

UR5_QUINTIC = {
    "type": "quintic",
    "waypoints": ["home", [0.6, -1.2, 1.2, -1.9, -1.3, 0.5]],
    "times": [0.0, 0.2],
}


def joint_rig(controller: dict) -> dict:
    return {
        "robot": {"model": "ur5"},
        "sim": {"timestep": 0.0005, "control_period": 0.0005, "duration": 0.1},
        "trajectory": UR5_QUINTIC,
        "controller": controller,
    }


RECORDER = textwrap.dedent("""
    from dataclasses import dataclass

    from trackctl.controller import Controller


    class Recorder(Controller):
        name = "recorder"
        calls = []

        @dataclass(frozen=True)
        class Params:
            value: float = 0.0

        def __init__(self, params, plant):
            super().__init__(params, plant)
            Recorder.calls.clear()

        def update(self, state, ref, out):
            d = state.data
            # kinematics of this instant: the ee site must belong to the state the controller sees
            site = d.site_xpos[self.plant.ee_site].copy()
            Recorder.calls.append((state.t, d.time, state.q.copy(), ref.q.copy(), site))
            out[:] = self.params.value
""")


@pytest.fixture
def recorder(tmp_path, monkeypatch):
    (tmp_path / "user_ctrl.py").write_text(RECORDER)
    monkeypatch.syspath_prepend(str(tmp_path))
    import importlib

    import user_ctrl

    importlib.reload(user_ctrl)
    return user_ctrl.Recorder


def scenario(substeps: int = 5) -> dict:
    return {
        "robot": {"model": "planar2"},
        "sim": {"timestep": 0.001, "control_period": 0.001 * substeps, "duration": 0.2},
        "trajectory": {"type": "sine", "centre": 0.0, "amplitude": 0.2, "frequency": 2.0},
        "controller": {"type": "user_ctrl:Recorder", "value": 1.5},
        "output": {"rerun": False},
    }


def test_user_controller_sees_state_at_t_with_zero_order_hold(recorder):
    result = run_scenario(scenario(substeps=5))
    calls = recorder.calls
    assert len(calls) == 40  # 0.2 s / 5 ms
    times = np.array([c[0] for c in calls])
    np.testing.assert_allclose(times, np.arange(40) * 0.005, atol=1e-12)
    np.testing.assert_allclose([c[1] for c in calls], times, atol=1e-12)
    # the logged q is what the controller saw; the reference is the trajectory at t
    np.testing.assert_allclose(np.array([c[2] for c in calls])[:, 0], result.timeseries["q/shoulder"])
    np.testing.assert_allclose(
        np.array([c[3] for c in calls])[:, 0], 0.2 * np.sin(4 * np.pi * times), atol=1e-12
    )
    # site pose at the call matches forward kinematics of the measured q (not the previous step)
    l1, l2 = 0.5, 0.4
    q = np.array([c[2] for c in calls])
    x = l1 * np.cos(q[:, 0]) + l2 * np.cos(q[:, 0] + q[:, 1])
    np.testing.assert_allclose(np.array([c[4] for c in calls])[:, 0], x, atol=1e-12)
    # held command: every voltage sample is the commanded 1.5 V
    np.testing.assert_allclose(result.timeseries["voltage/shoulder"], 1.5)


def test_voltage_limit_clamps_the_terminal_voltage(recorder):
    raw = scenario()
    raw["controller"]["value"] = 100.0
    result = run_scenario(raw)  # planar2 drives: 24 V supply
    np.testing.assert_allclose(result.timeseries["voltage/shoulder"], 24.0)
    assert result.metrics["saturated_fraction"] == 1.0


def test_bad_import_paths_are_config_errors():
    raw = scenario()
    for target, message in (
        ("nosuchmod:X", "no module 'nosuchmod' to import"),
        ("trackctl.sim.loop:Nope", "no class 'Nope' there"),
    ):
        raw["controller"] = {"type": target}
        with pytest.raises(ConfigError, match=message):
            run_scenario(raw)


def test_current_from_the_motor_equation():
    # stateless dcmotor: i = (U − k_b ω_m)/R_a, joint torque = gear·k_a·i
    raw = {
        "robot": {"model": "single_joint"},
        "drives": {"default": {"resistance": 2.0, "torque_constant": 0.3}},
        "sim": {"duration": 0.3},
        "trajectory": {"type": "step", "from": 0.0, "to": 0.5},
        "controller": {"type": "pd", "kp": 1.0, "kv": 0.0},
        "output": {"rerun": False},
    }
    ts = run_scenario(raw).timeseries
    omega_m = 40 * ts["dq/joint"]
    np.testing.assert_allclose(
        ts["current/joint"], (ts["voltage/joint"] - 0.3 * omega_m) / 2.0, rtol=1e-9, atol=1e-12
    )
    np.testing.assert_allclose(ts["torque/joint"], 40 * 0.3 * ts["current/joint"], rtol=1e-12)


# ---------------------------------------------------------------- the loop's views and log


def test_arena_rows_cut_each_array_back_out():
    raw = joint_rig({"type": "pd", "wn": 30.0})
    sim = build_simulation(load_scenario(raw))
    d = sim.data
    rows = ArenaRows(d, ["qpos", "qvel", "ctrl", "xpos", "xquat", "actuator_force"], 3)
    for i in range(3):
        d.qpos[:] = i + np.arange(sim.model.nq)
        d.ctrl[:] = -i
        mujoco.mj_forward(sim.model, d)
        for buf, span in rows.pairs:
            buf[i] = span
    np.testing.assert_array_equal(rows.field("qpos", 3)[2], d.qpos)
    np.testing.assert_array_equal(rows.field("ctrl", 3)[:, 0], [0.0, -1.0, -2.0])
    np.testing.assert_array_equal(rows.field("xquat", 3)[2], d.xquat)
    np.testing.assert_array_equal(rows.field("actuator_force", 3)[2], d.actuator_force)
    assert len(rows.spans) <= 3 and rows.bytes_per_row() < 8 * 1024
    view, offset = arena_view(d, "qpos", "qvel")
    np.testing.assert_array_equal(view[: sim.model.nq], d.qpos)
    np.testing.assert_array_equal(view[offset:], d.qvel)
    assert not np.any(view[sim.model.nq : offset])  # the gap reads as zeros


@pytest.mark.parametrize("engine", [False, True])
def test_logged_ee_and_body_poses_are_forward_kinematics(engine):
    raw = joint_rig({"type": "pd", "wn": 30.0, "engine": engine})
    result = run_scenario({**raw, "output": {"rerun": False}})
    log, model = result.outcome.log, result.robot.model
    d = mujoco.MjData(model)
    quat = np.zeros(4)
    for i in (0, 77, log.rows - 1):
        d.qpos[:] = log.qpos[i]
        mujoco.mj_kinematics(model, d)
        np.testing.assert_allclose(log.body_xpos[i], d.xpos, atol=1e-12)
        np.testing.assert_allclose(log.body_xquat[i], d.xquat, atol=1e-12)
        np.testing.assert_allclose(log.ee[i], d.site_xpos[result.robot.ee_site], atol=1e-12)
        mujoco.mju_mat2Quat(quat, d.site_xmat[result.robot.ee_site])
        assert abs(abs(float(np.dot(log.ee_quat[i], quat))) - 1.0) < 1e-12


def test_logged_drive_signals_follow_the_motor_equation():
    # stateless dcmotor: i = (U − K ω_m)/R (below the current limit), τ = gear·K·i
    raw = joint_rig({"type": "pd", "wn": 30.0})
    for engine in (False, True):
        raw["controller"]["engine"] = engine
        result = run_scenario({**raw, "output": {"rerun": False}})
        ts, robot = result.timeseries, result.robot
        for j, drive in zip(robot.joint_names, robot.drives, strict=True):
            omega = drive.gear * ts[f"dq/{j}"]
            expected = (ts[f"voltage/{j}"] - drive.k * omega) / drive.resistance
            limit = drive.current_limit or np.inf
            np.testing.assert_allclose(ts[f"current/{j}"], np.clip(expected, -limit, limit), atol=1e-9)
            np.testing.assert_allclose(
                ts[f"torque/{j}"], drive.gear * drive.k * ts[f"current/{j}"], rtol=1e-12
            )


def test_reference_tables_are_read_only():
    sim = build_simulation(load_scenario(joint_rig({"type": "pd", "wn": 30.0})))
    table = sim.reference.table(0)
    for array in (table.q, table.dq, table.ddq):
        with pytest.raises(ValueError):
            array[0, 0] = 1.0


def test_a_second_run_of_the_same_simulation_repeats_the_first():
    """Per-run state (a PID's integral, sensor noise, a payload picked up) never carries over."""
    raw = {
        "robot": {"model": "planar2"},
        "sim": {"duration": 0.3},
        "trajectory": {"type": "step", "from": [0.0, 0.0], "to": [0.3, -0.2]},
        "controller": {"type": "pid", "wn": 20.0, "integral_time": 0.1},
        "disturbances": [
            {"type": "payload", "mass": 1.5, "at": 0.1},
            {"type": "sensor_noise", "q_std": 1e-3},
            {"type": "constant_torque", "joint": "elbow", "value": 2.0},
        ],
    }
    sim = build_simulation(load_scenario(raw))
    first, second = sim.run().log, sim.run().log
    np.testing.assert_array_equal(first.q, second.q)
    np.testing.assert_array_equal(first.voltage, second.voltage)
    assert sim.model.body_mass[-1] in (0.0, 1.5)


def test_binding_command_sees_what_the_loop_sees_with_sensors():
    """An encoder between plant and controller: the binding's command is the law at the measured state."""
    raw = joint_rig({"type": "pd", "kp": 30.0, "kv": 2.0})
    raw["disturbances"] = [{"type": "encoder", "counts": 64}]
    sim = build_simulation(load_scenario(raw))
    sim.reset()
    bound = sim.bind()
    m, d, robot = sim.model, sim.data, sim.robot
    q = sim.reference.table(0).q[10] + 0.037
    d.qpos[robot.qpos_adr], d.qvel[robot.dof_adr] = q, 0.2
    mujoco.mj_step1(m, d)
    step = 2 * np.pi / 64
    seen = np.round(q / step) * step
    gear = np.array([dr.gear for dr in robot.drives])
    expected = gear * (30.0 * (sim.reference.table(0).q[10] - seen) - 2.0 * 0.2)
    np.testing.assert_allclose(bound.command(10), expected, rtol=1e-12)
    assert np.max(np.abs(seen - q)) > 1e-3  # the encoder really changes what the law sees


def test_the_task_reference_is_computed_only_for_a_law_that_reads_it():
    """A joint-space law gets no task part (nothing computes J, J̇ q̇ for it); the logged desired ee path
    is still X_d = kin(q_d), the same as the task reference a task-space law gets."""
    base = {
        "name": "ur5_short",
        "robot": {"model": "ur5"},
        "sim": {"duration": 0.05},
        "trajectory": {"type": "quintic", "waypoints": ["home", [0.3, -1.4, 1.4, -1.6, -1.5, 0.2]],
                       "times": [0, 0.05]},
        "output": {"rerun": False},
    }  # fmt: skip
    joint = build_simulation(load_scenario({**base, "controller": {"type": "pd", "wn": 20}}))
    assert not joint.reference.has_task and joint.reference.table(0).x is None
    task_cfg = {"type": "cartesian_decoupled", "kp": 100.0, "kv": 20.0}
    task = build_simulation(load_scenario({**base, "controller": task_cfg}))
    assert task.reference.has_task
    task_x, task_quat = task.reference.table(0).x, task.reference.table(0).quat
    log = joint.run().log
    np.testing.assert_allclose(log.ee_des, task_x[: log.rows], rtol=0, atol=1e-12)
    dots = np.abs(np.sum(log.ee_quat_des * task_quat[: log.rows], axis=1))
    np.testing.assert_allclose(dots, 1.0, rtol=0, atol=1e-12)


def test_divergence_is_found_at_the_tick_that_raised_it():
    """The counters are tested every tick only once MuJoCo's handler has heard a warning: the run
    stops at the same tick as when they are tested every tick from the start."""
    from trackctl.sim.log import Collect

    sim = build_simulation(load_scenario(BLOWUP))
    fast = sim.run(log=False)
    sim.reset()
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(lambda message: None)  # as run() does: no ./MUJOCO_LOG.TXT
    try:
        every_tick = sim._loop(None, False, None, Collect(), ["tested from the start"])
    finally:
        mujoco.set_mju_user_warning(previous)
    assert fast.diverged and every_tick.diverged
    assert 0 < fast.sim_steps == every_tick.sim_steps < sim.n_ticks * sim.substeps
    assert fast.diverged_time == every_tick.diverged_time and fast.diverged_joint == every_tick.diverged_joint
    assert "MuJoCo:" in fast.reason  # the handler's message


def test_a_warning_that_reaches_another_handler_still_ends_the_run(monkeypatch):
    """A law that sets its own MuJoCo warning handler hides the first warning from the run's: the
    counters, tested at every chunk's end, still find the divergence (at that chunk's end, and say so)."""
    from trackctl.sim.loop import QUIET_CHUNK

    longer = {**BLOWUP, "sim": {**BLOWUP["sim"], "duration": 5.0}}  # 2500 ticks: more than one chunk
    sim = build_simulation(load_scenario(longer))
    assert sim.n_ticks > QUIET_CHUNK
    start = sim.controller.start

    def silencing_start(run):
        law = start(run)

        def silenced(i: int) -> None:
            mujoco.set_mju_user_warning(lambda message: None)
            law(i)

        return silenced

    monkeypatch.setattr(sim.controller, "start", silencing_start)
    previous = mujoco.get_mju_user_warning()
    try:
        outcome = sim.run()
    finally:
        mujoco.set_mju_user_warning(previous)
    assert outcome.diverged and outcome.status == "diverged"
    assert outcome.log.rows == QUIET_CHUNK  # found at the end of the first chunk, not of the run
    assert "found at the end of a chunk of ticks" in outcome.reason
