"""The URDF arms (ur5, panda) against Pinocchio loaded from the same URDF files.

MuJoCo's URDF import is checked for dynamics (joint-space mass matrix, gravity torques) and
kinematics (the ``ee`` site), first without drives, then with the default DC-motor drives,
whose only effect on M is the reflected rotor inertia J_m · gear² on the diagonal.
"""

from __future__ import annotations

import dataclasses
import importlib.metadata
from typing import NamedTuple

import mujoco
import numpy as np
import numpy.typing as npt
import pinocchio
import pytest

from trackctl.errors import ModelError
from trackctl.models import _urdf, get
from trackctl.sim.drive import attach_dcmotor
from trackctl.sim.robot import ModelDef

Array = npt.NDArray[np.float64]

N_CONFIGS = 12
RTOL = 1e-8


class Case(NamedTuple):
    """A model and the URDF facts the test needs."""

    name: str
    urdf: str
    ee_frame: str
    locked: tuple[str, ...]  # URDF joints removed in MuJoCo / locked in Pinocchio at q = 0


CASES = {
    "ur5": Case("ur5", "ur_description/urdf/ur5_robot.urdf", "tool0", ()),
    "panda": Case(
        "panda",
        "panda_description/urdf/panda.urdf",
        "panda_hand_tcp",
        ("panda_finger_joint1", "panda_finger_joint2"),
    ),
}


class Pin(NamedTuple):
    """Pinocchio model + data, with the MuJoCo -> Pinocchio index maps."""

    model: pinocchio.Model
    data: pinocchio.Data
    iq: npt.NDArray[np.intp]  # Pinocchio q index of MuJoCo dof i
    iv: npt.NDArray[np.intp]  # Pinocchio v index of MuJoCo dof i


def pinocchio_model(case: Case, mj: mujoco.MjModel) -> Pin:
    """Pinocchio model of the case's URDF, locked joints removed, indices mapped by joint name."""
    full = pinocchio.buildModelFromUrdf(str(_urdf.urdf_path(case.urdf)))
    if case.locked:
        ids = [full.getJointId(name) for name in case.locked]
        assert all(i < full.njoints for i in ids), case.locked
        model = pinocchio.buildReducedModel(full, ids, pinocchio.neutral(full))
    else:
        model = full
    assert model.nq == model.nv == mj.nv
    iq, iv = [], []
    for j in range(mj.njnt):
        name = mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_JOINT, j)
        pid = model.getJointId(name)
        assert pid < model.njoints, f"{name} not in the Pinocchio model"
        iq.append(model.joints[pid].idx_q)
        iv.append(model.joints[pid].idx_v)
    return Pin(model, model.createData(), np.array(iq), np.array(iv))


def random_configs(m: mujoco.MjModel, n: int, seed: int) -> Array:
    """``n`` configurations uniformly inside the joint ranges."""
    rng = np.random.default_rng(seed)
    lo, hi = m.jnt_range[:, 0], m.jnt_range[:, 1]
    assert np.all(m.jnt_limited) and np.all(hi > lo)
    return rng.uniform(lo, hi, size=(n, m.njnt))


def mujoco_m_g(m: mujoco.MjModel, d: mujoco.MjData, q: Array) -> tuple[Array, Array]:
    """Full mass matrix and gravity torques of MuJoCo at ``q`` (zero velocity)."""
    d.qpos[:] = q
    d.qvel[:] = 0.0
    d.act[:] = 0.0
    d.ctrl[:] = 0.0
    mujoco.mj_forward(m, d)
    full = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, full)
    return full, d.qfrc_bias.copy()


def pinocchio_m_g(pin: Pin, q_mj: Array) -> tuple[Array, Array]:
    """Pinocchio's M and g at the MuJoCo configuration, in MuJoCo dof order."""
    q = np.zeros(pin.model.nq)
    q[pin.iq] = q_mj
    upper = pinocchio.crba(pin.model, pin.data, q)
    full = np.triu(upper) + np.triu(upper, 1).T
    grav = pinocchio.computeGeneralizedGravity(pin.model, pin.data, q)
    return full[np.ix_(pin.iv, pin.iv)], np.asarray(grav)[pin.iv]


