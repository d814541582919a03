"""Joint-space control of a Cartesian trajectory through trajectory conversion (9.6.1).

The chapter's first scheme for a Cartesian input (输入直角坐标轨迹在关节空间控制的方案):
the desired ee trajectory X_d, Ẋ_d, Ẍ_d is converted into q_d, q̇_d, q̈_d by inverse
kinematics (9.6.1, :mod:`trackctl.scenario.ik`: damped least squares on MuJoCo's site Jacobians,
q̇_d = J⁺ Ẋ_d, q̈_d = J⁺ (Ẍ_d − J̇ q̇_d), null-space posture for a redundant arm), and an
ordinary joint-space controller tracks the converted reference:

    q_d(t) = invkin(X_d(t)),   command = inner(q, q̇; q_d, q̇_d, q̈_d)

The conversion is done once, on the whole control grid, before the loop; the loop's
joint reference (``q_des``, ``err/*`` in the time series, ``rms_error``) *is* the
converted reference, so every joint-space controller tracks a Cartesian trajectory the
same way — ``ik_joint`` makes the scheme explicit and sets the conversion's options.
It requires a Cartesian trajectory (``line`` or ``circle``).

Parameters: ``inner`` (required), the joint-space controller ``{type: <name or plug-in>, ...its
parameters}`` (e.g. ``{type: pd, wn: 30, zeta: 1}``), found and validated as any controller (errors
name ``controller.inner.<key>``); and the conversion's options (:class:`trackctl.controller.IKOptions`):
``damping`` λ [m] / [rad] (1e-3), ``iterations`` (50), ``tolerance`` [m] / [rad] (1e-10),
``null_gain`` k_N [1/s] (1), ``orientation`` (true).

Everything else is the inner controller's: its law, its spec edit, its linear model and metrics.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import mujoco

from trackctl import plugins
from trackctl.config import join, param, to_plain, to_str
from trackctl.controller import Controller, IKOptions, Law, LinearModel, Plant, Run
from trackctl.errors import ConfigError

PATH = "controller"
INNER = join(PATH, "inner")


@dataclass(frozen=True)
class IKJointParams(IKOptions):
    """``controller:`` of ``ik_joint``: the inner controller and the conversion's options."""

    inner: Mapping[str, Any] = param(factory=dict, doc="the joint-space controller: {type: ..., its keys}")


class IKJoint(Controller):
    """A joint-space controller on the IK-converted Cartesian reference (9.6.1)."""

    name = "ik_joint"
    Params = IKJointParams

    def __init__(self, params: IKJointParams, plant: Plant) -> None:
        super().__init__(params, plant)
        if not params.inner:
            raise ConfigError(
                INNER, "required key is missing: the joint-space controller, e.g. {type: pd, wn: 30}"
            )
        if "type" not in params.inner:
            raise ConfigError(join(INNER, "type"), "required key is missing")
        self.inner_type = to_str(params.inner["type"], join(INNER, "type"))
        inner_cls = plugins.resolve(self.inner_type, plant.base_dir, join(INNER, "type"))
        if issubclass(inner_cls, IKJoint):
            raise ConfigError(join(INNER, "type"), "ik_joint cannot wrap itself")
        raw = {k: v for k, v in params.inner.items() if k != "type"}
        self.inner = plugins.build(inner_cls, raw, plant, INNER)
        self.options = IKOptions(**{f.name: getattr(params, f.name) for f in dataclasses.fields(IKOptions)})

    def ik_options(self) -> IKOptions:
        return self.options

    def edit_spec(self, spec: mujoco.MjSpec) -> bool:
        return self.inner.edit_spec(spec)

    def runs_in_engine(self) -> bool:
        return self.inner.runs_in_engine()

    def blockwise(self) -> bool:
        return type(self).start is IKJoint.start and self.inner.blockwise()

    def reset(self) -> None:
        self.inner.reset()

    def start(self, run: Run) -> Law:
        """The inner controller's law (the converted reference is the loop's joint reference)."""
        return self.inner.start(run)

    def describe(self) -> dict[str, Any]:
        inner = {"type": plugins.absolute(self.inner_type, self.plant.base_dir), **self.inner.describe()}
        return {"inner": inner, **to_plain(self.options)}

    def metrics(self) -> dict[str, Any]:
        return self.inner.metrics()

    def metric_units(self) -> dict[str, str]:
        return self.inner.metric_units()

    def linear_model(self) -> LinearModel | None:
        return self.inner.linear_model()

    def parameter_units(self) -> dict[str, str]:
        units = super().parameter_units()
        units.update({f"inner.{k}": v for k, v in self.inner.parameter_units().items()})
        return units
