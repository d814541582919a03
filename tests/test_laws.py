"""Each law, as the loop calls it, against the chapter's formula evaluated densely and independently.

The law of a controller is written once (its ``start``); here it is called the way the loop calls it
(:meth:`trackctl.sim.loop.Simulation.bind`) at random states and ticks, and its command compared with
the formula computed from scratch: M(q) by ``mj_fullM`` on a fresh data, G(q) and h + G as the bias of
a fresh data at rest or moving, the drive conversion by :func:`trackctl.sim.drive.voltage_for_torque`.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from trackctl import run_scenario
from trackctl.controller import EngineTable
from trackctl.controllers.affine import TickRows
from trackctl.run import build_simulation
from trackctl.scenario.schema import load_scenario
from trackctl.sim.drive import voltage_for_torque
from trackctl.sim.loop import Simulation
from trackctl.sim.plant import joint_viscous_friction

GOALS = {"ur5": [0.6, -1.2, 1.2, -1.9, -1.3, 0.5], "panda": [0.4, -0.5, 0.3, -2.0, 0.3, 1.9, 0.4]}


def joint_rig(controller: dict, mode: str = "voltage", robot: str = "ur5", duration: float = 0.1) -> dict:
    return {
        "robot": {"model": robot},
        "drives": {"default": {"mode": mode}},
        "sim": {"timestep": 0.0005, "control_period": 0.0005, "duration": duration},
        "trajectory": {"type": "quintic", "waypoints": ["home", GOALS[robot]], "times": [0.0, duration]},
        "controller": controller,
        "output": {"rerun": False},
    }


def bias_at(model: mujoco.MjModel, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """h(q, q̇) + G(q) of a fresh data (dq = 0: G(q))."""
    d = mujoco.MjData(model)
    d.qpos[:] = q
    d.qvel[:] = dq
    mujoco.mj_forward(model, d)
    return d.qfrc_bias.copy()


def mass_matrix(model: mujoco.MjModel, q: np.ndarray) -> np.ndarray:
    d = mujoco.MjData(model)
    d.qpos[:] = q
    mujoco.mj_forward(model, d)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, d, full)
    return full


def drive_command(sim: Simulation, tau: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """The command that delivers joint torque τ: U_a (9.1.1) for voltage drives, τ for torque drives."""
    return np.array([voltage_for_torque(t, v, d) if d.mode == "voltage" else t
                     for t, v, d in zip(tau, dq, sim.robot.drives, strict=True)])  # fmt: skip


def dense(sim: Simulation, controller: dict, i: int, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """The controller's command at tick ``i`` and state (q, q̇), from the chapter's formula."""
    m, ref, drives = sim.model, sim.reference.table(0), sim.robot.drives
    resolved = sim.controller.describe()
    kp, kv = np.asarray(resolved["kp"]), np.asarray(resolved["kv"])
    e, qd, dqd = ref.q[i] - q, ref.q[i], ref.dq[i]
    if controller["type"] == "computed_torque":  # τ = D(q)(q̈_d + K_v ė + K_p e) + h + G + f q̇
        v = ref.ddq[i] + kv * (dqd - dq) + kp * e
        friction = joint_viscous_friction(m, sim.robot.dof_adr)
        if not controller.get("model_error", {}).get("friction", True):
            friction = 0.0 * friction
        tau = mass_matrix(m, q) @ v + bias_at(m, q, dq) + friction * dq
        return drive_command(sim, tau, dq)
    de = dqd - dq if resolved.get("derivative") == "error" else -dq
    scale = np.array([d.gear if d.mode == "voltage" else 1.0 for d in drives])
    u = scale * (kp * e + kv * de)  # 9.1.2: U_a = (k_p e + k_v ė)/n
    if controller["type"] == "pd_gravity":
        coriolis = controller.get("compensate") == "gravity_coriolis"
        at_q, at_dq = (qd, dqd) if controller.get("compensate_at") == "desired" else (q, dq)
        tau_com = bias_at(m, at_q, at_dq if coriolis else 0.0 * at_dq)
        u += drive_command(sim, tau_com, 0.0 * dq)  # added to the motor torque: the resistive part only
    return u


def check_ticks(
    raw: dict, ticks: tuple[int, ...] = (0, 57, 93), seed: int = 0, rtol: float = 1e-11
) -> Simulation:
    sim = build_simulation(load_scenario(raw))
    m, d, robot = sim.model, sim.data, sim.robot
    rng = np.random.default_rng(0)
    sim.reset()
    bound = sim.bind()
    nj = len(robot.joint_names)
    for i in ticks:
        q = sim.reference.table(0).q[i] + rng.normal(0.0, 0.05, nj)
        dq = sim.reference.table(0).dq[i] + rng.normal(0.0, 0.3, nj)
        d.qpos[robot.qpos_adr], d.qvel[robot.dof_adr] = q, dq
        mujoco.mj_step1(m, d)
        got = bound.command(i)
        want = dense(sim, raw["controller"], i, q, dq)
        np.testing.assert_allclose(got, want, rtol=rtol, atol=rtol * max(1.0, float(np.max(np.abs(want)))))
    return sim


JOINT_LAWS = [
    {"type": "pd", "wn": 30.0},
    {"type": "pd", "wn": 30.0, "derivative": "error"},
    {"type": "pd_gravity", "wn": 30.0},
    {"type": "pd_gravity", "wn": 30.0, "compensate": "gravity_coriolis"},
    {"type": "pd_gravity", "wn": 30.0, "compensate_at": "desired", "compensate": "gravity_coriolis"},
    {"type": "pd_gravity", "wn": 30.0, "compensate_at": "desired"},
    {"type": "computed_torque", "wn": 30.0},
    {"type": "computed_torque", "wn": 30.0, "model_error": {"friction": False}},
]


@pytest.mark.parametrize("mode", ["voltage", "torque"])
@pytest.mark.parametrize("controller", JOINT_LAWS, ids=lambda c: "-".join(str(v) for v in c.values()))
def test_joint_laws_are_the_chapters_formulas(controller, mode):
    check_ticks(joint_rig(controller, mode))


@pytest.mark.parametrize("robot", ["ur5", "panda"])
@pytest.mark.parametrize(
    "controller", JOINT_LAWS[2:4] + JOINT_LAWS[6:7], ids=lambda c: "-".join(str(v) for v in c.values())
)
def test_laws_across_blocks_of_tick_rows_out_of_order(controller, robot):
    """Ticks in several blocks of the per-tick matrices (TickRows), visited out of order."""
    block = TickRows.BLOCK
    raw = joint_rig(controller, "voltage", robot, duration=2.5 * block * 0.0005)
    check_ticks(raw, ticks=(0, block + 3, 57, 2 * block + 5, block - 1, block, 2 * block + 100))


def test_computed_torque_with_the_tendon_armature_of_the_puma():
    """The PUMA's link-3 excess inertia is a tendon armature: M from the step's mass matrix includes it."""
    raw = load_scenario("puma560_quintic_computed_torque").to_mapping()
    raw["sim"] = {**raw["sim"], "duration": 0.1, "control_period": 0.0005}
    raw["controller"] = {"type": "computed_torque", "wn": 30.0}
    sim = check_ticks(raw)
    assert np.any(sim.model.tendon_armature != 0)


def test_model_based_law_with_a_model_error_uses_its_own_model():
    # mass_scale 0.9: G_a = 0.9 G exactly (every body mass scaled, centres of mass kept)
    raw = joint_rig({"type": "pd_gravity", "wn": 30.0, "model_error": {"mass_scale": 0.9}})
    sim = build_simulation(load_scenario(raw))
    exact = build_simulation(load_scenario(joint_rig({"type": "pd_gravity", "wn": 30.0})))
    commands = []
    for s in (sim, exact):
        s.reset()
        bound = s.bind()
        mujoco.mj_step1(s.model, s.data)
        commands.append(bound.command(0))
    pd = dense(sim, {"type": "pd"}, 0, sim.data.qpos[sim.robot.qpos_adr], sim.data.qvel[sim.robot.dof_adr])
    np.testing.assert_allclose(commands[0] - pd, 0.9 * (commands[1] - pd), rtol=1e-9)


def test_gravity_law_follows_a_payload_picked_up_during_the_run():
    """The measured-gravity law re-weights when the plant's mass changes (a payload landing)."""
    raw = joint_rig({"type": "pd_gravity", "wn": 30.0})
    raw["disturbances"] = [{"type": "payload", "mass": 3.0, "at": 0.05}]
    sim = build_simulation(load_scenario(raw))
    sim.reset()
    bound = sim.bind()
    m, d, robot = sim.model, sim.data, sim.robot
    payload = sim.hooks[0]
    for i, t in ((10, 0.01), (150, 0.075)):
        d.time = t
        payload.apply(t, d)  # lands at 0.05 s: body_mass and the subtree masses change
        d.qpos[robot.qpos_adr] = sim.reference.table(0).q[i]
        d.qvel[robot.dof_adr] = 0.0
        mujoco.mj_step1(m, d)
        q = sim.reference.table(0).q[i]
        want = dense(sim, raw["controller"], i, q, 0.0 * q)
        np.testing.assert_allclose(bound.command(i), want, rtol=1e-10, atol=1e-12)
    assert 3.0 in m.body_mass


