"""Cartesian controllers (9.6): decoupled error dynamics, model terms, gravity compensation, ik_joint."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import yaml

from trackctl import run_scenario
from trackctl.controller import ReferenceTable
from trackctl.errors import ConfigError
from trackctl.run import build_simulation, resolved_mapping
from trackctl.scenario.build import build_robot
from trackctl.scenario.rotation import mat_to_quat, quat_conj, quat_mul, rotvec_from_quat
from trackctl.scenario.schema import dump_yaml, load_scenario

HOME = np.array([0.0, -1.57, 1.57, -1.57, -1.57, 0.0])
HOLD = {"type": "line", "offset": [0.0, 0.0, 0.0], "duration": 1.0}  # a fixed target: the start pose


def raw(
    controller: dict, trajectory: dict = HOLD, *, model: str = "ur5", mode: str = "torque", **sim
) -> dict:
    return {
        "robot": {"model": model},
        "drives": {"default": {"mode": mode}},
        "sim": {"duration": 1.0, **sim},
        "trajectory": trajectory,
        "controller": controller,
        "output": {"rerun": False},
    }


def run_from(scenario_raw: dict, dq0: np.ndarray):
    """Run with the arm starting at rest at ``initial + dq0`` (an initial Cartesian offset)."""
    s = load_scenario(scenario_raw)
    sim = build_simulation(s)
    sim.q0 = s.trajectory.initial() + dq0
    outcome = sim.run()
    assert not outcome.diverged
    return outcome.log, sim.controller


def cartesian_error(log) -> np.ndarray:
    """E = [X_d − x; r(q_d ⊗ q⁻¹)] per row (N, 6)."""
    rot = rotvec_from_quat(quat_mul(log.ee_quat_des, quat_conj(log.ee_quat)))
    return np.hstack([log.ee_des - log.ee, rot])


DX = np.array([0.05, -0.02, 0.03, 0.1, 0.0, -0.1])
DDX = np.array([0.3, 0.1, -0.2, 0.5, -0.4, 0.2])


def at_state(scenario_raw: dict, q: np.ndarray, dq: np.ndarray):
    """The controller's law, as the loop calls it, on the plant's data at (q, q̇) after mj_step1, with the
    reference of t = 0 moving at Ẋ_d = DX, Ẍ_d = DDX: (robot, data, controller, command, reference)."""
    sim = build_simulation(load_scenario(scenario_raw))
    ref, n = sim.reference.table(0), len(q)
    assert ref.x is not None and ref.quat is not None
    table = ReferenceTable(
        ref.times[:1],
        ref.q[:1],
        np.zeros((1, n)),
        np.zeros((1, n)),
        ref.x[:1],
        ref.quat[:1],
        DX[None],
        DDX[None],
    )
    sim.reset()
    bound = sim.bind(table)
    robot, data = sim.robot, sim.data
    data.qpos[robot.qpos_adr] = q
    data.qvel[robot.dof_adr] = dq
    mujoco.mj_step1(robot.model, data)
    return robot, data, sim.controller, bound.command(0), table


def task_error(robot, data, ref, jac: np.ndarray, dq: np.ndarray, rows: int = 6):
    """E = [x_d − x; r(q_d ⊗ q⁻¹)] and Ė = Ẋ_d − J q̇ at tick 0, from the site's pose (dense, NumPy)."""
    site = robot.ee_site
    quat = mat_to_quat(data.site_xmat[site])
    e = np.concatenate(
        [ref.x[0] - data.site_xpos[site], rotvec_from_quat(quat_mul(ref.quat[0], quat_conj(quat)))]
    )
    return e[:rows], (ref.dx[0] - np.vstack([jac, np.zeros((6 - len(jac), len(dq)))]) @ dq)[:rows]


