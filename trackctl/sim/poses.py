"""Site poses over many rows: from logged body poses, or by forward kinematics of many configurations.

:func:`site_pose` composes a site's world pose from its body's poses (MuJoCo's own composition,
vectorised); :func:`site_path` gives X = kin(q) of the ``ee`` site for a whole joint path (the desired
end-effector path of a joint trajectory, 9.6): one ``mj_kinematics`` per row on a private MjData, the
body pose copied out, the site composed afterwards for all rows at once.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

__all__ = ["site_path", "site_pose"]


def site_pose(
    model: mujoco.MjModel, site: int, body_xpos: np.ndarray, body_xquat: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """World position (rows, 3) [m] and orientation (rows, 4) [w, x, y, z] of ``site`` from the poses
    of its body, ``body_xpos`` (rows, 3) and ``body_xquat`` (rows, 4).

    MuJoCo's own composition (``site_xpos = xpos + R(xquat)·site_pos``, ``xquat ⊗ site_quat``),
    vectorised over the rows: R(q) p = p + w t + v × t with t = 2 v × p for q = (w, v).
    """
    pos, quat = body_xpos, body_xquat
    px, py, pz = (float(c) for c in model.site_pos[site])
    w, vx, vy, vz = quat[:, 0], quat[:, 1], quat[:, 2], quat[:, 3]
    tx, ty, tz = 2.0 * (vy * pz - vz * py), 2.0 * (vz * px - vx * pz), 2.0 * (vx * py - vy * px)
    world = np.empty((quat.shape[0], 3))
    world[:, 0] = pos[:, 0] + px + w * tx + (vy * tz - vz * ty)
    world[:, 1] = pos[:, 1] + py + w * ty + (vz * tx - vx * tz)
    world[:, 2] = pos[:, 2] + pz + w * tz + (vx * ty - vy * tx)
    sw, sx, sy, sz = (float(c) for c in model.site_quat[site])
    right = np.array([  # q ⊗ s = R(s) q
        [sw, -sx, -sy, -sz],
        [sx, sw, sz, -sy],
        [sy, -sz, sw, sx],
        [sz, sy, -sx, sw],
    ])  # fmt: skip
    return world, quat @ right.T


def site_path(
    model: mujoco.MjModel, site: int, qpos_adr: Sequence[int], q: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """X = kin(q) of ``site`` for every row of ``q`` (rows, n) [rad, m] over the joints at ``qpos_adr``
    (other joints at ``qpos0``): position (rows, 3) [m] and orientation (rows, 4) [w, x, y, z]. Rows
    equal to the one before are not computed again."""
    q = np.asarray(q, dtype=float).reshape(len(q), len(qpos_adr))  # (0, n) too: a run of no ticks
    # once per distinct configuration: a reference that holds still (a step, the end of a move) repeats it
    new = np.ones(len(q), dtype=bool)
    new[1:] = np.any(q[1:] != q[:-1], axis=1)
    distinct = q[new]
    rows = len(distinct)
    data = mujoco.MjData(model)
    full = np.tile(model.qpos0, (rows, 1))
    full[:, np.asarray(qpos_adr, dtype=int)] = distinct
    body = int(model.site_bodyid[site])
    xpos, xquat = np.empty((rows, 3)), np.empty((rows, 4))
    live, body_pos, body_quat = data.qpos, data.xpos[body], data.xquat[body]
    for i in range(rows):  # positions only: no Jacobian, no velocities
        live[:] = full[i]
        mujoco.mj_kinematics(model, data)
        xpos[i] = body_pos
        xquat[i] = body_quat
    x, quat = site_pose(model, site, xpos, xquat)
    which = np.cumsum(new) - 1  # each row's distinct configuration
    return x[which], quat[which]