@pytest.mark.parametrize(
    "controller",
    [JOINT_LAWS[2], JOINT_LAWS[3], JOINT_LAWS[6]],
    ids=lambda c: "-".join(str(v) for v in c.values()),
)
def test_model_terms_are_taken_at_the_measured_state(controller):
    """With sensor noise and an encoder the law sees the measured (q, q̇), model terms included."""
    raw = joint_rig(controller)
    raw["disturbances"] = [
        {"type": "sensor_noise", "q_std": 1e-3, "dq_std": 1e-2},
        {"type": "encoder", "counts": 4096},
        {"type": "constant_torque", "joint": "elbow_joint", "value": 5.0},
    ]
    result = run_scenario(raw)
    ts, sim = result.timeseries, build_simulation(load_scenario(raw))
    joints = result.robot.joint_names
    for i in (3, 41, 150):
        q = np.array([ts[f"q_meas/{j}"][i] for j in joints])
        dq = np.array([ts[f"dq_meas/{j}"][i] for j in joints])
        assert np.max(np.abs(q - result.outcome.log.q[i])) > 1e-5  # really not the true state
        want = dense(sim, controller, i, q, dq)
        np.testing.assert_allclose(result.outcome.log.command[i], want, rtol=1e-9, atol=1e-9)


def test_engine_pd_law_is_a_ctrl_table_of_setpoints():
    sim = build_simulation(load_scenario(joint_rig({"type": "pd", "wn": 30.0, "engine": True})))
    sim.reset()
    law = sim.bind().law
    assert isinstance(law, EngineTable) and law.ctrl.shape == (sim.n_ticks, sim.model.nu)
    gear = np.array([dr.gear for dr in sim.robot.drives])
    np.testing.assert_allclose(law.ctrl[:, 0::2], sim.reference.table(0).q * gear)  # θ* = gear·q_d
    # the gains are in the compiled model from the spec edit: nothing writes the model afterwards
    assert np.all(sim.model.actuator_gainprm[:, 4] > 0)


def test_a_law_writes_only_its_command():
    """After the spec edit the plant changes only through ctrl: model and data untouched by the law."""
    raw = joint_rig({"type": "computed_torque", "wn": 30.0})
    sim = build_simulation(load_scenario(raw))
    sim.reset()
    bound = sim.bind()
    m, d = sim.model, sim.data
    mujoco.mj_step1(m, d)
    before = {
        k: np.array(getattr(d, k)) for k in ("qpos", "qvel", "qacc", "qfrc_bias", "qfrc_applied", "act")
    }
    model_before = np.array(m.actuator_gainprm), np.array(m.body_mass)
    bound.law(0)  # type: ignore[operator]
    for key, value in before.items():
        np.testing.assert_array_equal(getattr(d, key), value, err_msg=key)
    np.testing.assert_array_equal(m.actuator_gainprm, model_before[0])
    np.testing.assert_array_equal(m.body_mass, model_before[1])