def dense_terms(robot, data, rows: int = 6):
    """J (rows, n), M (n, n) from mj_fullM, and J̇ q̇ by central differences of J along q̇."""
    m = robot.model
    jac = np.zeros((6, m.nv))
    mujoco.mj_jacSite(m, data, jac[:3], jac[3:], robot.ee_site)
    full = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, data, full)
    h = 1e-6
    other = mujoco.MjData(m)
    jacs = []
    for sign in (1.0, -1.0):
        other.qpos[:] = data.qpos
        mujoco.mj_integratePos(m, other.qpos, data.qvel, sign * h)
        mujoco.mj_kinematics(m, other)
        mujoco.mj_comPos(m, other)
        j = np.zeros((6, m.nv))
        mujoco.mj_jacSite(m, other, j[:3], j[3:], robot.ee_site)
        jacs.append(j)
    jdot_dq = (jacs[0] - jacs[1]) / (2 * h) @ data.qvel
    return jac[:rows], full, jdot_dq[:rows]


STATES = [
    ("ur5", HOME + np.array([0.2, -0.3, 0.4, 0.3, -0.5, 0.6]), [0.5, -0.8, 1.0, 0.7, -0.6, 1.2]),
    ("panda", np.array([0.1, -0.6, 0.2, -2.0, 0.3, 1.8, 0.5]), [0.4, -0.5, 0.6, 0.8, -0.7, 0.9, 1.1]),
]


# ---------------------------------------------------------------- cartesian_decoupled


@pytest.mark.parametrize(
    ("mode", "sim"),
    [("torque", {}), ("voltage", {"integrator": "euler", "timestep": 0.0005, "control_period": 0.0005})],
)
def test_decoupled_error_follows_critically_damped_response_per_axis(mode, sim):
    # 9.6.2: with the exact model each Cartesian axis obeys ë + 2ω ė + ω² e = 0, so from rest
    # e_i(t) = e_i(0) (1 + ω t) e^(−ω t), independently of the other axes
    wn = 20.0
    log, _ = run_from(raw({"type": "cartesian_decoupled", "wn": wn}, mode=mode, **sim),
                      np.array([0.03, -0.04, 0.05, 0.04, -0.03, 0.06]))  # fmt: skip
    e = cartesian_error(log)
    t = log.time
    e0 = e[0]
    assert np.min(np.abs(e0[:3])) > 5e-3 and np.min(np.abs(e0[3:])) > 0.01  # every axis starts off
    expected = e0 * ((1 + wn * t) * np.exp(-wn * t))[:, None]
    deviation = np.max(np.abs(e - expected), axis=0) / np.abs(e0)
    assert np.all(deviation[:3] < 0.01), deviation  # position: exact decoupling up to time discretisation
    assert np.all(deviation[3:] < 0.02), deviation  # orientation: rotation-vector kinematics ≈ ω (small e)
    assert np.max(np.abs(e[-1])) < 1e-6


def test_decoupled_error_dynamics_hold_along_a_moving_circle():
    # the same decoupled, critically damped decay of an initial offset while X_d moves on a circle
    wn = 20.0
    circle = {"type": "circle", "radius": 0.1, "plane": "xy", "duration": 2.0, "start": 0.0}
    log, controller = run_from(raw({"type": "cartesian_decoupled", "wn": wn}, circle, duration=1.0),
                               np.array([0.02, -0.03, 0.03, 0.02, -0.02, 0.03]))  # fmt: skip
    e = cartesian_error(log)
    t = log.time
    expected = e[0] * ((1 + wn * t) * np.exp(-wn * t))[:, None]
    deviation = np.max(np.abs(e - expected), axis=0) / np.abs(e[0])
    assert np.all(deviation < 0.02), deviation  # measured ≤ 1.0 %
    # Ë + K_v Ė + K_p E ≈ 0 while the offset decays: residual ≪ each term (numerical derivatives)
    dt = t[1] - t[0]
    de = np.gradient(e, dt, axis=0)
    dde = np.gradient(de, dt, axis=0)
    window = (t > 0.01) & (t < 0.3)
    residual = dde + 2 * wn * de + wn**2 * e
    ratio = np.sqrt(np.mean(residual[window] ** 2, axis=0)) / np.sqrt(
        np.mean((wn**2 * e[window]) ** 2, axis=0)
    )
    assert np.all(ratio < 0.02), ratio  # measured ≤ 0.9 %
    assert controller.metrics()["singular_fraction"] == 0.0


