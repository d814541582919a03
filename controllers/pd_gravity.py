"""Independent-joint PD with feedforward compensation of gravity (and Coriolis) torques (9.1.4).

The disturbance torque of 9.1.4, τ_D = τ_G + τ_C + τ_e, is partly computable: the
compensation torque τ_com [N·m] (joint side) cancels gravity (``compensate: gravity``,
τ_com = G_a) or gravity and centrifugal/Coriolis torques (``gravity_coriolis``,
τ_com = G_a + h_a), computed from the controller's model (:mod:`trackctl.sim.dynamics`)
at the measured state (q, q̇) or at the desired state (q_d, q̇_d) (``compensate_at``).
The error of 9.1.4 then keeps only nR_a[T_G + T_C + T_e/s − T_com]: with τ_com equal to the
gravity load, e_ssp = n R_a T_e/(k_a k_p) instead of n R_a (T_G + T_e)/(k_a k_p).

voltage drives:  U_a = (k_p e + k_v ė)/n + R_a τ_com/(k_a·gear)      [V]
torque drives:   τ   =  k_p e + k_v ė + τ_com                         [N·m]

The PD part is exactly ``pd`` (9.1.2; same gains ``kp``/``kv`` or ``wn``/``zeta`` and
``derivative``). As in the chapter, τ_com is *added to the motor torque*: in voltage mode its
voltage is only the resistive part R_a·i_com = R_a τ_com/(k_a·gear); the back-EMF stays in the
PD loop, whose damping k_a k_b is part of the designed 9.1.3 closed loop (the voltage
``trackctl.sim.drive.voltage_for_torque`` with q̇ = 0).

``gravity: engine`` uses MuJoCo's own gravity compensation (every body ``gravcomp = 1``, the
controlled joints ``actuatorgravcomp``, set in the spec before compiling): the exact G(q) of the
plant at every physics step, only for ``compensate: gravity`` at ``measured`` with an exact model;
``engine: true`` runs the PD part in the dcmotors' on-board controllers too (as ``pd``'s).

With ``gravity: engine`` the compensation is a joint torque MuJoCo adds to the actuator
force (``qfrc_actuator``), not a motor current: it is not bounded by the drives' voltage or
current limits, and the ``torque``/``current``/``voltage`` columns show the drives' share
only (the trajectory is the Python path's while no limit binds).

Per tick the law is u_i = [B | F[i]] [y; z; 1]: the PD part's F[i] − W z and τ_com = B_τ y, with y
the model terms of the tick. At the measured state with an exact model they come from the plant's
data at the measured state: G(q) = −(M g)ᵀ J_c from one ``mj_jacSubtreeCom`` of the world body
(M the total mass, J_c the Jacobian of the centre of mass; re-weighted when a payload lands), or
h + G = the step's ``qfrc_bias``; with a model error, from the controller's own model at the
measured q (q̇). At the desired state τ_com is precomputed for the whole run.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from typing import Any, Literal

import mujoco
import numpy as np

from trackctl.config import join, param
from trackctl.controller import Controller, Law, LinearModel, Plant, Run
from trackctl.controllers.affine import TickRows, affine_law
from trackctl.controllers.pd import PD, PDParams, pd_servos
from trackctl.errors import ConfigError
from trackctl.sim.dynamics import DynamicsModel, ModelErrorConfig

PATH = "controller"


@dataclass(frozen=True)
class PDGravityParams(PDParams):
    """``controller:`` of ``pd_gravity``: the PD keys plus the compensation."""

    compensate: Literal["gravity", "gravity_coriolis"] = param(
        "gravity", doc="τ_com = G_a (gravity) or G_a + h_a (gravity_coriolis)"
    )
    compensate_at: Literal["measured", "desired"] = param(
        "measured", doc="evaluate τ_com at (q, q̇) or at (q_d, q̇_d) (precomputed)"
    )
    model_error: ModelErrorConfig = param(factory=ModelErrorConfig, doc="how the model is wrong")
    gravity: Literal["python", "engine"] = param("python", doc="τ_com here, or MuJoCo's gravity compensation")


def prepare_engine_gravity(spec: mujoco.MjSpec, joint_names: tuple[str, ...]) -> None:
    """MuJoCo's gravity compensation of every body, applied through the controlled joints' actuators."""
    for body in spec.bodies:
        if body.parent is not None and body is not spec.worldbody:
            body.gravcomp = 1.0
    for joint in joint_names:
        spec.joint(joint).actgravcomp = True


class PDGravity(Controller):
    """PD (9.1.2) plus τ_com = G_a (+ h_a) at the measured or desired state (9.1.4)."""

    name = "pd_gravity"
    Params = PDGravityParams

    def __init__(self, params: PDGravityParams, plant: Plant) -> None:
        super().__init__(params, plant)
        self.pd = PD(params, plant)
        self.coriolis = params.compensate == "gravity_coriolis"
        self.desired = params.compensate_at == "desired"
        error = params.model_error
        if params.gravity == "engine":
            if self.coriolis or self.desired:
                raise ConfigError(
                    join(PATH, "gravity"),
                    "gravity: engine is MuJoCo's compensation of G(q) at the true state: only with "
                    "compensate: gravity and compensate_at: measured",
                )
            if error.payload_mass != 0.0 or error.mass_scale != 1.0:
                raise ConfigError(
                    join(PATH, "gravity"),
                    "gravity: engine compensates the plant's own gravity: no model_error.payload_mass "
                    "or mass_scale",
                )
        if params.engine and params.gravity != "engine":
            raise ConfigError(
                join(PATH, "engine"),
                "the on-board PD has no input for a Python torque: needs gravity: engine",
            )
        self.model = DynamicsModel(
            plant.model, plant.spec, plant.joint_dofs, plant.q0, site=plant.ee_site, error=error
        )

    def edit_spec(self, spec: mujoco.MjSpec) -> bool:
        changed = self.pd.edit_spec(spec)
        if self.params.gravity == "engine":
            prepare_engine_gravity(spec, self.plant.joint_names)
            changed = True
        return changed

    def runs_in_engine(self) -> bool:
        return self.pd.runs_in_engine()

    def blockwise(self) -> bool:  # start binds one block's rows; per-run state is reset in reset()
        return type(self).start is PDGravity.start  # (a subclass with its own start says so itself)

    def start(self, run: Run) -> Law:
        """The PD law plus τ_com: from the engine, precomputed (desired state) or from the tick's terms."""
        if self.params.gravity == "engine":
            return self.pd.start(run)  # MuJoCo adds G(q) at the joints
        model = self.model
        model.bind(run.model, run.data)
        w, f = self.pd.feedback(run)
        gain = self.plant.commands.torque_gain
        if self.desired:  # τ_com(q_d, q̇_d): known for the whole run
            table, tau = run.reference, np.zeros(self.plant.n_joints)
            for i in range(table.rows):
                if self.coriolis:
                    model.bias(table.q[i], table.dq[i], tau)
                else:
                    model.gravity(table.q[i], tau)
                f[i] += gain * tau
            return affine_law(w, f, run)
        return self._measured_law(w, f, run)

    def _measured_law(self, w: np.ndarray, f: np.ndarray, run: Run) -> Law:
        """u_i = [B | F[i]] [y; z; 1]: y the tick's model terms, B = [B_τ | −W] (module docstring)."""
        m, d, model = run.model, run.data, self.model
        dofs = np.asarray(self.plant.joint_dofs)
        gain = self.plant.commands.torque_gain
        n, nv = len(dofs), m.nv
        rows = np.arange(n)
        error = self.params.model_error
        reweight: Callable[[], None] | None = None  # G's weights follow the plant's total mass
        subtree_mass, mass = np.ones(1), [1.0]
        if self.coriolis and model.exact_rigid:  # h + G = the step's qfrc_bias
            b, y, term = self._layout(w, nv, run)
            b[rows, dofs] = gain
            fill = partial(np.copyto, term, d.qfrc_bias)  # C-level: no Python frame a tick

        elif not self.coriolis and error.payload_mass == 0.0 and error.mass_scale == 1.0:
            # G = −Σ m_b J_bᵀ g = −M J_cᵀ g (J_c: the Jacobian of the whole arm's centre of mass)
            b, y, term = self._layout(w, 3 * nv, run)
            jac, jac_subtree_com = term.reshape(3, nv), mujoco.mj_jacSubtreeCom
            gravity = np.asarray(m.opt.gravity, dtype=float)
            subtree_mass = m.body_subtreemass  # a view: a payload picked up during the run shows here

            def reweight() -> None:
                mass[0] = float(subtree_mass[0])
                for k in range(3):
                    b[rows, k * nv + dofs] = -mass[0] * gravity[k] * gain

            reweight()
            fill = partial(jac_subtree_com, m, d, jac, 0)

        else:  # the controller's own model at the measured state
            b, y, term = self._layout(w, n, run)
            b[rows, rows] = gain
            q, dq = run.q, run.dq
            fill = (
                partial(model.bias, q, dq, term, measured=True)
                if self.coriolis
                else partial(model.gravity, q, term)
            )

        law_rows = TickRows(b, f)
        dots, block, z, out = law_rows.dots, TickRows.BLOCK, run.z, run.command
        tail = y[-1 - len(z) : -1]
        direct = out.flags.c_contiguous and out.dtype == np.float64
        result = out if direct else np.zeros(n)
        total = subtree_mass.data  # a memoryview: its items are Python floats, no NumPy scalar a tick

        def law(i: int) -> None:
            k, j = divmod(i, block)
            if total[0] != mass[0] and reweight is not None:
                reweight()
                law_rows.set_constant(b)
            if k != law_rows.block:
                law_rows.fill(k)
            fill()
            tail[:] = z
            dots[j](y, result)
            if not direct:
                out[:] = result

        return law

    @staticmethod
    def _layout(w: np.ndarray, width: int, run: Run) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """B = [0 (n, width) | −W], y1 = [term; z; 1] and the view ``term`` of its first ``width`` entries."""
        b = np.hstack([np.zeros((w.shape[0], width)), -w])
        y = np.zeros(width + run.z.shape[0] + 1)
        y[-1] = 1.0
        return b, y, y[:width]

    def describe(self) -> dict[str, Any]:
        p = self.params
        out = {**self.pd.describe(), "compensate": p.compensate, "compensate_at": p.compensate_at}
        out["model_error"] = self.model.describe()
        if p.gravity == "engine":
            out["gravity"] = "engine"
        return out

    def linear_model(self) -> LinearModel:
        return LinearModel(
            pd_servos(self.plant, self.pd.kp, self.pd.kv, self.params.derivative), gravity_compensated=True
        )
