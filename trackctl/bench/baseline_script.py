"""The default scenario written by hand: the yardstick of ``trackctl bench --end-to-end``.

What a user would write instead of ``trackctl run scenarios/ur5_quintic_pd.yaml``, with mujoco, numpy,
pyarrow, yaml and rerun only (never trackctl: it is run as a script, in a fresh interpreter). It does
the same work and writes the same outputs:

* the plant: the compiled UR5 with its ``<dcmotor>`` drives, exported once beforehand
  (``trackctl model scenarios/ur5_quintic_pd.yaml --export DIR/ur5_quintic_pd.xml``, meshes in
  ``DIR/assets/``);
* the scenario as trackctl resolved it (``scenario.resolved.yaml`` of a run made beforehand): the
  control period, the duration, the quintic's waypoints and times, and the voltage PD's gains k_p, k_v
  as trackctl computed them from ω_n and ζ (9.1.3), so that the law is the same;
* the loop: ``mj_step1`` → U_a = (k_p (q_d − q) − k_v q̇)/n into ``ctrl`` → ``mj_step2``, the command
  held for the control period's other physics steps; per tick q, q̇, the command, the drives' force
  and the end effector's pose are copied out (and, with the recording, every body's pose);
* ``timeseries.parquet``: the same 60 columns (q, q_d, q̇, q̇_d, e, τ, U_a, i_a per joint; ee and
  ee_des, X_d = kin(q_d) by ``mj_kinematics`` per row; the ee position error and orientation error);
* ``metrics.json``: the same metrics (the loop's wall time under ``timing``);
* ``recording.rrd`` (unless ``--no-rerun``): the same entities with rerun's columnar API
  (``send_columns``): every column as Scalars with its style, the end effector's error in mm and mrad,
  the arm's meshes and the bodies' poses over ``sim_time``, the end-effector points and paths, and a
  blueprint with the same views.

Run it from a directory holding ``ur5_quintic_pd.xml`` (and its ``assets/``) and
``scenario.resolved.yaml``, or name them::

    python baseline_script.py --out DIR [--no-rerun] [--model FILE.xml] [--resolved FILE.yaml]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import yaml

SIGNALS = ("q", "q_des", "dq", "dq_des", "err", "torque", "voltage", "current")
PALETTE = ((31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189), (140, 86, 75))
AXES = ((23, 190, 207), (44, 160, 44), (148, 103, 189))
RED, WHITE, YELLOW, CYAN = (214, 39, 40), (220, 220, 220), (255, 200, 40), (90, 200, 255)


def quintic(waypoints: np.ndarray, times: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """q_d, q̇_d at ``t``: quintic segments through the waypoints, at rest at the ends; at an interior
    waypoint the mean of the neighbouring slopes when they agree in sign (else 0), zero acceleration."""
    slopes = np.diff(waypoints, axis=0) / np.diff(times)[:, None]
    v = np.zeros_like(waypoints)
    v[1:-1] = np.where(np.sign(slopes[:-1]) == np.sign(slopes[1:]), 0.5 * (slopes[:-1] + slopes[1:]), 0.0)
    q = np.tile(waypoints[0], (len(t), 1))
    q[t >= times[-1]] = waypoints[-1]
    dq = np.zeros_like(q)
    for k in range(len(times) - 1):
        inside = (t >= times[k]) & (t < times[k + 1])
        T, h = times[k + 1] - times[k], waypoints[k + 1] - waypoints[k]
        v0, v1 = v[k], v[k + 1]
        c3 = (20 * h - (8 * v1 + 12 * v0) * T) / (2 * T**3)
        c4 = (-30 * h + (14 * v1 + 16 * v0) * T) / (2 * T**4)
        c5 = (12 * h - 6 * (v1 + v0) * T) / (2 * T**5)
        s = (t[inside] - times[k])[:, None]
        q[inside] = waypoints[k] + v0 * s + c3 * s**3 + c4 * s**4 + c5 * s**5
        dq[inside] = v0 + 3 * c3 * s**2 + 4 * c4 * s**3 + 5 * c5 * s**4
    return q, dq


def rotation_angle(r_des: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Angle [rad] of R_dᵀ R per row (rows of 9 row-major entries), from its sine and cosine."""
    rel = np.einsum("nji,njk->nik", r_des.reshape(-1, 3, 3), r.reshape(-1, 3, 3))
    axis = np.stack(
        [rel[:, 2, 1] - rel[:, 1, 2], rel[:, 0, 2] - rel[:, 2, 0], rel[:, 1, 0] - rel[:, 0, 1]], 1
    )
    return np.arctan2(0.5 * np.linalg.norm(axis, axis=1), 0.5 * (np.trace(rel, axis1=1, axis2=2) - 1.0))


