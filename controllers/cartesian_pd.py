"""Cartesian-space PD with gravity compensation (9.6.1, scheme 2: 直角坐标空间控制方案).

The measured joint positions are turned into the Cartesian pose by forward kinematics
(x = kin(q), MuJoCo's ``ee`` site), compared with the desired pose, and the Cartesian
error drives a virtual spring-damper at the end effector mapped to the joints by the
transposed Jacobian:

    τ = Jᵀ(q) (K_p E + K_v Ė) + G(q)                                      # 9.6.1 scheme 2

E = [x_d − x; r(q_d ⊗ q⁻¹)]: position error [m] and the world-frame rotation vector of
the orientation error [rad]; Ė = Ẋ_d − J q̇ [m/s, rad/s]; J = [J_p; J_r] the site
Jacobian. G(q) [N·m] is the gravity torque at the measured q, from ``mj_rne`` without
acceleration on a private copy of the data with q̇ = 0 (the plant's ``qfrc_bias`` holds
G + h(q, q̇), which would add Coriolis/centrifugal compensation the law does not have).
With G compensated, a fixed target is reached with zero steady-state error (the spring
K_p E is the only remaining static force). No inverse of J is needed, so the law stays
bounded at singularities (it just loses authority along the singular direction).

Parameters (each a scalar or one value per axis x, y, z):

``kp_position`` [N/m] (2000), ``kv_position`` [N·s/m] (200),
``kp_orientation`` [N·m/rad] (100), ``kv_orientation`` [N·m·s/rad] (10),
``orientation`` (true): control the orientation too; false: position only (rows of J_p),
``gravity`` (true): add G(q); false shows the gravity-induced steady-state error.

The joint torque τ is commanded directly to torque drives and converted to the terminal
voltage U_a = R_a τ/(k_a·gear) + k_b·gear·q̇ [V] for voltage drives
(:class:`trackctl.sim.drive.CommandMap`).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from trackctl.config import PerAxis, param
from trackctl.controller import Controller, Law, Plant, Run
from trackctl.errors import ConfigError
from trackctl.sim.taskspace import TaskSpace, axes, require_task_space

PATH = "controller"


@dataclass(frozen=True)
class CartesianPDParams:
    """``controller:`` of ``cartesian_pd`` (gains: one number, or one per axis x, y, z)."""

    kp_position: PerAxis = param((2000.0,), unit="N/m", ge=0.0, doc="K_p of the position")
    kv_position: PerAxis = param((200.0,), unit="N·s/m", ge=0.0, doc="K_v of the position")
    kp_orientation: PerAxis = param((100.0,), unit="N·m/rad", ge=0.0, doc="K_p of the orientation")
    kv_orientation: PerAxis = param((10.0,), unit="N·m·s/rad", ge=0.0, doc="K_v of the orientation")
    orientation: bool = param(True, doc="control the orientation too; false: position only")
    gravity: bool = param(True, doc="add G(q); false shows the gravity-induced steady-state error")


class CartesianPD(Controller):
    """τ = Jᵀ (K_p E + K_v Ė) + G(q) (9.6.1 scheme 2)."""

    name = "cartesian_pd"
    Params = CartesianPDParams
    space = "task"

    def __init__(self, params: CartesianPDParams, plant: Plant) -> None:
        super().__init__(params, plant)
        require_task_space(plant.ee_site, plant.model, plant.joint_dofs, self.name)
        self.gains = gains = {
            key: axes(getattr(params, key), 3, f"{PATH}.{key}")
            for key in ("kp_position", "kv_position", "kp_orientation", "kv_orientation")
        }
        rows = 6 if params.orientation else 3
        self.kp = np.concatenate([gains["kp_position"], gains["kp_orientation"]])[:rows]
        self.kv = np.concatenate([gains["kv_position"], gains["kv_orientation"]])[:rows]
        self._gravity_data: tuple[mujoco.MjModel, mujoco.MjData] | None = None

    def blockwise(self) -> bool:  # start binds one block's rows; per-run state is reset in reset()
        return type(self).start is CartesianPD.start  # (a subclass with its own start says so itself)

    def start(self, run: Run) -> Law:
        table = run.reference
        if table.x is None or table.quat is None or table.dx is None:
            raise ConfigError("trajectory", "cartesian_pd needs the task reference of the ee site")
        m = run.model
        task = TaskSpace(m, run.data, self.plant.ee_site, self.params.orientation)
        rows, n = task.rows, m.nv
        kp, kv, force, tmp = self.kp, self.kv, np.zeros(rows), np.zeros(rows)
        tau, gravity, tmp_n = np.zeros(n), np.zeros(n), np.zeros(n)
        # G(q): a data of its own whose qvel stays 0, so mj_rne without acceleration is gravity only;
        # made at the run's first block from its initial state, and kept for the later blocks
        if table.first == 0 or self._gravity_data is None or self._gravity_data[0] is not m:
            self._gravity_data = (m, mujoco.MjData(m))
            self._gravity_data[1].qpos[:] = run.data.qpos
        g_data = self._gravity_data[1]
        g_qpos, qadr = g_data.qpos, self.plant.qpos_adr
        compensate = self.params.gravity
        commands, q, dq, out = self.plant.commands, run.q, run.dq, run.command
        rx, rquat, rdx = table.x, table.quat, table.dx

        def law(i: int) -> None:
            task.update(rx[i], rquat[i], rdx[i], dq)
            np.multiply(kp, task.error, out=force)  # F = K_p E + K_v Ė
            np.multiply(kv, task.error_rate, out=tmp)
            np.add(force, tmp, out=force)
            np.matmul(task.jac_t, force, out=tau)  # τ = Jᵀ F
            if compensate:
                g_qpos[qadr] = q
                mujoco.mj_kinematics(m, g_data)
                mujoco.mj_comPos(m, g_data)
                mujoco.mj_rne(m, g_data, 0, gravity)  # qvel = 0: no Coriolis/centrifugal part
                np.add(tau, gravity, out=tau)
            commands.command(tau, dq, out, tmp_n)

        return law

    def describe(self) -> dict[str, object]:
        p = self.params
        return {
            **{k: v.tolist() for k, v in self.gains.items()},
            "orientation": p.orientation,
            "gravity": p.gravity,
        }
