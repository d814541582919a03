"""Per-tick task-space quantities of the plant's ``ee`` site, for the Cartesian controllers (9.6).

:class:`TaskSpace` reads the plant's data at the measured state (``Run.data``) (valid after
``mj_step1``: kinematics, Jacobian inputs, ``cdof_dot``) and fills preallocated arrays:

* J = [J_p; J_r] (rows × n, rows = 6, or 3 without orientation) from ``mj_jacSite``,
* the Cartesian error E = [x_d − x; r(q_d ⊗ q⁻¹)] — position [m] and the world-frame
  rotation vector of the orientation error [rad] (9.6 scheme 2: x = kin(q)),
* its rate Ė = Ẋ_d − J q̇ [m/s, rad/s] (for the orientation part the usual
  small-error approximation ṙ ≈ ω_d − ω),
* J̇ q̇ [m/s², rad/s²] from ``mj_jacDot``.

Nothing here allocates per call; the data is only read.
"""

from __future__ import annotations

import mujoco
import numpy as np

from trackctl.config import AXES
from trackctl.errors import ConfigError


def axes(values: tuple[float, ...], rows: int, path: str) -> np.ndarray:
    """Per-axis values (one for all, or one per axis) as ``rows`` (3 or 6) task axes, else ConfigError."""
    if len(values) == 1:
        return np.full(rows, values[0])
    if len(values) != rows:
        raise ConfigError(path, f"expected a scalar or a list of {rows} values ({', '.join(AXES[:rows])}), "
                                f"got {len(values)}")  # fmt: skip
    return np.asarray(values, dtype=float)


def quat_to_mat(quat: np.ndarray) -> np.ndarray:
    """Rotation matrices (rows, 3, 3) of the unit quaternions ``quat`` (rows, 4) [w, x, y, z]: the
    formula of MuJoCo's ``mju_quat2Mat``, vectorised over the rows."""
    w, x, y, z = quat[:, 0], quat[:, 1], quat[:, 2], quat[:, 3]
    q00, q01, q02, q03 = w * w, w * x, w * y, w * z
    q11, q12, q13, q22, q23, q33 = x * x, x * y, x * z, y * y, y * z, z * z
    out = np.empty((quat.shape[0], 3, 3))
    out[:, 0, 0] = q00 + q11 - q22 - q33
    out[:, 1, 1] = q00 - q11 + q22 - q33
    out[:, 2, 2] = q00 - q11 - q22 + q33
    out[:, 0, 1] = 2 * (q12 - q03)
    out[:, 0, 2] = 2 * (q13 + q02)
    out[:, 1, 0] = 2 * (q12 + q03)
    out[:, 1, 2] = 2 * (q23 - q01)
    out[:, 2, 0] = 2 * (q13 - q02)
    out[:, 2, 1] = 2 * (q23 + q01)
    return out


def require_task_space(ee_site: int, model: mujoco.MjModel, dofs: np.ndarray, name: str) -> None:
    """ConfigError unless the robot has an ``ee`` site and every dof is a driven joint."""
    if ee_site < 0:
        raise ConfigError("controller.type", f"{name} controls the 'ee' site; this robot has none")
    nv = model.nv
    if not np.array_equal(np.asarray(dofs), np.arange(nv)):
        raise ConfigError(
            "controller.type",
            f"{name} needs every degree of freedom driven (model nv = {nv}, driven dofs {list(dofs)})",
        )


class TaskSpace:
    """J, E, Ė and J̇ q̇ of the plant's ``ee`` site into preallocated arrays."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, site: int, orientation: bool) -> None:
        self.model = model
        self.data = data
        self.site = site
        self.body = int(self.model.site_bodyid[self.site])
        nv = self.model.nv
        self.rows = 6 if orientation else 3
        self.orientation = orientation
        self._jac = np.zeros((6, nv))
        self._jdot = np.zeros((6, nv))
        self.jac = self._jac[: self.rows]  # J (rows, n), a view into the buffer MuJoCo writes
        self.jac_t = self.jac.T  # Jᵀ view
        self.jdot = self._jdot[: self.rows]
        self.jdot_dq = np.zeros(self.rows)  # J̇ q̇
        self.error = np.zeros(self.rows)  # E
        self.error_rate = np.zeros(self.rows)  # Ė
        self.xdot = np.zeros(self.rows)  # J q̇
        self._xpos = self.data.site_xpos[self.site]  # views into the live data
        self._xmat = self.data.site_xmat[self.site]
        self._quat = np.zeros(4)
        self._conj = np.zeros(4)
        self._rel = np.zeros(4)
        self._jacp = self._jac[:3]
        self._jacr = self._jac[3:] if orientation else None
        self._jdotp = self._jdot[:3]
        self._jdotr = self._jdot[3:] if orientation else None

    def update(self, x: np.ndarray, quat: np.ndarray, dx: np.ndarray, dq: np.ndarray) -> None:
        """J, E and Ė at the data's state (q̇ = ``dq`` [rad/s]) against the desired pose ``x`` [m],
        ``quat`` [w, x, y, z] and twist ``dx`` = [v; ω] [m/s, rad/s]."""
        mujoco.mj_jacSite(self.model, self.data, self._jacp, self._jacr, self.site)
        e = self.error
        np.subtract(x, self._xpos, out=e[:3])
        if self.orientation:
            mujoco.mju_mat2Quat(self._quat, self._xmat)
            mujoco.mju_negQuat(self._conj, self._quat)
            mujoco.mju_mulQuat(self._rel, quat, self._conj)
            mujoco.mju_quat2Vel(e[3:], self._rel, 1.0)
            np.matmul(self.jac, dq, out=self.xdot)
            np.subtract(dx, self.xdot, out=self.error_rate)
        else:
            np.matmul(self.jac, dq, out=self.xdot)
            np.subtract(dx[:3], self.xdot, out=self.error_rate)

    def update_jdot(self, dq: np.ndarray) -> None:
        """J̇ q̇ at the measured state (the plant's ``cdof_dot`` from ``mj_step1``)."""
        mujoco.mj_jacDot(self.model, self.data, self._jdotp, self._jdotr, self._xpos, self.body)
        np.matmul(self.jdot, dq, out=self.jdot_dq)
