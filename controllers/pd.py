"""Independent-joint PD (9.1.2).

    voltage drives:  U_a = (k_p e + k_v ė) / n        [V]   (k_p [V/rad], k_v [V·s/rad])
    torque drives:   τ   =  k_p e + k_v ė             [N·m] (k_p [N·m/rad], k_v [N·m·s/rad])

e = q_d − q. ``derivative: measurement`` uses ė = −q̇ (no derivative kick; closed loop
k_a k_p / (s² R_a J_eff + s (R_a f_eff + k_a k_b + k_a k_v) + k_a k_p)); ``derivative: error`` uses
ė = q̇_d − q̇ (numerator s k_a k_v + k_a k_p).

Gains are given as ``kp``/``kv`` or as ``wn`` [rad/s] and ``zeta`` [-], converted by 9.1.3
(voltage: k_p = ω_n² J_eff R_a/k_a, k_v = (2ζ√(k_a k_p J_eff R_a) − R_a f_eff − k_a k_b)/k_a;
torque: k_p = m ω_n², k_v = 2ζω_n m − b) with J_eff = n² M_ii(q0), the motor-side inertia from
MuJoCo's mass matrix at the initial configuration.

Per tick the law is u_i = F[i] − W z: W holds gear·k_p (voltage) or k_p at q's entries of the state
vector and the same for k_v at q̇'s; F = W-weighted q_d (+ q̇_d with ``derivative: error``).

``engine: true`` runs the same law inside MuJoCo: the dcmotor's on-board controller
(``input="pos vel"``, :func:`trackctl.sim.drive.use_onboard_pd`, set in the spec before compiling)
with gains mapped so that the terminal voltage is the one this controller would command
(:func:`trackctl.sim.drive.onboard_pd_gains`), fed the setpoints θ* = gear·q_d, θ̇* = c·gear·q̇_d
for the run. The engine updates the law every physics step (identical to the Python path when the
control period is one step); it sees the true state, so sensor, delay and monitor hooks are refused,
and elastic joints (whose motor angle is not the link's) too.
"""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import mujoco
import numpy as np

from trackctl.chapter import design
from trackctl.config import PerJoint, join, natural_gains, param
from trackctl.controller import Controller, EngineTable, GainUnits, JointServo, Law, LinearModel, Plant, Run
from trackctl.controllers.affine import affine_law
from trackctl.errors import ConfigError, TrackctlWarning
from trackctl.sim.drive import add_pose_sensors, onboard_integral_gain, onboard_pd_gains, use_onboard_pd
from trackctl.sim.plant import joint_inertia_diagonal, joint_terms, joint_viscous_friction

Derivative = Literal["measurement", "error"]
NegativeKv = Literal["clamp", "error", "allow"]


@dataclass(frozen=True)
class PDParams:
    """``controller:`` of ``pd`` (and the PD part of ``pd_gravity``, ``pid``)."""

    kp: PerJoint | None = param(None, unit="V/rad | N·m/rad", doc="k_p (or give wn, zeta)")
    kv: PerJoint | None = param(None, unit="V·s/rad | N·m·s/rad", doc="k_v (default 0)")
    wn: PerJoint | None = param(None, unit="rad/s", doc="ω_n instead of kp/kv: gains by 9.1.3")
    zeta: PerJoint | None = param(None, unit="–", doc="ζ with wn (default 1)")
    derivative: Derivative = param("measurement", doc="ė = −q̇ (measurement) or q̇_d − q̇ (error)")
    engine: bool = param(False, doc="run the law in the dcmotors' on-board controllers")
    negative_kv: NegativeKv = param(
        "clamp",
        doc="a k_v < 0 from wn/zeta: clamp (to 0, warned: the drive's own ζ), error, or allow (keep it)",
    )