def rel_err(a: Array, b: Array) -> float:
    """max |a - b| relative to max |b|."""
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


def drive_free_spec(model_def: ModelDef) -> mujoco.MjSpec:
    """The model's spec as built, without actuators."""
    spec = model_def.build(dict(model_def.params))
    assert len(spec.actuators) == 0
    return spec


@pytest.fixture(scope="module", params=sorted(CASES))
def case(request: pytest.FixtureRequest) -> Case:
    """Each URDF model in turn."""
    return CASES[request.param]


@pytest.fixture(scope="module")
def model_def(case: Case) -> ModelDef:
    """The registered ModelDef of the case."""
    return get(case.name)


@pytest.fixture(scope="module")
def bare(model_def: ModelDef) -> mujoco.MjModel:
    """The compiled drive-less model."""
    return drive_free_spec(model_def).compile()


@pytest.fixture(scope="module")
def pin(case: Case, bare: mujoco.MjModel) -> Pin:
    """Pinocchio from the same URDF."""
    return pinocchio_model(case, bare)


def test_joint_order(model_def: ModelDef, bare: mujoco.MjModel) -> None:
    """``ModelDef.joints`` is the compiled model's joint order; all hinges, one dof each."""
    names = tuple(mujoco.mj_id2name(bare, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(bare.njnt))
    assert names == model_def.joints
    assert bare.nv == len(model_def.joints)
    assert np.all(bare.jnt_type == mujoco.mjtJoint.mjJNT_HINGE)
    assert bare.nu == 0
    assert model_def.home is not None and len(model_def.home) == bare.nq
    lo, hi = bare.jnt_range[:, 0], bare.jnt_range[:, 1]
    assert np.all((lo <= model_def.home) & (np.array(model_def.home) <= hi))


def test_mass_matrix_and_gravity(case: Case, bare: mujoco.MjModel, pin: Pin) -> None:
    """Drive-less MuJoCo M(q), g(q) equal Pinocchio's at random configurations."""
    d = mujoco.MjData(bare)
    worst_m = worst_g = 0.0
    for q in random_configs(bare, N_CONFIGS, seed=1):
        m_mj, g_mj = mujoco_m_g(bare, d, q)
        m_pin, g_pin = pinocchio_m_g(pin, q)
        worst_m = max(worst_m, rel_err(m_mj, m_pin))
        worst_g = max(worst_g, rel_err(g_mj, g_pin))
    print(f"{case.name}: max rel err M {worst_m:.2e}, g {worst_g:.2e}")
    assert worst_m < RTOL
    assert worst_g < RTOL


def test_with_drives(case: Case, model_def: ModelDef, pin: Pin) -> None:
    """With the default drives M = M_pin + diag(J_m gear²) and the gravity torques are unchanged."""
    configs = _urdf.drive_configs(model_def)
    spec = drive_free_spec(model_def)
    for joint in model_def.joints:
        attach_dcmotor(spec, joint, configs[joint])
    m = spec.compile()
    assert m.nu == len(model_def.joints)
    reflected = np.array([configs[j].rotor_inertia * configs[j].gear ** 2 for j in model_def.joints])
    assert np.all(reflected > 0)
    d = mujoco.MjData(m)
    for q in random_configs(m, N_CONFIGS, seed=2):
        m_mj, g_mj = mujoco_m_g(m, d, q)
        m_pin, g_pin = pinocchio_m_g(pin, q)
        assert rel_err(m_mj, m_pin + np.diag(reflected)) < RTOL
        assert rel_err(g_mj, g_pin) < RTOL


def test_ee_site_pose(case: Case, bare: mujoco.MjModel, pin: Pin) -> None:
    """The ``ee`` site is Pinocchio's frame placement of tool0 / panda_hand_tcp."""
    d = mujoco.MjData(bare)
    site = mujoco.mj_name2id(bare, mujoco.mjtObj.mjOBJ_SITE, "ee")
    assert site >= 0
    frame = pin.model.getFrameId(case.ee_frame)
    assert frame < pin.model.nframes
    for q_mj in random_configs(bare, N_CONFIGS, seed=3):
        d.qpos[:] = q_mj
        mujoco.mj_forward(bare, d)
        q = np.zeros(pin.model.nq)
        q[pin.iq] = q_mj
        pinocchio.forwardKinematics(pin.model, pin.data, q)
        pinocchio.updateFramePlacements(pin.model, pin.data)
        placement = pin.data.oMf[frame]
        np.testing.assert_allclose(d.site_xpos[site], placement.translation, rtol=0, atol=1e-10)
        np.testing.assert_allclose(d.site_xmat[site].reshape(3, 3), placement.rotation, rtol=0, atol=1e-10)


def test_drive_table(case: Case, model_def: ModelDef, pin: Pin) -> None:
    """Drive defaults merge per joint, are valid, and their current limits give the URDF efforts."""
    from trackctl.sim.drive import validate_drive

    configs = _urdf.drive_configs(model_def)
    assert tuple(configs) == model_def.joints
    for name, cfg in configs.items():
        validate_drive(cfg, f"drives.{name}")
        assert cfg.mode == "voltage" and cfg.voltage_limit == 48.0
        assert cfg.current_limit is not None
        effort = pin.model.effortLimit[pin.model.joints[pin.model.getJointId(name)].idx_v]
        assert cfg.torque_constant * cfg.current_limit * abs(cfg.gear) == pytest.approx(effort, rel=1e-12)
    # a joint entry overrides only the keys it gives
    default = model_def.drives["default"]
    for joint in model_def.joints:
        override = model_def.drives.get(joint, {})
        for key, value in dataclasses.asdict(configs[joint]).items():
            assert value == override.get(key, default.get(key, value))


def test_urdf_import_details(case: Case, bare: mujoco.MjModel) -> None:
    """Fixed-joint frames survive as bodies, effort clamps are removed, URDF damping is kept."""
    assert mujoco.mj_name2id(bare, mujoco.mjtObj.mjOBJ_BODY, case.ee_frame) >= 0
    assert not np.any(bare.jnt_actfrclimited)
    assert bare.neq == 0
    expected_damping = 0.003 if case.name == "panda" else 0.0  # URDF <dynamics damping>
    np.testing.assert_array_equal(bare.dof_damping, expected_damping)
    assert bare.nmesh > 0  # collision STLs resolved from package:// URIs
    assert bare.ngeom > 0


def test_missing_distribution(monkeypatch: pytest.MonkeyPatch) -> None:
    """A missing example-robot-data distribution is a ModelError on robot.model."""

    def missing(name: str) -> None:
        raise importlib.metadata.PackageNotFoundError(name)

    _urdf.share_dir.cache_clear()
    monkeypatch.setattr(importlib.metadata, "distribution", missing)
    try:
        with pytest.raises(ModelError, match="example-robot-data") as info:
            _urdf.share_dir()
        assert info.value.field == "robot.model"
    finally:
        _urdf.share_dir.cache_clear()


def test_site_path_is_pinocchios_frame_path(case: Case, bare: mujoco.MjModel, pin: Pin) -> None:
    """X_d = kin(q_d) of a whole path at once (trackctl.sim.poses.site_path: body poses composed with the
    site's offset, vectorised) is Pinocchio's placement of the ee frame, row by row."""
    from trackctl.sim.poses import site_path

    site = mujoco.mj_name2id(bare, mujoco.mjtObj.mjOBJ_SITE, "ee")
    frame = pin.model.getFrameId(case.ee_frame)
    configs = random_configs(bare, N_CONFIGS, seed=5)
    x, quat = site_path(bare, site, range(bare.nq), configs)
    assert x.shape == (len(configs), 3) and quat.shape == (len(configs), 4)
    rotation = np.zeros(9)
    for q_mj, xi, quat_i in zip(configs, x, quat, strict=True):
        q = np.zeros(pin.model.nq)
        q[pin.iq] = q_mj
        pinocchio.forwardKinematics(pin.model, pin.data, q)
        pinocchio.updateFramePlacements(pin.model, pin.data)
        placement = pin.data.oMf[frame]
        np.testing.assert_allclose(xi, placement.translation, rtol=0, atol=1e-10)
        mujoco.mju_quat2Mat(rotation, quat_i)
        np.testing.assert_allclose(rotation.reshape(3, 3), placement.rotation, rtol=0, atol=1e-10)