@pytest.mark.parametrize("orientation", [True, False])
def test_decoupled_law_across_blocks_of_tick_rows_out_of_order(orientation):
    """X_d's rows and the tick matrices are kept a block of ticks at a time (TickRows): ticks visited
    out of order across several blocks give the command each gives first thing after binding."""
    from trackctl.controllers.affine import TickRows

    block = TickRows.BLOCK
    circle = {"type": "circle", "radius": 0.1, "plane": "xy", "duration": 1.0, "start": 0.0}
    controller = {"type": "cartesian_decoupled", "wn": 20.0, "orientation": orientation}
    sim = build_simulation(load_scenario(raw(controller, circle, duration=2.5 * block * 0.002)))
    robot, data, table = sim.robot, sim.data, sim.reference.table(0)
    assert table.rows > 2 * block + 100
    rng = np.random.default_rng(1)
    ticks = (0, block + 3, 57, 2 * block + 5, block - 1, block, 2 * block + 100)
    states = {i: (table.q[i] + rng.normal(0.0, 0.03, 6), rng.normal(0.0, 0.2, 6)) for i in ticks}

    def command(bound, i):
        q, dq = states[i]
        data.qpos[robot.qpos_adr], data.qvel[robot.dof_adr] = q, dq
        mujoco.mj_step1(robot.model, data)
        return bound.command(i)

    sim.reset()
    bound = sim.bind()
    out_of_order = {i: command(bound, i) for i in ticks}
    for i in ticks:
        sim.reset()
        np.testing.assert_array_equal(out_of_order[i], command(sim.bind(), i), err_msg=f"tick {i}")


@pytest.mark.parametrize(("model", "q", "dq"), STATES, ids=[s[0] for s in STATES])
def test_decoupled_model_terms_against_dense_numpy(model, q, dq):
    q, dq = np.asarray(q), np.asarray(dq)
    robot, data, ctrl, out, ref = at_state(raw({"type": "cartesian_decoupled", "wn": 20}, model=model), q, dq)
    jac, full, jdot_dq = dense_terms(robot, data)  # J̇ q̇ by a finite difference of J(q + q̇ h)
    # Λ = (J M⁻¹ Jᵀ)⁻¹ with the dense mass matrix, independent of the factorised fast path
    lam = np.linalg.inv(jac @ np.linalg.inv(full) @ jac.T)
    np.testing.assert_allclose(ctrl.task_inertia(), lam, rtol=1e-9, atol=1e-9 * np.max(np.abs(lam)))
    # the whole law, densely: τ = Jᵀ Λ (Ẍ* − J̇ q̇) + h + G + f q̇ + (I − Jᵀ J̄ᵀ) τ_N
    e, de = task_error(robot, data, ref, jac, dq)
    acc = ref.ddx[0] + 40.0 * de + 400.0 * e - jdot_dq
    tau = jac.T @ lam @ acc + data.qfrc_bias + ctrl._friction * dq
    if model == "panda":
        jbar = np.linalg.inv(full) @ jac.T @ lam
        tau_null = 10.0 * (ctrl.posture - q) - 2.0 * dq
        tau += (np.eye(7) - jac.T @ jbar.T) @ tau_null
        # dynamically consistent: the null-space torque causes no task acceleration
        np.testing.assert_allclose(jac @ np.linalg.inv(full) @ (np.eye(7) - jac.T @ jbar.T), 0.0, atol=1e-9)
    np.testing.assert_allclose(out, tau, rtol=1e-8, atol=1e-8)


def test_position_only_task_uses_the_translational_rows():
    q, dq = STATES[0][1], np.asarray(STATES[0][2])
    robot, data, ctrl, _, _ = at_state(
        raw({"type": "cartesian_decoupled", "wn": 20, "orientation": False}), q, dq
    )
    jac, full, _ = dense_terms(robot, data, rows=3)
    np.testing.assert_allclose(
        ctrl.task_inertia(), np.linalg.inv(jac @ np.linalg.inv(full) @ jac.T), rtol=1e-9
    )