def pd_gains(params: PDParams, plant: Plant, path: str = "controller") -> tuple[np.ndarray, np.ndarray]:
    """k_p, k_v per joint in each drive's units: as given, or from ω_n, ζ by 9.1.3 (module docstring)."""
    natural = natural_gains(params.kp, params.kv, params.wn, params.zeta, path)
    n = plant.n_joints
    if natural is None:
        if params.kp is None:
            raise ConfigError(join(path, "kp"), "required key is missing (or give wn and zeta)")
        return np.array(params.kp), np.array(params.kv if params.kv is not None else (0.0,) * n)
    wn, zeta = natural
    inertia = joint_inertia_diagonal(plant.model, plant.q0, plant.joint_dofs)
    friction = joint_viscous_friction(plant.model, plant.joint_dofs)
    kp, kv = np.zeros(n), np.zeros(n)
    negative: list[tuple[str, float, str, float, float]] = []
    for i, drive in enumerate(plant.drives):
        if drive.mode == "voltage":
            j_eff, f_eff = drive.n**2 * inertia[i], drive.n**2 * friction[i]
            gains = design.pd_voltage_gains(wn[i], zeta[i], j_eff, f_eff, drive.resistance, drive.k, drive.k)
            bare = design.pd_voltage_wn_zeta(gains[0], 0.0, j_eff, f_eff, drive.resistance, drive.k, drive.k)
            unit = "V·s/rad"
        else:
            gains = design.pd_torque_gains(wn[i], zeta[i], inertia[i], friction[i])
            bare = design.wn_zeta((inertia[i], friction[i], gains[0]))
            unit = "N·m·s/rad"
        kp[i], kv[i] = gains
        if kv[i] < 0 and params.negative_kv != "allow":  # the drive alone damps more than ζ asks
            negative.append((plant.joint_names[i], float(kv[i]), unit, float(zeta[i]), bare[1]))
            kv[i] = 0.0
    if negative:
        _negative_kv(params.negative_kv, negative, path)
    return kp, kv


def _negative_kv(choice: str, joints: Sequence[tuple[str, float, str, float, float]], path: str) -> None:
    """k_v < 0 from ω_n, ζ (9.1.3) on ``joints`` (name, k_v, unit, ζ asked, ζ of the drive alone):
    refused (``error``) or clamped to 0 with one warning (``clamp``). (``allow`` keeps it: velocity fed
    back positively cancels part of the back-EMF's damping, so the loop has the ζ asked for.)"""
    zetas = {z for *_, z, _ in joints}
    asked = f"ζ = {joints[0][3]:g}" if len(zetas) == 1 else "the ζ asked"
    each = "; ".join(
        f"{j} k_v = {kv:.3g} {unit}"
        + ("" if len(zetas) == 1 else f" for ζ = {z:g}")
        + f", ζ at k_v = 0: {bare:.3g}"
        for j, kv, unit, z, bare in joints
    )
    why = (
        f"{asked} needs k_v < 0 on {len(joints)} joint(s) ({each}): the drive's own damping "
        "(back-EMF k_a k_b/R_a and friction) alone damps more (9.1.3)"
    )
    if choice == "error":
        raise ConfigError(
            join(path, "negative_kv"), f"{why}; ask for a larger ζ, or set negative_kv: clamp or allow"
        )
    warnings.warn(
        f"{path}: {why}; k_v clamped to 0, so those loops have the larger ζ "
        "(negative_kv: allow keeps the k_v < 0 and the ζ asked for; error refuses)",
        TrackctlWarning,
        stacklevel=3,
    )


def pd_servos(
    plant: Plant, kp: np.ndarray, kv: np.ndarray, derivative: Derivative, ki: Sequence[float] | None = None
) -> tuple[JointServo, ...]:
    """The linear closed loop of independent-joint P(I)D on each joint (9.1.2, 9.2.4), with the
    plant's own joint spring: J_eff = n² M_ii(q0), f_eff = n² f (9.1.1)."""
    terms = joint_terms(plant.model, plant.q0, plant.joint_dofs)
    integral = list(ki) if ki is not None else [0.0] * plant.n_joints
    out = []
    for i, drive in enumerate(plant.drives):
        n, m, b = drive.n, float(terms.inertia[i]), float(terms.friction[i])
        j_eff, f_eff, k_i = n * n * m, n * n * b, integral[i]
        units: GainUnits
        if drive.mode == "voltage":
            units = "voltage"
            loop = design.JointLoop.voltage_pd(
                kp[i], kv[i], j_eff, f_eff, drive.resistance, drive.k, drive.k, n, derivative, k_i
            )
        else:
            units = "torque"
            loop = design.JointLoop.torque_pd(kp[i], kv[i], m, b, derivative, k_i)
        loop = dataclasses.replace(loop, k_spring=float(terms.stiffness[i]))
        servo = JointServo(
            loop, float(kp[i]), float(kv[i]), units, j_eff, f_eff, ki=k_i, slide=bool(terms.slide[i])
        )
        out.append(servo)
    return tuple(out)


