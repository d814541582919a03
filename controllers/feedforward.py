"""Open-loop (feedforward-only) control, chapter 9 "策略一：开环控制" (strategy 1).

    τ = D_a(q_d) q̈_d + h_a(q_d, q̇_d) + G_a(q_d) + F_a(q̇_d)                  [N·m]

The torque the model says the reference motion needs, computed from the reference alone:
no measurement is used, so nothing corrects a model error, a disturbance or an initial
error (the chapter's verdict: 不实用, impractical). F_a(q̇_d) is the model's viscous
friction; with ``model_error: {friction: false}`` it is left out and the law is literally
the chapter's τ = D(q_d) q̈_d + H(q_d, q̇_d) + G(q_d).

Drives: torque drives take τ; voltage drives take U_a = R_a τ/(k_a·gear) + k_b·gear·q̇_d [V],
the voltage that delivers τ when the joint moves at the *desired* speed. (The motor's own
back-EMF then still acts as a velocity feedback k_a k_b gear²/R_a (q̇_d − q̇): physics of
the voltage-driven motor, not of the controller.)

The reference is known for the whole run, so the commands of every tick are computed at the
start; each tick copies its row.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from trackctl.config import param
from trackctl.controller import Controller, Law, Plant, Run
from trackctl.sim.dynamics import DynamicsModel, ModelErrorConfig


@dataclass(frozen=True)
class FeedforwardParams:
    """``controller:`` of ``feedforward``."""

    model_error: ModelErrorConfig = param(factory=ModelErrorConfig, doc="how the model is wrong")


class Feedforward(Controller):
    """τ = D_a(q_d) q̈_d + h_a(q_d, q̇_d) + G_a(q_d) + F_a(q̇_d), open loop (strategy 1)."""

    name = "feedforward"
    Params = FeedforwardParams

    def __init__(self, params: FeedforwardParams, plant: Plant) -> None:
        super().__init__(params, plant)
        self.model = DynamicsModel(
            plant.model, plant.spec, plant.joint_dofs, plant.q0, site=plant.ee_site, error=params.model_error
        )

    def blockwise(self) -> bool:  # start binds one block's rows; per-run state is reset in reset()
        return type(self).start is Feedforward.start  # (a subclass with its own start says so itself)

    def start(self, run: Run) -> Law:
        model, table, n = self.model, run.reference, self.plant.n_joints
        model.bind(run.model, run.data)
        tau, friction, tmp = np.zeros(n), np.zeros(n), np.zeros(n)
        commands = np.zeros((table.rows, n))
        for i in range(table.rows):
            model.inverse_dynamics(table.q[i], table.dq[i], table.ddq[i], tau)
            model.friction(table.dq[i], friction)
            tau += friction
            self.plant.commands.command(tau, table.dq[i], commands[i], tmp)
        rows, out = list(commands), run.command

        def law(i: int) -> None:
            out[:] = rows[i]

        return law

    def describe(self) -> dict[str, object]:
        return {"model_error": self.model.describe()}