def test_damped_inverse_engages_near_the_wrist_singularity():
    # wrist_2 ≈ 0: wrist_1 and wrist_3 axes align; the smallest eigenvalue of J D⁻¹ Jᵀ drops below ε
    q = HOME.copy()
    q[4] = -0.01
    eps = 1e-3
    near_raw = raw({"type": "cartesian_decoupled", "singular_threshold": eps})
    robot, data, ctrl, _, _ = at_state(near_raw, q, np.zeros(6))
    jac, full, _ = dense_terms(robot, data)
    sigma, vecs = np.linalg.eigh(jac @ np.linalg.inv(full) @ jac.T)
    assert sigma[0] < eps < sigma[1]
    mu2 = eps**2 - sigma[0] ** 2
    damped = vecs @ np.diag(sigma / (sigma**2 + mu2)) @ vecs.T
    np.testing.assert_allclose(ctrl.task_inertia(), damped, rtol=1e-9, atol=1e-12)
    assert np.max(np.linalg.eigvalsh(ctrl.task_inertia())) <= 1 / (2 * np.sqrt(mu2)) * (1 + 1e-12)
    assert ctrl.singular_ticks == 1
    # a run holding that pose engages on every tick and stays stable; at home it never engages
    near = raw({"type": "cartesian_decoupled"}, {**HOLD, "initial": list(q)}, duration=0.3)
    result = run_scenario(near)
    assert result.ok and result.metrics["singular_fraction"] == 1.0
    assert result.metrics["ee_max_error"] < 1e-6
    assert (
        run_scenario(raw({"type": "cartesian_decoupled"}, duration=0.1)).metrics["singular_fraction"] == 0.0
    )


def test_redundant_panda_tracks_the_line_and_its_posture_torque_stays_in_the_null_space():
    line = {
        "type": "line",
        "offset": [0.1, 0.1, -0.1],
        "duration": 0.8,
        "orientation": {"rotate": [0, 0, 0.4]},
    }
    runs = {
        gains: run_scenario(raw({"type": "cartesian_decoupled", "wn": 20, "null_stiffness": gains[0],
                                 "null_damping": gains[1]}, line, model="panda", duration=1.5))
        for gains in ((0.0, 0.0), (10.0, 2.0), (50.0, 10.0))
    }  # fmt: skip
    for result in runs.values():
        assert result.metrics["ee_rms_error"] < 5e-5 and result.metrics["ee_rms_orientation_error"] < 1e-4
    # dynamically consistent projection: the posture gains leave the task motion unchanged
    reference = runs[(0.0, 0.0)].timeseries["ee_error/position"]
    for gains in ((10.0, 2.0), (50.0, 10.0)):
        assert np.max(np.abs(runs[gains].timeseries["ee_error/position"] - reference)) < 1e-6

    def final_speed(result) -> float:
        return max(abs(result.timeseries[f"dq/panda_joint{i}"][-1]) for i in range(1, 8))

    # ... but they stop the self-motion, which otherwise keeps drifting after the line ends
    assert final_speed(runs[(0.0, 0.0)]) > 5e-3
    assert final_speed(runs[(10.0, 2.0)]) < 2e-3 and final_speed(runs[(50.0, 10.0)]) < 2e-3


# ---------------------------------------------------------------- cartesian_pd


