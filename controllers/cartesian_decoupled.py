"""Dynamically decoupled Cartesian control (9.6.2, 直角坐标解耦控制).

The arm's dynamics in Cartesian variables (9.6.2)

    F = V(q) Ẍ + U(q, q̇) + P(q),   τ = Jᵀ(q) F

with the Cartesian mass matrix V = Λ = (J D⁻¹ Jᵀ)⁻¹, U = Λ (J D⁻¹ h − J̇ q̇) and
P = Λ J D⁻¹ G (D [kg·m²] the joint inertia matrix, h [N·m] the Coriolis/centrifugal and
G [N·m] the gravity torques), are linearised and decoupled like the joint-space
partitioned law: the unit-mass servo

    Ẍ* = Ẍ_d + K_v Ė + K_p E

is applied through the model, F = Λ Ẍ* + U + P, τ = Jᵀ F, so that every Cartesian axis
obeys its own critically damped (ζ = 1) error equation Ë + K_v Ė + K_p E = 0.
E = [x_d − x; r(q_d ⊗ q⁻¹)] (position [m], world-frame rotation vector of the
orientation error [rad]) and Ė = Ẋ_d − J q̇; J = [J_p; J_r] the ``ee`` site Jacobian.

Implementation (the model is the plant itself, read from MuJoCo's live data after
``mj_step1``): J from ``mj_jacSite``, J̇ q̇ from ``mj_jacDot``, J D⁻¹ by ``mj_solveM`` on
the step's factorisation of D (no dense inverse), Λ⁻¹ = J D⁻¹ Jᵀ factorised in place by
``mju_cholFactor`` and applied by ``mju_cholSolve``, h + G = ``qfrc_bias``. The torque is
evaluated as

    τ = Jᵀ Λ (Ẍ* − J̇ q̇) + h + G + F_v(q̇) + (I − Jᵀ J̄ᵀ) τ_N

which equals Jᵀ(Λ Ẍ* + U + P) for a non-redundant arm (J square: Jᵀ Λ J D⁻¹ = I). For
the redundant Panda (7 joints, 6-D task) the term h + G also compensates the null-space
share (I − Jᵀ J̄ᵀ)(h + G), so that gravity does not act on the self-motion, and the
posture torque τ_N = k_N (q_home − q) − d_N q̇ is projected by the dynamically consistent
null-space projector, J̄ = D⁻¹ Jᵀ Λ, which leaves the task acceleration untouched
(J D⁻¹ (I − Jᵀ J̄ᵀ) = 0). F_v = f ⊙ q̇ is the plant's viscous joint friction (dof damping
plus the drive's reflected f_m·gear²), compensated unless ``friction: false``.

Near a singularity Λ⁻¹ loses rank. Its smallest eigenvalue σ_min is tracked each tick by
one warm-started inverse iteration on the Cholesky factor (exact eigen-decomposition only
when the estimate comes within a factor 2 of the threshold); when σ_min falls below
``singular_threshold`` ε the damped inverse Λ = Σ σ_i/(σ_i² + μ²) v_i v_iᵀ with
μ² = ε² − σ_min² is used (continuous at σ_min = ε, bounded by 1/(2μ) as σ_min → 0).
The fraction of control ticks where it engaged is reported as ``singular_fraction`` in
metrics.json (``singular_ticks``: their number).

Parameters:

``wn`` [rad/s] and ``zeta`` [-] (K_p = ω_n², K_v = 2ζω_n), or ``kp`` [1/s²] and ``kv``
[1/s] — each a scalar or one value per task axis (x, y, z, rx, ry, rz); default
ω_n = 20 rad/s, ζ = 1.
``orientation`` (true): 6-D task; false: position only (3-D, J = J_p).
``singular_threshold`` ε [eigenvalue units of J D⁻¹ Jᵀ: 1/kg translation, 1/(kg·m²)
rotation] (1e-3).
``null_stiffness`` k_N [N·m/rad] (10), ``null_damping`` d_N [N·m·s/rad] (2),
``posture`` q_home [rad] (default: the initial configuration) — used when the arm has
more joints than task rows.
``friction`` (true): compensate the plant's viscous joint friction.

Torque drives take τ; voltage drives U_a = R_a τ/(k_a·gear) + k_b·gear·q̇ [V]
(:func:`trackctl.sim.drive.voltage_for_torque`), exact for L_a = 0 below the limits.

Per tick the law takes fourteen calls (seventeen for a redundant arm), each one MuJoCo or NumPy
call on arrays bound once per block of ticks: J and J̇ by ``mj_jacSite``/``mj_jacDot``, written
straight into
the columns of one block B whose product with the joint velocity gives [J q̇; J̇ q̇; q̇] at once;
the orientation error from one ``mju_subQuat`` of the step's ``site_xquat`` and the tick's q_d,
r(q_d ⊗ q⁻¹) = −R(q_d) r(q_d⁻¹ ⊗ q), whose rotation to the world frame by the known R(q_d) rides in
the tick's matrix; Ẍ* − J̇ q̇ = [S_i | P[i]] u as one product (P = Ẍ_d + K_v Ẋ_d in the last column,
the K_p-weighted −R(q_d) in S_i, per tick: :class:`~trackctl.controllers.affine.TickRows`); for a
redundant arm the projected
posture torque folded into the one solve with Λ:
τ = Jᵀ Λ (Ẍ* − J̇ q̇ − J D⁻¹ τ_N) + h + G + F_v + τ_N (the same as above, regrouped);
and τ = B u, one product over the same vector u that holds every operand (F, h + G, E, J q̇,
J̇ q̇, q̇, and for a redundant arm q and J D⁻¹ τ_N).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from trackctl.config import PerAxis, PerJoint, param, unit_mass_gains
from trackctl.controller import Controller, Law, Plant, Run
from trackctl.controllers.affine import TickRows
from trackctl.errors import ConfigError
from trackctl.sim.plant import joint_viscous_friction
from trackctl.sim.taskspace import axes, quat_to_mat, require_task_space

PATH = "controller"
_MIN_PIVOT = 1e-14  # Cholesky pivots below this count as rank loss


@dataclass(frozen=True)
class CartesianDecoupledParams:
    """``controller:`` of ``cartesian_decoupled``."""

    wn: PerAxis | None = param(
        None, unit="rad/s", doc="ω_n per task axis: K_p = ω_n², K_v = 2ζω_n (default 20)"
    )
    zeta: PerAxis | None = param(None, unit="–", doc="ζ per task axis (default 1)")
    kp: PerAxis | None = param(None, unit="1/s²", doc="K_p per task axis instead of wn")
    kv: PerAxis | None = param(None, unit="1/s", doc="K_v per task axis (default 0)")
    orientation: bool = param(True, doc="6-D task; false: position only (3-D)")
    singular_threshold: float = param(1e-3, ge=0.0, doc="ε, smallest admissible eigenvalue of J D⁻¹ Jᵀ")
    null_stiffness: float = param(10.0, unit="N·m/rad", ge=0.0, doc="k_N of the null-space posture")
    null_damping: float = param(2.0, unit="N·m·s/rad", ge=0.0, doc="d_N of the null-space posture")
    posture: PerJoint | None = param(None, unit="rad", doc="q_home of the null-space posture (default q0)")
    friction: bool = param(True, doc="compensate the plant's viscous joint friction")


class CartesianDecoupled(Controller):
    """F = Λ(Ẍ_d + K_v Ė + K_p E) + U + P, τ = Jᵀ F (9.6.2), null-space posture, damped near singularities."""

    name = "cartesian_decoupled"
    Params = CartesianDecoupledParams
    space = "task"

    def __init__(self, params: CartesianDecoupledParams, plant: Plant) -> None:
        super().__init__(params, plant)
        require_task_space(plant.ee_site, plant.model, plant.joint_dofs, self.name)
        rows, n = (6 if params.orientation else 3), plant.model.nv
        self.rows, self.n = rows, n
        for key in ("wn", "zeta", "kp", "kv"):  # one number for every axis, or one per axis of the task
            axes(getattr(params, key) or (0.0,), rows, f"{PATH}.{key}")
        wn = params.wn if params.wn is not None or params.kp is not None or params.kv is not None else (20.0,)
        kp, kv = unit_mass_gains(params.kp, params.kv, wn, params.zeta, PATH, critical=False)
        self.kp, self.kv = axes(kp, rows, f"{PATH}.kp"), axes(kv, rows, f"{PATH}.kv")
        self.redundant = n > rows and (params.null_stiffness > 0 or params.null_damping > 0)
        self.posture = np.asarray(params.posture if params.posture is not None else plant.q0, dtype=float)
        self._friction = joint_viscous_friction(plant.model, np.asarray(plant.joint_dofs))
        self._eps = params.singular_threshold
        # work arrays (no allocation per tick)
        self._jminv = np.zeros((rows, n))  # J D⁻¹
        self.lambda_inv = np.zeros((rows, rows))  # Λ⁻¹ = J D⁻¹ Jᵀ
        self._chol = np.zeros((rows, rows))  # its Cholesky factor
        self._acc = np.zeros(rows)  # Ẍ* − J̇ q̇
        self._tau = np.zeros(n)
        self._tau_null = np.zeros(n)
        self._tmp_n = np.zeros(n)
        self._v = np.ones(rows) / math.sqrt(rows)  # tracked eigenvector of σ_min
        self._w = np.zeros(rows)
        self.reset()

    def reset(self) -> None:
        """Per-run state: the tracked eigenvector and the counters."""
        self._v[:] = 1.0 / math.sqrt(self.rows)
        self._w[:] = 0.0
        self._iterate = [self._v, self._w]  # inverse iteration: the latest estimate first
        self.sigma_min_estimate = math.inf  # last tracked σ_min (upper estimate)
        self._damped: tuple[np.ndarray, np.ndarray] | None = None  # (V, σ/(σ² + μ²)) when engaged
        self.ticks = 0
        self.singular_ticks = 0
        self.min_sigma = math.inf  # smallest tracked σ_min over the run

    # ------------------------------------------------------------------ Λ near singularities

    def _eigen(self) -> None:
        """Near a singularity (rare): exact eigen-decomposition of Λ⁻¹ (allocates), damping if needed."""
        sigma, vecs = np.linalg.eigh(self.lambda_inv)
        self._v[:] = vecs[:, 0]
        self.sigma_min_estimate = float(sigma[0])
        self.min_sigma = min(self.min_sigma, float(sigma[0]))
        if sigma[0] < self._eps:
            mu2 = self._eps**2 - max(float(sigma[0]), 0.0) ** 2
            self._damped = (vecs, np.maximum(sigma, 0.0) / (sigma**2 + mu2))

    def apply_lambda(self, vec: np.ndarray, out: np.ndarray) -> None:
        """``out`` = Λ ``vec`` (damped near singularities) at the last tick's factorisation."""
        if self._damped is None:
            mujoco.mju_cholSolve(out, self._chol, vec)
        else:
            vecs, gains = self._damped
            out[:] = vecs @ (gains * (vecs.T @ vec))

    def task_inertia(self) -> np.ndarray:
        """Λ (rows × rows) at the last tick (diagnostics and tests; allocates)."""
        out = np.zeros((self.rows, self.rows))
        eye = np.eye(self.rows)
        for i in range(self.rows):
            self.apply_lambda(eye[i], out[i])
        return out

    # ------------------------------------------------------------------ the law

    def blockwise(self) -> bool:  # start binds one block's rows; per-run state is reset in reset()
        return type(self).start is CartesianDecoupled.start  # (a subclass with its own start says so itself)

    def start(self, run: Run) -> Law:
        """The law on the run's data at the measured state (module docstring).

        Memory is laid out so that products replace sums. One vector u holds every operand
        of the tick and one column-major block B their coefficients in τ:

            u = [F | 0 | h + G | E | J q̇ | J̇ q̇ | q̇ | (q | J D⁻¹ τ_N) | 1]
            B = [Jᵀ | J̇ᵀ | I | 0 | 0 | 0 | f (− d_N) | (−k_N | 0) | (c_N)]

        so that τ = B u = Jᵀ F + h + G + F_v (+ τ_N) is one product. MuJoCo writes J and J̇ as
        rows into B's first 2r columns, so that B[:, :2r + n]ᵀ q̇ = [J q̇; J̇ q̇; q̇] fills u's
        middle in one product (the zeros of u face J̇ in τ). Ẍ* − J̇ q̇ (− J D⁻¹ τ_N) is
        [S | P[i]] u[E:], one product with the tick's row of P in the last column.
        """
        table = run.reference
        if table.x is None or table.quat is None or table.dx is None or table.ddx is None:
            raise ConfigError("trajectory", "cartesian_decoupled needs the task reference of the ee site")
        m, d = run.model, run.data
        rows, n = self.rows, self.n
        site = self.plant.ee_site
        body = int(m.site_bodyid[site])
        q, dq = run.q, run.dq
        redundant, orientation = self.redundant, self.params.orientation
        # offsets into u (and the columns of B)
        o_bias, o_e = 2 * rows, 2 * rows + n
        o_jq = o_e + rows  # J q̇, J̇ q̇, q̇: the product with q̇
        o_dq = o_jq + 2 * rows
        o_q = o_dq + n
        o_ns = o_q + (n if redundant else 0)
        o_one = o_ns + (rows if redundant else 0)
        width = o_one + 1
        big = np.zeros((n, width), order="F")
        jac, jac_t = big[:, :rows].T, big[:, :rows]  # (rows, n) C-contiguous view, and Jᵀ
        jacp, jacr = jac[:3], jac[3:] if self.params.orientation else None
        jdot = big[:, rows : 2 * rows].T
        jdp, jdr = jdot[:3], jdot[3:] if self.params.orientation else None
        diag = np.arange(n)
        big[diag, o_bias + diag] = 1.0  # + h + G
        if self.params.friction:  # + F_v = f ⊙ q̇
            big[diag, o_dq + diag] += self._friction
        u = np.zeros(width)
        u[-1] = 1.0
        force, bias_part, u_dq = u[:rows], u[o_bias:o_e], u[o_jq:o_q]
        e_pos, e_rot, tail = u[o_e : o_e + 3], u[o_e + 3 : o_jq], u[o_e:]
        # Ẍ* − J̇ q̇ = Ẍ_d + K_v (Ẋ_d − J q̇) + K_p E − J̇ q̇ = [S | P[i]] u[E:]
        s_mat = np.zeros((rows, width - o_e - 1))
        s_mat[:3, :3] = np.diag(self.kp[:3])  # the rotation part K_p (−R(q_d)) is the tick's (below)
        s_mat[:, rows : 2 * rows] = -np.diag(self.kv)
        s_mat[:, 2 * rows : 3 * rows] = -np.eye(rows)
        if redundant:  # + τ_N = c_N − k_N q − d_N q̇, and its task share − J D⁻¹ τ_N
            stiffness, damping = self.params.null_stiffness, self.params.null_damping
            c_null = stiffness * self.posture
            big[diag, o_dq + diag] -= damping
            big[diag, o_q + diag] = -stiffness
            big[:, -1] = c_null
            s_mat[:, o_ns - o_e : o_one - o_e] = -np.eye(rows)
            null = np.zeros((n, width - o_dq))  # τ_N = N u[q̇:]
            null[diag, diag] = -damping
            null[diag, n + diag] = -stiffness
            null[:, -1] = c_null
            q_part, ns_part, u_null, tn = u[o_q:o_ns], u[o_ns:o_one], u[o_dq:], self._tau_null
        rotation = (
            [((slice(3, 6), slice(3, 6)), -self.kp[3:, None] * quat_to_mat(table.quat))]
            if orientation
            else []
        )
        acc_rows = TickRows(  # K_p (−R(q_d)) in S_i; X_d's position (and orientation) rows kept with it
            s_mat,
            table.ddx[:, :rows] + table.dx[:, :rows] * self.kv,
            rotation,
            (table.x, table.quat) if orientation else (table.x,),
        )
        acc_dots, block = acc_rows.dots, TickRows.BLOCK
        x_rows, quat_rows = acc_rows.vector_rows[0], acc_rows.vector_rows[-1]  # (quat's: with orientation)
        xpos, xquat = d.site_xpos[site], d.site_xquat[site]
        acc, jminv, chol, bias = self._acc, self._jminv, self._chol, d.qfrc_bias
        iterate = self._iterate  # per run: it goes on from block to block
        commands = self.plant.commands
        torque_only = not commands.any_voltage
        tau = run.command if torque_only else self._tau  # torque drives: τ is the command
        out, tmp_n = run.command, self._tmp_n
        eps2 = 2.0 * self._eps
        jac_site, jac_dot, solve_m = mujoco.mj_jacSite, mujoco.mj_jacDot, mujoco.mj_solveM
        chol_factor, chol_solve, normalize = mujoco.mju_cholFactor, mujoco.mju_cholSolve, mujoco.mju_normalize
        sub_quat, subtract = mujoco.mju_subQuat, np.subtract
        # bound once: ndarray.dot skips np.dot's dispatch
        dq_dot, jminv_dot, big_dot = big[:, : o_bias + n].T.dot, jminv.dot, big.dot
        null_dot = null.dot if redundant else None

        def tick(i: int) -> None:
            k, j = divmod(i, block)
            if k != acc_rows.block:
                acc_rows.fill(k)
            jac_site(m, d, jacp, jacr, site)
            jac_dot(m, d, jdp, jdr, xpos, body)
            dq_dot(dq, u_dq)  # [J q̇; J̇ q̇; q̇]
            subtract(x_rows[j], xpos, e_pos)
            if orientation:  # r(q_d⁻¹ ⊗ q); the tick's matrix turns it into K_p r(q_d ⊗ q⁻¹)
                sub_quat(e_rot, xquat, quat_rows[j])
            # J D⁻¹ and the Cholesky factor of Λ⁻¹ = J D⁻¹ Jᵀ; σ_min by one inverse iteration
            solve_m(m, d, jminv, jac)
            jminv_dot(jac_t, chol)
            self._damped = None
            self.ticks += 1
            near = chol_factor(chol, _MIN_PIVOT) < rows
            if not near:
                v, w = iterate
                chol_solve(w, chol, v)
                sigma = 1.0 / normalize(w)
                iterate[0], iterate[1] = w, v
                self.sigma_min_estimate = sigma
                if sigma < self.min_sigma:
                    self.min_sigma = sigma
                near = sigma < eps2
            if near:  # rare: the exact eigen-decomposition, damping if needed
                jminv_dot(jac_t, self.lambda_inv)
                self._v[:] = iterate[0]
                self._eigen()
                iterate[0][:] = self._v
                if self._damped is not None:
                    self.singular_ticks += 1
            if null_dot is not None:  # τ_N and J D⁻¹ τ_N into u
                q_part[:] = q
                null_dot(u_null, tn)
                jminv_dot(tn, ns_part)
            acc_dots[j](tail, acc)  # Ẍ* − J̇ q̇ (− J D⁻¹ τ_N)
            if self._damped is None:  # F = Λ (…)
                chol_solve(force, chol, acc)
            else:
                self.apply_lambda(acc, force)
            bias_part[:] = bias
            big_dot(u, tau)  # Jᵀ F + h + G + F_v (+ τ_N)
            if not torque_only:
                commands.command(tau, dq, out, tmp_n)

        return tick

    def describe(self) -> dict[str, Any]:
        p = self.params
        return {
            "kp": self.kp.tolist(),
            "kv": self.kv.tolist(),
            "orientation": p.orientation,
            "singular_threshold": p.singular_threshold,
            "null_stiffness": p.null_stiffness,
            "null_damping": p.null_damping,
            "posture": self.posture.tolist(),
            "friction": p.friction,
        }

    def metric_units(self) -> dict[str, str]:
        return {"singular_fraction": "", "singular_ticks": "", "min_task_eigenvalue": "1/kg"}

    def metrics(self) -> dict[str, Any]:
        """``singular_fraction``: share of control ticks with the damped inverse engaged;
        ``min_task_eigenvalue``: smallest (tracked) eigenvalue of J D⁻¹ Jᵀ over the run."""
        return {
            "singular_fraction": self.singular_ticks / self.ticks if self.ticks else 0.0,
            "singular_ticks": self.singular_ticks,
            "min_task_eigenvalue": self.min_sigma,
        }