def rms(a: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(a))))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="the default scenario, written by hand")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--no-rerun", action="store_true")
    parser.add_argument("--model", type=Path, default=Path("ur5_quintic_pd.xml"))
    parser.add_argument("--resolved", type=Path, default=Path("scenario.resolved.yaml"))
    args = parser.parse_args(argv)
    cfg = yaml.safe_load(args.resolved.read_text(encoding="utf-8"))
    m = mujoco.MjModel.from_xml_path(str(args.model))
    d = mujoco.MjData(m)
    joints = [m.joint(m.actuator_trnid[a, 0]).name for a in range(m.nu)]

    # --- the reference on the control grid and the law's gains
    substeps = round(cfg["sim"]["control_period"] / m.opt.timestep)
    period = substeps * m.opt.timestep
    ticks = round(cfg["sim"]["duration"] / period)
    t = np.arange(ticks) * period
    traj = cfg["trajectory"]
    q_d, dq_d = quintic(np.array(traj["waypoints"], dtype=float), np.array(traj["times"], dtype=float), t)
    gear = m.actuator_gear[:, 0].copy()
    kp_n = gear * np.array(cfg["controller"]["kp"])  # U_a = (k_p e − k_v q̇)/n, 1/n = gear
    kv_n = gear * np.array(cfg["controller"]["kv"])

    # --- the loop
    ee = m.site("ee").id
    record = not args.no_rerun
    log_q, log_dq = np.empty((ticks, m.nq)), np.empty((ticks, m.nv))
    log_u, log_f = np.empty((ticks, m.nu)), np.empty((ticks, m.nu))
    log_ee, log_ee_mat = np.empty((ticks, 3)), np.empty((ticks, 9))
    log_xpos = np.empty((ticks, m.nbody, 3) if record else (0, m.nbody, 3))
    log_xquat = np.empty((ticks, m.nbody, 4) if record else (0, m.nbody, 4))
    d.qpos[:] = q_d[0]
    mujoco.mj_forward(m, d)
    qpos, qvel, ctrl, force = d.qpos, d.qvel, d.ctrl, d.actuator_force
    site_xpos, site_xmat, xpos, xquat = d.site_xpos[ee], d.site_xmat[ee], d.xpos, d.xquat
    start = time.perf_counter()
    for i in range(ticks):
        mujoco.mj_step1(m, d)
        ctrl[:] = kp_n * (q_d[i] - qpos) - kv_n * qvel
        log_q[i], log_dq[i], log_u[i] = qpos, qvel, ctrl
        log_ee[i], log_ee_mat[i] = site_xpos, site_xmat
        if record:
            log_xpos[i], log_xquat[i] = xpos, xquat
        mujoco.mj_step2(m, d)
        log_f[i] = force  # the drives' motor torque K·i over the tick's first step
        for _ in range(substeps - 1):  # zero-order hold
            mujoco.mj_step(m, d)
    wall = time.perf_counter() - start
    warned = (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQVEL,
              mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADCTRL)  # fmt: skip
    unstable = any(d.warning[int(w)].number for w in warned)
    status = "diverged" if unstable or not np.all(np.isfinite(log_q)) else "ok"

    # --- the drives' signals, the end effector, the errors
    lo, hi = m.actuator_ctrlrange[:, 0], m.actuator_ctrlrange[:, 1]
    voltage = np.where(m.actuator_ctrllimited == 1, np.clip(log_u, lo, hi), log_u)
    current = log_f / m.actuator_gainprm[:, 1]  # K = k_a = k_b
    torque = log_f * gear
    err = q_d - log_q
    fk = mujoco.MjData(m)
    ee_des, ee_des_mat = np.empty((ticks, 3)), np.empty((ticks, 9))
    for i in range(ticks):  # X_d = kin(q_d)
        fk.qpos[:] = q_d[i]
        mujoco.mj_kinematics(m, fk)
        ee_des[i], ee_des_mat[i] = fk.site_xpos[ee], fk.site_xmat[ee]
    ee_err = ee_des - log_ee
    ee_norm = np.linalg.norm(ee_err, axis=1)
    ee_angle = rotation_angle(ee_des_mat, log_ee_mat)

    columns: dict[str, np.ndarray] = {"time": t}
    signals = {"q": log_q, "q_des": q_d, "dq": log_dq, "dq_des": dq_d, "err": err, "torque": torque,
               "voltage": voltage, "current": current}  # fmt: skip
    for j, name in enumerate(joints):
        columns.update({f"{s}/{name}": signals[s][:, j] for s in SIGNALS})
    columns.update({f"ee/{a}": log_ee[:, k] for k, a in enumerate("xyz")})
    columns.update({f"ee_des/{a}": ee_des[:, k] for k, a in enumerate("xyz")})
    columns["ee_error/position"], columns["ee_error/orientation"] = ee_norm, ee_angle
    columns.update({f"ee_error/{a}": ee_err[:, k] for k, a in enumerate("xyz")})

    args.out.mkdir(parents=True, exist_ok=True)
    table = pa.table(columns).replace_schema_metadata({"trackctl.space": "joint"})
    pq.write_table(table, args.out / "timeseries.parquet")
    if record:
        write_recording(args.out / "recording.rrd", cfg["name"], m, joints, columns, log_xpos, log_xquat)

    # --- the metrics
    drives = cfg["drives"]
    v_max = np.array([drives[j]["voltage_limit"] for j in joints])
    i_max = np.array([drives[j]["current_limit"] for j in joints])
    saturated = (np.abs(voltage) >= v_max * (1 - 1e-9)) | (np.abs(current) >= i_max * (1 - 1e-9))
    final = err[-1]
    metrics: dict[str, Any] = {
        "scenario": cfg["name"], "robot": cfg["robot"]["model"], "controller": cfg["controller"]["type"],
        "space": "joint", "status": status,
        "rms_error": rms(err), "rms_error_per_joint": {n: rms(err[:, j]) for j, n in enumerate(joints)},
        "max_abs_error": float(np.max(np.abs(err))),
        "max_abs_error_per_joint": {n: float(np.max(np.abs(err[:, j]))) for j, n in enumerate(joints)},
        "final_error": float(np.max(np.abs(final))),
        "final_error_per_joint": {n: float(final[j]) for j, n in enumerate(joints)},
        "peak_voltage": float(np.max(np.abs(voltage))), "peak_current": float(np.max(np.abs(current))),
        "peak_torque": float(np.max(np.abs(torque))), "saturated_fraction": float(np.mean(saturated)),
        "ee_rms_error": rms(ee_norm), "ee_max_error": float(np.max(ee_norm)),
        "ee_rms_orientation_error": rms(ee_angle),
        "sim_steps": ticks * substeps, "sim_time_s": ticks * substeps * m.opt.timestep,
    }  # fmt: skip
    units = {"rms_error": "rad", "max_abs_error": "rad", "final_error": "rad", "peak_voltage": "V",
             "peak_current": "A", "peak_torque": "N·m", "saturated_fraction": "", "ee_rms_error": "m",
             "ee_max_error": "m", "ee_rms_orientation_error": "rad", "sim_steps": "",
             "sim_time_s": "s"}  # fmt: skip
    metrics["units"] = {
        k: units[k.removesuffix("_per_joint")] for k in metrics if k.removesuffix("_per_joint") in units
    }
    metrics["timing"] = {"wall_time_s": wall, "real_time_factor": metrics["sim_time_s"] / wall}
    text = json.dumps(metrics, indent=2, ensure_ascii=False)
    (args.out / "metrics.json").write_text(text + "\n", encoding="utf-8")
    print(f"{status}: rms_error {metrics['rms_error']:.4g} rad, loop {wall:.3f} s; wrote {args.out}")
    return 0 if status == "ok" else 3


