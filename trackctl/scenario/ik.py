"""Trajectory conversion (9.6.1): Cartesian reference -> joint reference, and back.

The chapter's scheme 1 needs q_d = invkin(X_d), q̇_d = J⁻¹ Ẋ_d and
q̈_d = J⁻¹ (Ẍ_d − J̇ q̇_d) (the time derivative of J q̇ = Ẋ). trackctl computes them
numerically on MuJoCo's site Jacobians, sample by sample on the control grid:

* position: Newton iterations q ← q + J⁺ E on the pose error E = [x_d − x; r(R_d Rᵀ)]
  (position error [m] and the rotation vector of the orientation error [rad], world
  frame), warm-started from the previous sample's q + q̇ Δt + ½ q̈ Δt²;
* velocity: q̇_d = J⁺ Ẋ_d + N z, z = k_N (q_0 − q_d);
* acceleration: the exact time derivative of that expression,
  q̈_d = J⁺ (Ẍ_d − J̇ q̇_d) + N J̇ᵀ A⁻¹ Ẋ_d + d/dt (N z)  (A = J Jᵀ + λ² I, J̇ from
  ``mj_jacDot`` at q̇_d), so that q_d, q̇_d, q̈_d are mutually consistent; for a square
  non-singular J and λ → 0 it is the chapter's J⁻¹ (Ẍ_d − J̇ q̇_d).

J⁺ = Jᵀ (J Jᵀ + λ² I)⁻¹ is the damped least-squares inverse (λ = ``damping``; bounded
near singularities, a relative error of about λ²/σ_min² in Ẋ elsewhere), and
N = I − J⁺ J the null-space projector of a redundant arm (n > 6, the Panda), whose
self-motion is pulled toward the initial configuration q_0 with gain k_N
(``null_gain`` [1/s]); for a non-redundant arm N is not used (the min-norm term
N J̇ᵀ A⁻¹ Ẋ_d is then ≈ 0). Joint limits are not enforced. The converse direction
(:func:`forward_task`) gives the task reference of a joint trajectory by forward kinematics.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from trackctl.controller import UNREACHABLE, IKOptions
from trackctl.errors import ConfigError
from trackctl.scenario.rotation import mat_to_quat
from trackctl.sim.robot import Robot


@dataclass(frozen=True)
class TaskArrays:
    """Task-space reference on a time grid (N samples), world frame.

    ``x`` (N, 3) [m], ``quat`` (N, 4) [w, x, y, z], ``dx`` (N, 6) = [v; ω] [m/s, rad/s],
    ``ddx`` (N, 6) = [a; α] [m/s², rad/s²].
    """

    x: np.ndarray
    quat: np.ndarray
    dx: np.ndarray
    ddx: np.ndarray


@dataclass(frozen=True)
class IKReport:
    """How well the conversion went (``metrics.json``)."""

    max_position_residual: float  # [m] max |x_d − kin(q_d)|
    max_orientation_residual: float  # [rad]
    max_iterations: int  # Newton iterations of the hardest sample
    min_singular_value: float  # smallest singular value of J along the path [m] / [-]

    def merged(self, other: IKReport) -> IKReport:
        """The report of two parts of one path (the worst of each)."""
        return IKReport(
            max(self.max_position_residual, other.max_position_residual),
            max(self.max_orientation_residual, other.max_orientation_residual),
            max(self.max_iterations, other.max_iterations),
            min(self.min_singular_value, other.min_singular_value),
        )

    def metrics(self) -> dict[str, float]:
        return {
            "ik_max_position_residual": self.max_position_residual,
            "ik_max_orientation_residual": self.max_orientation_residual,
            "ik_max_iterations": self.max_iterations,
            "ik_min_singular_value": self.min_singular_value,
        }


class SiteKinematics:
    """Forward kinematics, Jacobian and J̇ q̇ of the ``ee`` site on a private MjData.

    Joint vectors are over the robot's driven joints (``qpos_adr``/``dof_adr``); other
    joints stay at ``qpos0``. Rows of the 6×n Jacobian: linear [m/rad], angular [-].
    """

    def __init__(self, robot: Robot) -> None:
        m = robot.model
        self.model = m
        self.data = mujoco.MjData(m)
        self.site = robot.ee_site
        self.body = int(m.site_bodyid[self.site])
        self.qadr = np.asarray(robot.qpos_adr, dtype=int)
        self.dofs = np.asarray(robot.dof_adr, dtype=int)
        self._jac = np.zeros((6, m.nv))
        self._jdot = np.zeros((6, m.nv))

    def update(self, q: np.ndarray) -> None:
        """Positions: kinematics and the COM-frame quantities the Jacobians need."""
        self.data.qpos[self.qadr] = q
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)

    @property
    def position(self) -> np.ndarray:
        """Site position [m] (a view)."""
        return self.data.site_xpos[self.site]

    def quat(self) -> np.ndarray:
        """Site orientation [w, x, y, z]."""
        return mat_to_quat(self.data.site_xmat[self.site])

    def jacobian(self) -> np.ndarray:
        """[J_p; J_r] (6, n) at the last :meth:`update`."""
        mujoco.mj_jacSite(self.model, self.data, self._jac[:3], self._jac[3:], self.site)
        return self._jac[:, self.dofs]

    def jacobian_dot(self, dq: np.ndarray) -> np.ndarray:
        """J̇ (6, n) at the last :meth:`update` and joint velocity ``dq`` (``mj_jacDot``)."""
        self.data.qvel[self.dofs] = dq
        mujoco.mj_comVel(self.model, self.data)
        mujoco.mj_jacDot(
            self.model, self.data, self._jdot[:3], self._jdot[3:], self.data.site_xpos[self.site], self.body
        )
        return self._jdot[:, self.dofs]

    def jdot_dq(self, dq: np.ndarray) -> np.ndarray:
        """J̇ q̇ (6,) [m/s², rad/s²] at the last :meth:`update` and joint velocity ``dq``."""
        return self.jacobian_dot(dq) @ dq


def pose_error(
    x_des: np.ndarray, quat_des: np.ndarray, x: np.ndarray, quat: np.ndarray, out: np.ndarray
) -> None:
    """E = [x_d − x; r(q_d ⊗ q⁻¹)] into ``out`` (6,): position [m] and world-frame rotation vector [rad]."""
    np.subtract(x_des, x, out=out[:3])
    conj = np.empty(4)
    rel = np.empty(4)
    mujoco.mju_negQuat(conj, quat)
    mujoco.mju_mulQuat(rel, quat_des, conj)
    mujoco.mju_quat2Vel(out[3:], rel, 1.0)


class DampedInverse:
    """Applies J⁺ = Jᵀ (J Jᵀ + λ² I)⁻¹ and N = I − J⁺ J with a Cholesky factor of J Jᵀ + λ² I."""

    def __init__(self, rows: int, damping: float) -> None:
        self.lam2 = damping**2
        self.jjt = np.zeros((rows, rows))  # J Jᵀ + λ² I
        self._chol = np.zeros((rows, rows))
        self._y = np.zeros(rows)
        self._jac = np.zeros((rows, 0))

    def factor(self, jac: np.ndarray) -> None:
        """Factorise J Jᵀ + λ² I for the Jacobian ``jac`` (rows × n)."""
        self._jac = jac
        np.matmul(jac, jac.T, out=self.jjt)
        self.jjt.flat[:: self.jjt.shape[0] + 1] += self.lam2
        np.copyto(self._chol, self.jjt)
        mujoco.mju_cholFactor(self._chol, 1e-15)

    def solve(self, vec: np.ndarray) -> np.ndarray:
        """J⁺ ``vec`` (n,)."""
        mujoco.mju_cholSolve(self._y, self._chol, np.ascontiguousarray(vec))
        return self._jac.T @ self._y

    def project(self, z: np.ndarray) -> np.ndarray:
        """N z = z − J⁺ J z (n,)."""
        return z - self.solve(self._jac @ z)

    def solve_rate(self, vec: np.ndarray, vec_rate: np.ndarray, jac_dot: np.ndarray) -> np.ndarray:
        """d/dt (J⁺ v) = J̇ᵀ A⁻¹ v + Jᵀ A⁻¹ (v̇ − (J̇ Jᵀ + J J̇ᵀ) A⁻¹ v), A = J Jᵀ + λ² I (n,)."""
        jac = self._jac
        y = np.zeros_like(self._y)
        mujoco.mju_cholSolve(y, self._chol, np.ascontiguousarray(vec))
        rhs = vec_rate - jac_dot @ (jac.T @ y) - jac @ (jac_dot.T @ y)
        return jac_dot.T @ y + self.solve(rhs)


@dataclass(frozen=True)
class IKResume:
    """Where a conversion goes on: the sample before the first one to convert (its time [s] and
    q_d [rad], q̇_d [rad/s], q̈_d [rad/s²]), from which that one is warm-started."""

    time: float
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray


def joint_reference(
    robot: Robot,
    task: TaskArrays,
    times: np.ndarray,
    q0: np.ndarray,
    options: IKOptions | None = None,
    resume: IKResume | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, IKReport]:
    """q_d, q̇_d, q̈_d (N, n) for the task reference on ``times``, starting from ``q0`` (9.6.1).

    ``q0`` is also the posture a redundant arm's self-motion is pulled to. ``resume``: the samples
    follow an earlier part of the same path, whose last sample it is; the result is then the same, to
    the bit, as converting both parts at once. Raises :class:`ConfigError` (field ``trajectory``) if a
    sample is not reachable.
    """
    opt = options or IKOptions()
    kin = SiteKinematics(robot)
    n = len(kin.dofs)
    rows = 6 if opt.orientation else 3
    posture = n > rows and opt.null_gain > 0  # redundant arm: pull the self-motion toward q0
    dls = DampedInverse(rows, opt.damping)
    count = len(times)
    q_out, dq_out, ddq_out = np.zeros((count, n)), np.zeros((count, n)), np.zeros((count, n))
    jjt = np.zeros((count, rows, rows))
    err = np.zeros(6)
    q = np.asarray(q0, dtype=float).copy()
    q_home = q.copy()
    max_pos = max_rot = 0.0
    max_it = 0
    for i in range(count):
        if i > 0:
            h = float(times[i] - times[i - 1])
            q = q_out[i - 1] + h * dq_out[i - 1] + 0.5 * h * h * ddq_out[i - 1]
        elif resume is not None:
            h = float(times[0] - resume.time)
            q = resume.q + h * resume.dq + 0.5 * h * h * resume.ddq
        it = 0
        while True:  # Newton on the pose error, minimum-norm steps
            kin.update(q)
            pose_error(task.x[i], task.quat[i], kin.position, kin.quat(), err)
            if np.max(np.abs(err[:rows])) <= opt.tolerance or it == opt.iterations:
                break
            dls.factor(kin.jacobian()[:rows])
            q = q + dls.solve(err[:rows])
            it += 1
        residual_pos, residual_rot = float(np.linalg.norm(err[:3])), float(np.linalg.norm(err[3:]))
        if residual_pos > UNREACHABLE or (opt.orientation and residual_rot > UNREACHABLE):
            raise ConfigError(
                "trajectory",
                f"the ee path is not reachable at t = {times[i]:.4f} s: after {it} IK iterations the pose "
                f"error is {residual_pos:.3g} m, {residual_rot:.3g} rad (target {list(task.x[i].round(4))})",
            )
        jac = kin.jacobian()[:rows]
        dls.factor(jac)
        jjt[i] = dls.jjt
        # q̇_d = J⁺ Ẋ_d + N z,  z = k_N (q0 − q)
        dx, ddx = task.dx[i, :rows], task.ddx[i, :rows]
        dq = dls.solve(dx)
        if posture:
            z = opt.null_gain * (q_home - q)
            dq += dls.project(z)
        # q̈_d = d/dt q̇_d = J⁺ (Ẍ_d − J̇ q̇_d) + (the null-space part of d/dt J⁺) Ẋ_d + d/dt (N z)
        jdot = kin.jacobian_dot(dq)[:rows]
        ddq = dls.solve_rate(dx, ddx, jdot)
        if posture:
            zdot = -opt.null_gain * dq
            ddq += zdot - dls.solve_rate(jac @ z, jdot @ z + jac @ zdot, jdot)
        q_out[i], dq_out[i], ddq_out[i] = q, dq, ddq
        max_pos, max_rot, max_it = max(max_pos, residual_pos), max(max_rot, residual_rot), max(max_it, it)
    # smallest singular value of J along the path: σ_min² = λ_min(J Jᵀ + λ² I) − λ²
    sigma2 = float(np.min(np.linalg.eigvalsh(jjt)[:, 0])) - dls.lam2 if count else np.inf
    report = IKReport(max_pos, max_rot if opt.orientation else 0.0, max_it, float(np.sqrt(max(sigma2, 0.0))))
    return q_out, dq_out, ddq_out, report


def forward_task(robot: Robot, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> TaskArrays:
    """Task reference of a joint reference: X = kin(q), Ẋ = J q̇, Ẍ = J q̈ + J̇ q̇ (per row)."""
    kin = SiteKinematics(robot)
    count = len(q)
    x, quat = np.zeros((count, 3)), np.zeros((count, 4))
    dx, ddx = np.zeros((count, 6)), np.zeros((count, 6))
    for i in range(count):
        kin.update(q[i])
        x[i] = kin.position
        quat[i] = kin.quat()
        jac = kin.jacobian()
        dx[i] = jac @ dq[i]
        ddx[i] = jac @ ddq[i] + kin.jdot_dq(dq[i])
    return TaskArrays(x, quat, dx, ddx)