class OnboardPD:
    """The dcmotors' on-board controllers as a P(I)D's law: motor-side gains, setpoint table."""

    def __init__(
        self,
        plant: Plant,
        kp: np.ndarray,
        kv: np.ndarray,
        derivative: Derivative,
        ki: np.ndarray | None = None,
    ) -> None:
        self.plant = plant
        error_rate = derivative == "error"
        gains = [onboard_pd_gains(d, kp[j], kv[j], error_rate) for j, d in enumerate(plant.drives)]
        self.kp_m = [g[0] for g in gains]
        self.kd_m = [g[1] for g in gains]
        self.velocity_factor = np.array([g[2] for g in gains])
        self.ki_m = [
            0.0 if ki is None else onboard_integral_gain(d, ki[j]) for j, d in enumerate(plant.drives)
        ]

    def edit_spec(self, spec: mujoco.MjSpec) -> None:
        """Every joint's dcmotor on its on-board controller, and the bodies' pose sensors (the loop then
        runs in MuJoCo's ``rollout``, which records the poses through them)."""
        for j, (joint, drive) in enumerate(zip(self.plant.joint_names, self.plant.drives, strict=True)):
            use_onboard_pd(spec, joint, drive, self.kp_m[j], self.kd_m[j], self.ki_m[j])
        add_pose_sensors(spec)

    def table(self, run: Run) -> EngineTable:
        """``ctrl`` rows of the run: θ* = gear·q_d, θ̇* = c·gear·q̇_d per actuator."""
        m, table = run.model, run.reference
        actuators = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, j) for j in self.plant.joint_names]
        ctrladr = np.asarray(m.actuator_ctrladr[actuators], dtype=int)
        gear = self.plant.gears
        out = np.zeros((table.rows, m.nu))
        out[:, ctrladr] = table.q * gear
        out[:, ctrladr + 1] = table.dq * (self.velocity_factor * gear)
        return EngineTable(out)


class PD(Controller):
    """Independent-joint PD on each drive's command (9.1.2)."""

    name = "pd"
    Params = PDParams

    def __init__(self, params: PDParams, plant: Plant) -> None:
        super().__init__(params, plant)
        self.kp, self.kv = pd_gains(params, plant)
        self.onboard = OnboardPD(plant, self.kp, self.kv, params.derivative) if params.engine else None

    def edit_spec(self, spec: mujoco.MjSpec) -> bool:
        if self.onboard is None:
            return False
        self.onboard.edit_spec(spec)
        return True

    def runs_in_engine(self) -> bool:
        return self.onboard is not None

    def feedback(self, run: Run) -> tuple[np.ndarray, np.ndarray]:
        """The law as u_i = F[i] − W z for the run: W (n, len z), F (ticks, n) (module docstring)."""
        scale = self.plant.commands.pd_scale
        n = len(self.kp)
        w = np.zeros((n, run.z.shape[0]))
        w[np.arange(n), run.q_index] = scale * self.kp
        w[np.arange(n), run.dq_index] = scale * self.kv
        f = run.reference.q * (scale * self.kp)
        if self.params.derivative == "error":
            f += run.reference.dq * (scale * self.kv)
        return w, f

    def blockwise(self) -> bool:  # start binds one block's rows; per-run state is reset in reset()
        return type(self).start is PD.start  # (a subclass with its own start says so itself)

    def start(self, run: Run) -> Law:
        if self.onboard is not None:
            return self.onboard.table(run)
        return affine_law(*self.feedback(run), run)

    def describe(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "kp": self.kp.tolist(),
            "kv": self.kv.tolist(),
            "derivative": self.params.derivative,
        }
        if self.params.engine:
            out["engine"] = True
        return out

    def linear_model(self) -> LinearModel:
        return LinearModel(pd_servos(self.plant, self.kp, self.kv, self.params.derivative))