def write_recording(
    path: Path,
    name: str,
    m: mujoco.MjModel,
    joints: list[str],
    columns: dict[str, np.ndarray],
    xpos: np.ndarray,
    xquat: np.ndarray,
) -> None:
    """The run as a rerun recording: series, the arm in 3D, the end effector, and a blueprint."""
    import rerun as rr
    import rerun.blueprint as rrb

    rec = rr.RecordingStream(f"trackctl-{name}")
    rec.save(path)
    rec.send_recording_name(f"trackctl/{name}")
    index = [rr.TimeColumn("sim_time", duration=columns["time"])]

    def series(
        entity: str, values: np.ndarray, label: str, color: tuple[int, int, int] | None, width: float
    ) -> None:
        rec.send_columns(entity, indexes=index, columns=rr.Scalars.columns(scalars=values))
        rec.log(entity, rr.SeriesLines(names=label, colors=color, widths=width), static=True)

    width = len(str(len(joints)))
    for j, joint in enumerate(joints):
        for signal in SIGNALS:
            desired = signal.endswith("_des")
            label, color = (
                (joint, PALETTE[j]) if signal == "err" else (signal, WHITE if desired else PALETTE[j])
            )
            entity = f"/joints/{j + 1:0{width}d}_{joint}/{signal}"
            series(
                entity,
                columns[f"{signal}/{joint}"],
                label,
                color,
                1.0 if desired else 1.5 if signal == "err" else 2.0,
            )
    for k, a in enumerate("xyz"):
        series(f"/signals/ee/{a}", columns[f"ee/{a}"], f"ee/{a}", AXES[k], 2.0)
        series(f"/signals/ee_des/{a}", columns[f"ee_des/{a}"], f"ee_des/{a}", WHITE, 1.0)
    for k, (a, label) in enumerate((("x", "e_x"), ("y", "e_y"), ("z", "e_z"), ("norm", "|X_d − x|"))):
        values = columns["ee_error/position" if a == "norm" else f"ee_error/{a}"] * 1e3  # mm
        series(f"/task/position_error/{a}", values, label, (*AXES, RED)[k], 2.2 if a == "norm" else 1.3)
    series("/task/orientation_error/angle", columns["ee_error/orientation"] * 1e3, "angle", RED, 2.2)  # mrad

    # the arm: every visible geom under its body (static), the bodies' poses over sim_time
    rec.log("/world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    bodies = [m.body(b).name for b in range(m.nbody)]
    drawn = set()
    for g in range(m.ngeom):
        if m.geom_group[g] >= 3 or m.geom_rgba[g, 3] == 0:
            continue
        rgba = np.round(m.geom_rgba[g] * 255).astype(np.uint8)
        if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH:
            k = m.geom_dataid[g]
            v0, f0, nf = m.mesh_vertadr[k], m.mesh_faceadr[k], m.mesh_facenum[k]
            faces = m.mesh_face[f0 : f0 + nf]
            corners = m.mesh_normal[m.mesh_normaladr[k] + m.mesh_facenormal[f0 : f0 + nf]]
            shape: Any = rr.Mesh3D(
                vertex_positions=m.mesh_vert[v0 + faces].reshape(-1, 3),
                vertex_normals=corners.reshape(-1, 3),
                triangle_indices=np.arange(3 * nf, dtype=np.uint32).reshape(-1, 3),
                albedo_factor=rgba,
            )
        elif m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX:
            shape = rr.Boxes3D(
                half_sizes=[m.geom_size[g]], colors=[rgba], fill_mode=rr.components.FillMode.Solid
            )
        else:
            continue
        w, x, y, z = m.geom_quat[g]
        pose = rr.Transform3D(translation=m.geom_pos[g], quaternion=rr.Quaternion(xyzw=[x, y, z, w]))
        rec.log(f"/world/bodies/{bodies[m.geom_bodyid[g]]}/geom_{g}", pose, shape, static=True)
        drawn.add(int(m.geom_bodyid[g]))
    for b in sorted(drawn - {0}):
        poses = rr.Transform3D.columns(translation=xpos[:, b], quaternion=xquat[:, b][:, [1, 2, 3, 0]])
        rec.send_columns(f"/world/bodies/{bodies[b]}", indexes=index, columns=poses)
    paths = []
    for entity, color in (("ee", YELLOW), ("ee_des", CYAN)):
        points = np.stack([columns[f"{entity}/{a}"] for a in "xyz"], axis=1)
        rec.log(
            f"/world/{entity}",
            rr.Points3D.from_fields(radii=rr.Radius.ui_points(6.0), colors=color),
            static=True,
        )
        rec.send_columns(f"/world/{entity}", indexes=index, columns=rr.Points3D.columns(positions=points))
        paths.append(points)
    strips = rr.LineStrips3D(paths, colors=[YELLOW, CYAN], radii=rr.Radius.ui_points(1.5))
    rec.log("/world/ee_path", strips, static=True)

    # the layout: the arm on the left, tabs of per-joint plots on the right
    def grid(title: str, signals: tuple[str, ...]) -> rrb.Grid:
        views = [
            rrb.TimeSeriesView(
                name=joint,
                contents=[f"/joints/{j + 1:0{width}d}_{joint}/{s}" for s in signals],
                plot_legend=rrb.PlotLegend(visible=False),
            )
            for j, joint in enumerate(joints)
        ]
        return rrb.Grid(*views, grid_columns=3, name=title)

    ee_axes = rrb.Grid(
        *[
            rrb.TimeSeriesView(name=f"ee {a} [m]", contents=[f"/signals/ee/{a}", f"/signals/ee_des/{a}"])
            for a in "xyz"
        ],
        grid_columns=3,
        name="End-effector position",
    )
    errors = rrb.TimeSeriesView(
        name="Tracking error [rad]",
        contents=[f"/joints/{j + 1:0{width}d}_{n}/err" for j, n in enumerate(joints)],
    )
    tracking = rrb.Tabs(
        grid("Position: q vs q_des", ("q", "q_des")), grid("Velocity", ("dq", "dq_des")), name="Tracking"
    )
    drive = rrb.Tabs(
        errors, grid("Voltage", ("voltage",)), grid("Current", ("current",)), grid("Torque", ("torque",)),
        ee_axes, name="Error and drive",
    )  # fmt: skip
    eye = rrb.EyeControls3D(position=[1.6, -1.9, 1.4], look_target=[0.0, 0.0, 0.4], eye_up=[0.0, 0.0, 1.0])
    world = rrb.Spatial3DView(name="Arm (3D)", origin="/world", eye_controls=eye)
    layout = rrb.Horizontal(world, rrb.Vertical(tracking, drive, row_shares=[3, 2]), column_shares=[2, 3])
    panels = (rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed"))
    rec.send_blueprint(rrb.Blueprint(layout, *panels, rrb.TimePanel(timeline="sim_time", state="collapsed")))
    rec.flush()
    rec.disconnect()


if __name__ == "__main__":
    raise SystemExit(main())