def test_cartesian_pd_reaches_a_fixed_target_with_gravity_compensation():
    line = {"type": "line", "offset": [0.0, 0.1, -0.08], "duration": 0.4}
    gains = {"kp_position": 4000.0, "kv_position": 400.0, "kp_orientation": 200.0, "kv_orientation": 20.0}
    with_g = run_scenario(raw({"type": "cartesian_pd", **gains}, line, mode="voltage", duration=2.0))
    ts = with_g.timeseries
    assert ts["ee_error/position"][-1] < 1e-6 and ts["ee_error/orientation"][-1] < 1e-6
    # without G(q) the arm settles where the Cartesian spring balances gravity: Jᵀ K_p E = G(q)
    without = raw({"type": "cartesian_pd", **gains, "gravity": False}, line, mode="voltage", duration=2.0)
    log, _ = run_from(without, np.zeros(6))
    e = cartesian_error(log)[-1]
    robot = build_robot(load_scenario(without))
    data = mujoco.MjData(robot.model)
    data.qpos[:] = log.q[-1]
    mujoco.mj_forward(robot.model, data)
    jac = np.zeros((6, 6))
    mujoco.mj_jacSite(robot.model, data, jac[:3], jac[3:], robot.ee_site)
    data.qvel[:] = 0.0
    mujoco.mj_forward(robot.model, data)
    gravity = data.qfrc_bias.copy()  # at rest: G(q)
    kp = np.array([4000.0] * 3 + [200.0] * 3)
    predicted = np.linalg.solve(jac.T, gravity) / kp
    assert np.linalg.norm(e[:3]) > 1e-3  # a visible sag of millimetres
    np.testing.assert_allclose(e, predicted, atol=0.01 * np.max(np.abs(predicted)))
    assert np.max(np.abs(np.diff(log.q[-50:], axis=0))) < 1e-9  # at rest


def test_cartesian_pd_law_is_the_transposed_jacobian_spring_plus_gravity():
    q, dq = STATES[0][1], np.asarray(STATES[0][2])
    robot, data, _, out, ref = at_state(raw({"type": "cartesian_pd"}), q, dq)
    jac, _, _ = dense_terms(robot, data)
    e, de = task_error(robot, data, ref, jac, dq)
    still = mujoco.MjData(robot.model)  # G(q): the bias at rest
    still.qpos[:] = data.qpos
    mujoco.mj_forward(robot.model, still)
    kp, kv = np.array([2000.0] * 3 + [100.0] * 3), np.array([200.0] * 3 + [10.0] * 3)  # the defaults
    np.testing.assert_allclose(out, jac.T @ (kp * e + kv * de) + still.qfrc_bias, rtol=1e-10, atol=1e-10)
    assert np.max(np.abs(data.qfrc_bias - still.qfrc_bias)) > 0.1  # the moving plant's bias has h(q, q̇) too


# ---------------------------------------------------------------- ik_joint


def test_ik_joint_with_pd_tracks_the_converted_reference():
    circle = {"type": "circle", "radius": 0.08, "plane": "xy", "duration": 1.0}
    inner = {"type": "pd", "wn": 30.0, "zeta": 1.0, "negative_kv": "allow"}
    result = run_scenario(raw({"type": "ik_joint", "inner": inner, "damping": 1e-3}, circle, mode="voltage",
                              duration=1.5))  # fmt: skip
    plain = run_scenario(raw(inner, circle, mode="voltage", duration=1.5))
    # the same conversion and the same inner controller: identical runs
    assert result.metrics["rms_error"] == plain.metrics["rms_error"]
    assert result.metrics["ee_rms_error"] < 0.05  # measured 0.031 m: voltage PD lags, no feedforward
    # at rest on the end point the PD's offset is the gravity torque over its stiffness (9.1.2):
    # U = k_p e / n, i = U / R_a, τ = k_a i / n = G(q)  ->  e = G R_a n² / (k_a k_p)
    ts = result.timeseries
    robot = build_robot(load_scenario(raw(inner, circle)))
    q_end = np.array([ts[f"q/{j}"][-1] for j in robot.joint_names])
    e_end = np.array([ts[f"err/{j}"][-1] for j in robot.joint_names])
    still = mujoco.MjData(robot.model)
    still.qpos[:] = q_end
    mujoco.mj_forward(robot.model, still)
    kp = np.array(result.controller.inner.kp)  # type: ignore[attr-defined]
    drives = robot.drives
    terms = zip(still.qfrc_bias, drives, kp, strict=True)
    predicted = np.array([g * d.resistance / (d.k * d.gear**2 * k) for g, d, k in terms])
    np.testing.assert_allclose(e_end, predicted, rtol=0.02, atol=1e-5)
    # with a model-based inner controller the converted reference is tracked closely
    ct = run_scenario(raw({"type": "ik_joint", "inner": {"type": "computed_torque", "wn": 30.0}}, circle,
                          duration=1.2))  # fmt: skip
    assert ct.metrics["ee_rms_error"] < 5e-4 and ct.metrics["rms_error"] < 1e-3
    # resolved scenario re-loads (inner controller's resolved gains included)
    again = load_scenario(yaml.safe_load(dump_yaml(resolved_mapping(result))))
    assert again.controller.params["inner"]["type"] == "pd" and again.controller.params["damping"] == 1e-3


