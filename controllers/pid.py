"""Independent-joint PID with anti-windup (9.2.4, on the PD of 9.1.2).

voltage drives:  U_a = (k_p e + k_v ė + k_i ∫e dt) / n     [V]   (k_i [V/(rad·s)])
torque drives:   τ   =  k_p e + k_v ė + k_i ∫e dt          [N·m] (k_i [N·m/(rad·s)])

The PD part is exactly :mod:`trackctl.controllers.pd` (``kp``/``kv`` or ``wn``/``zeta``,
``derivative``). The integral term removes the steady-state error of a constant
disturbance (9.2.4: differentiating ë + k_v ė + k_p e + k_i ∫e = f_dist gives k_i e = 0
in steady state), where PD alone leaves e_ss = n R_a T_e/(k_a k_p) (9.1.4). ``ki`` is
given directly or as ``integral_time`` T_i [s] (k_i = k_p/T_i per joint). With gains from
ω_n, ζ the closed loop s³ + 2ζω_n s² + ω_n² s + ω_n²/T_i is stable iff T_i > 1/(2ζω_n).

The integral is kept as the integral *term* I [V or N·m], I ← I + T_c (k_i e/n [or k_i e] + aw),
with anti-windup (``anti_windup``: ``none``, ``clamping``, ``back_calculation`` with ``tracking_time``)
on each drive's saturation band: :mod:`trackctl.controllers.integral`, shared with ``partitioned``.

``engine: true`` (with ``anti_windup: none``) runs the law in the dcmotors' on-board
controllers, as ``pd``'s ``engine: true`` does, with the on-board integrator
x_I = ∫(θ* − θ) dt and k_i mapped like k_p (:func:`trackctl.sim.drive.onboard_integral_gain`);
MuJoCo integrates x_I by Euler every physics step, which is this controller's forward Euler
when the control period is one step.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from trackctl.config import PerJoint, join, param
from trackctl.controller import Controller, Law, LinearModel, Plant, Run
from trackctl.controllers.integral import (
    IntegralParams,
    IntegralTerm,
    integral_gains,
    saturation_band,
    tracking_times,
)
from trackctl.controllers.pd import OnboardPD, PDParams, pd_gains, pd_servos
from trackctl.errors import ConfigError

PATH = "controller"


@dataclass(frozen=True)
class PIDParams(IntegralParams, PDParams):
    """``controller:`` of ``pid``: the PD keys plus the integral action."""

    ki: PerJoint | None = param(None, unit="V/(rad·s) | N·m/(rad·s)", doc="k_i (or give integral_time)")


class PID(Controller):
    """Independent-joint PID on each drive's command with optional anti-windup (9.2.4)."""

    name = "pid"
    Params = PIDParams

    def __init__(self, params: PIDParams, plant: Plant) -> None:
        super().__init__(params, plant)
        self.kp, self.kv = pd_gains(params, plant)
        self.ki = integral_gains(params.ki, params.integral_time, self.kp, PATH)
        self.tracking_time = tracking_times(params, self.kp, self.kv, self.ki, PATH)
        self.onboard: OnboardPD | None = None
        if params.engine:
            if params.anti_windup != "none":
                raise ConfigError(
                    join(PATH, "engine"),
                    "the on-board integrator has no anti-windup of this kind: needs anti_windup: none",
                )
            self.onboard = OnboardPD(plant, self.kp, self.kv, params.derivative, ki=self.ki)
        self._integral = IntegralTerm(
            self.ki * plant.commands.pd_scale, params.anti_windup, self.tracking_time, saturation_band(plant),
            float(plant.control_period),
        )  # fmt: skip
        self.integral = self._integral.value  # I [V or N·m] per joint, reset at every run

    def runs_in_engine(self) -> bool:
        return self.onboard is not None

    def reset(self) -> None:
        self._integral.reset()

    def edit_spec(self, spec: mujoco.MjSpec) -> bool:
        if self.onboard is None:
            return False
        self.onboard.edit_spec(spec)
        return True

    def blockwise(self) -> bool:  # start binds one block's rows; per-run state is reset in reset()
        return type(self).start is PID.start  # (a subclass with its own start says so itself)

    def start(self, run: Run) -> Law:
        """The law on the run's arrays: u = scale·(k_p e + k_v ė) + I, then I ← I + T_c (k_i e + aw)."""
        if self.onboard is not None:
            return self.onboard.table(run)
        nj = self.plant.n_joints
        scale = self.plant.commands.pd_scale
        kp, kv = self.kp, self.kv
        error_rate = self.params.derivative == "error"
        integral = self._integral
        e, de, u = np.zeros(nj), np.zeros(nj), np.zeros(nj)
        q, dq, out = run.q, run.dq, run.command
        rq, rdq = run.reference.q, run.reference.dq
        step = integral.step

        def law(i: int) -> None:
            np.subtract(rq[i], q, out=e)
            if error_rate:
                np.subtract(rdq[i], dq, out=de)
            else:
                np.negative(dq, out=de)
            np.multiply(kp, e, out=u)
            np.multiply(de, kv, out=de)
            np.add(u, de, out=u)
            np.multiply(u, scale, out=u)
            np.add(u, integral.value, out=u)
            out[:] = u
            step(e, u, dq)  # I ← I + T_c (k_i e + anti-windup)

        return law

    def describe(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "kp": self.kp.tolist(),
            "kv": self.kv.tolist(),
            "ki": self.ki.tolist(),
            "derivative": self.params.derivative,
            "anti_windup": self.params.anti_windup,
        }
        if self.params.anti_windup == "back_calculation":
            out["tracking_time"] = self.tracking_time.tolist()
        if self.onboard is not None:
            out["engine"] = True
        return out

    def linear_model(self) -> LinearModel:
        return LinearModel(pd_servos(self.plant, self.kp, self.kv, self.params.derivative, self.ki))
