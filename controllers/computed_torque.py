"""Computed-torque control (9.5.3), the control-law partitioning of 9.5.1/9.5.2.

    τ = D_a(q) [q̈_d + K_v ė + K_p e] + h_a(q, q̇) + G_a(q) + F_a(q̇)          [N·m]

e = q_d − q [rad], ė = q̇_d − q̇ [rad/s]; D_a, h_a, G_a, F_a are the controller's model
(:mod:`trackctl.sim.dynamics`) at the measured state. With a model equal to the plant the closed loop
is D(q)[ë + K_v ė + K_p e] = 0, i.e. ë_i + k_vi ė_i + k_pi e_i = 0 for every joint.

Drives: torque drives take τ; voltage drives take the voltage that makes the (L_a = 0) DC motor
deliver τ at the measured speed, U_a = R_a τ/(k_a·gear) + k_b·gear·q̇ [V]
(:class:`trackctl.sim.drive.CommandMap`), the exact inverse of the motor model.

Per tick: the servo acceleration v = A[i] − W_v z (A = q̈_d + K_v q̇_d + K_p q_d over the run, W_v the
gains on the state), r = D_a v + h_a + G_a, then u = B [r; z] with τ = r + f ⊙ q̇ mapped to each
drive's command. With an exact rigid-body model r = M v + ``qfrc_bias`` of the plant's data at the
measured state (``mj_mulM`` on the step's mass matrix, rotor inertia included): five calls a tick.
With a model error r comes from the controller's own model at the measured state.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from trackctl.chapter import design
from trackctl.config import PerJoint, param, unit_mass_gains
from trackctl.controller import Controller, JointServo, Law, LinearModel, Plant, Run
from trackctl.controllers.affine import TickRows
from trackctl.sim.dynamics import DynamicsModel, ModelErrorConfig
from trackctl.sim.plant import joint_terms


@dataclass(frozen=True)
class ComputedTorqueParams:
    """``controller:`` of ``computed_torque``."""

    kp: PerJoint | None = param(None, unit="1/s²", doc="K_p (or give wn)")
    kv: PerJoint | None = param(None, unit="1/s", doc="K_v (default 2√k_p: critically damped)")
    wn: PerJoint | None = param(None, unit="rad/s", doc="ω_n instead of kp/kv: k_p = ω_n², k_v = 2ζω_n")
    zeta: PerJoint | None = param(None, unit="–", doc="ζ with wn (default 1)")
    model_error: ModelErrorConfig = param(factory=ModelErrorConfig, doc="how the model is wrong")


def unit_mass_servos(plant: Plant, kp: np.ndarray, kv: np.ndarray) -> tuple[JointServo, ...]:
    """Per joint, the error equation ë + k_v ė + k_p e = 0 that an exact model leaves (9.5.3), on the
    joint's inertia M_ii(q0)."""
    terms = joint_terms(plant.model, plant.q0, plant.joint_dofs)
    out = []
    for i, drive in enumerate(plant.drives):
        n, m, b = drive.n, float(terms.inertia[i]), float(terms.friction[i])
        loop = design.JointLoop.partitioned(float(kp[i]), float(kv[i]), m)
        servo = JointServo(
            loop, float(kp[i]), float(kv[i]), "acceleration", n * n * m, n * n * b, slide=bool(terms.slide[i])
        )
        out.append(servo)
    return tuple(out)


class ComputedTorque(Controller):
    """τ = D_a(q)(q̈_d + K_v ė + K_p e) + h_a + G_a + F_a (9.5.3)."""

    name = "computed_torque"
    Params = ComputedTorqueParams

    def __init__(self, params: ComputedTorqueParams, plant: Plant) -> None:
        super().__init__(params, plant)
        kp, kv = unit_mass_gains(params.kp, params.kv, params.wn, params.zeta, "controller", critical=True)
        self.kp, self.kv = np.asarray(kp, dtype=float), np.asarray(kv, dtype=float)
        self.model = DynamicsModel(
            plant.model, plant.spec, plant.joint_dofs, plant.q0, site=plant.ee_site, error=params.model_error
        )

    def blockwise(self) -> bool:  # start binds one block's rows; per-run state is reset in reset()
        return type(self).start is ComputedTorque.start  # (a subclass with its own start says so itself)

    def start(self, run: Run) -> Law:
        model = self.model
        model.bind(run.model, run.data)
        m, d = run.model, run.data
        dofs = np.asarray(self.plant.joint_dofs)
        n, nv, nz = len(dofs), m.nv, run.z.shape[0]
        table, rows = run.reference, np.arange(n)
        wv = np.zeros((nv, nz))
        wv[dofs, run.q_index] = self.kp
        wv[dofs, run.dq_index] = self.kv
        a = np.zeros((table.rows, nv))
        a[:, dofs] = table.ddq + table.dq * self.kv + table.q * self.kp
        commands = self.plant.commands
        tg, eg = commands.torque_gain, commands.emf_gain
        # y1 = [r_terms; z; 1] and u = B y1: the torque terms r times g_τ, (g_τ f + g_e) q̇ from z
        exact = model.exact_rigid
        width = 2 * nv if exact else n  # exact: [M v; h + G], else [D_a v + h_a + G_a]
        y1 = np.zeros(width + nz + 1)
        y1[-1] = 1.0
        b = np.zeros((n, width + nz + 1))
        if exact:
            b[rows, dofs] = tg
            b[rows, nv + dofs] = tg
        else:
            b[rows, rows] = tg
        b[rows, width + run.dq_index] += tg * model.friction_coef + eg
        head, bias_part, tail, state1 = y1[:nv], y1[nv : 2 * nv], y1[width : width + nz], y1[width:]
        acc_rows = TickRows(-wv, a)  # v = [−W_v | A[i]] [z; 1]
        wa_dots, b_dot, block = acc_rows.dots, b.dot, TickRows.BLOCK
        out, z, acc = run.command, run.z, np.zeros(nv)
        direct = out.flags.c_contiguous and out.dtype == np.float64
        result = out if direct else np.zeros(n)
        if exact:
            bias, mul_m = d.qfrc_bias, mujoco.mj_mulM

            def law(i: int) -> None:
                k, j = divmod(i, block)
                if k != acc_rows.block:
                    acc_rows.fill(k)
                tail[:] = z
                wa_dots[j](state1, acc)  # v
                mul_m(m, d, head, acc)  # D v (the step's mass matrix)
                bias_part[:] = bias  # h + G
                b_dot(y1, result)
                if not direct:
                    out[:] = result

            return law
        terms, v, q, dq = y1[:n], np.zeros(n), run.q, run.dq

        def law_model(i: int) -> None:
            k, j = divmod(i, block)
            if k != acc_rows.block:
                acc_rows.fill(k)
            tail[:] = z
            wa_dots[j](state1, acc)
            np.take(acc, dofs, out=v, mode="clip")
            model.inverse_dynamics(q, dq, v, terms, measured=True)  # D_a v + h_a + G_a
            b_dot(y1, result)
            if not direct:
                out[:] = result

        return law_model

    def describe(self) -> dict[str, Any]:
        return {"kp": self.kp.tolist(), "kv": self.kv.tolist(), "model_error": self.model.describe()}

    def linear_model(self) -> LinearModel:
        servos = unit_mass_servos(self.plant, self.kp, self.kv)
        return LinearModel(servos, gravity_compensated=True, fixed_spring=False)