def test_ik_joint_options_set_the_conversion():
    circle = {"type": "circle", "radius": 0.08, "plane": "xy", "duration": 0.5}
    inner = {"type": "pd", "kp": 20.0, "kv": 0.5}
    loose = run_scenario(raw({"type": "ik_joint", "inner": inner, "damping": 0.02, "tolerance": 1e-7}, circle,
                             mode="voltage", duration=0.5))  # fmt: skip
    tight = run_scenario(raw({"type": "ik_joint", "inner": inner}, circle, mode="voltage", duration=0.5))
    dq_loose = loose.timeseries["dq_des/shoulder_pan_joint"]
    dq_tight = tight.timeseries["dq_des/shoulder_pan_joint"]
    assert 1e-4 < np.max(np.abs(dq_loose - dq_tight)) < 0.1 * np.max(np.abs(dq_tight))  # damping biases q̇_d


JOINT_STEP = {"type": "step", "from": "home", "to": "home"}
PD1 = {"type": "pd", "kp": 1}


@pytest.mark.parametrize(
    ("controller", "trajectory", "message"),
    [
        ({"type": "ik_joint", "inner": {"type": "pd", "wnn": 3}}, HOLD, "controller.inner.wnn: unknown key"),
        ({"type": "ik_joint", "inner": {"type": "pdd"}}, HOLD, "controller.inner.type: unknown controller"),
        ({"type": "ik_joint"}, HOLD, "controller.inner: required key is missing"),
        ({"type": "ik_joint", "inner": PD1, "dampin": 1}, HOLD, "controller.dampin: unknown key"),
        ({"type": "ik_joint", "inner": {"type": "ik_joint"}}, HOLD, "controller.inner.type: ik_joint cannot"),
        ({"type": "ik_joint", "inner": PD1}, JOINT_STEP, "controller.type: 'ik_joint' converts a Cartesian"),
        (
            {"type": "cartesian_decoupled", "wn": 20, "kp": 3},
            HOLD,
            "controller: give either kp/kv or wn/zeta",
        ),
        (
            {"type": "cartesian_decoupled", "wn": [20, 20]},
            HOLD,
            "controller.wn: expected a scalar or a list of 3 (x, y, z) or 6",
        ),
        ({"type": "cartesian_decoupled", "posture": [0, 0]}, HOLD, "controller.posture: expected a scalar"),
        (
            {"type": "cartesian_decoupled", "singular_threshold": -1},
            HOLD,
            "controller.singular_threshold: must",
        ),
        ({"type": "cartesian_pd", "kp_position": -1}, HOLD, "controller.kp_position: must be >= 0"),
        ({"type": "cartesian_pd", "kp": 1}, HOLD, "controller.kp: unknown key"),
    ],
)
def test_invalid_controller_parameters_name_the_field(controller, trajectory, message):
    with pytest.raises(ConfigError) as info:
        run_scenario(raw(controller, trajectory))
    assert message in str(info.value)


def test_cartesian_decoupled_tracks_the_ee_motion_of_a_joint_trajectory():
    # joint trajectory: the task reference is its forward kinematics, so the Cartesian law applies too
    quintic = {
        "type": "quintic",
        "waypoints": ["home", [0.3, -1.3, 1.4, -1.6, -1.5, 0.2]],
        "times": [0.0, 0.8],
    }
    result = run_scenario(raw({"type": "cartesian_decoupled", "wn": 25}, quintic, duration=1.0))
    assert result.metrics["ee_rms_error"] < 1e-4 and result.metrics["rms_error"] < 1e-3
