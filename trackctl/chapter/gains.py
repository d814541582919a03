"""``trackctl gains``: the chapter's gain design (9.1.3, 9.1.4) for a drive and a load range.

From flags (the 9.1 rig's values are the defaults) or a scenario file (its drives, each joint's
load J_L = (n² M_ii(q0) − J_m)/n², its gains, sim period/integrator, constant disturbances, ramp
rate and delay, and for an elastic joint its free resonance as ``--resonance``; flags given as
well override it), print per load inertia:

* J_eff = J_m + n² J_L, f_eff = f_m + n² f_L, the motor gain k and time constant T_m (9.1.1);
* the gains k_p, k_v (given, or designed: ``--wn`` at the lightest load so ω_n never exceeds it,
  ``--zeta`` at the heaviest so ζ never falls below it; or, with only ``--resonance ω_0@J_0``,
  the largest k_p = ω_0² J_0 R_a/(4 k_a) that keeps ω_n ≤ ω_r/2, with the critical k_v);
* ω_n, ζ, the closed-loop poles (third order with L_a), 10–90 % rise, 2 % settling and overshoot
  of the step response without and with the PD zero (9.1.2's numerator s k_a k_v + k_a k_p);
* e_ssp = n R_a T_e/(k_a k_p) (``--disturbance T_e`` [N·m at the motor shaft]) and its bound
  4 n T_e/(ω_0² J_0), the ramp error e_ssv (``--ramp A`` [rad/s]);
* ω_r = ω_0 sqrt(J_0/J_eff) and ω_n/ω_r (``--resonance``);
* the sampled loop at the simulation's control period, timestep and integrator (and ``--delay``):
  spectral radius and the damping the samples show (:func:`trackctl.chapter.design.sampled_loop`).

Warnings (stderr, and ``warnings`` in ``--json``): the sampled loop is unstable or loses damping
(gains too high for the simulation), ω_n > ω_r/2, an unstable third-order loop with L_a.
``--mode torque`` designs the torque loop m q̈ + b q̇ = k_p e + k_v ė instead (gains in N·m/rad).
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from trackctl import catalog
from trackctl.errors import ConfigError

# NumPy, the formulas and the simulator's modules (MuJoCo) are imported where they are used: the
# command line declares this command's flags (add_arguments) for every command, --help included.
if TYPE_CHECKING:
    import numpy as np

    from trackctl.chapter import design
    from trackctl.scenario.schema import SimConfig
    from trackctl.sim.drive import DriveConfig


def _sim() -> type[SimConfig]:
    """The scenario's ``sim:`` section, whose defaults are the design's."""
    from trackctl.scenario.schema import SimConfig

    return SimConfig


@dataclass(frozen=True)
class GainsRequest:
    """One joint's design problem."""

    joint: str
    loads: tuple[float, ...]  # J_L [kg·m²] (or kg for slides)
    load_damping: float  # f_L [N·m·s/rad]
    drive: DriveConfig
    wn: float | None = None  # [rad/s]
    zeta: float = 1.0
    kp: float | None = None  # [V/rad] (torque: N·m/rad)
    kv: float | None = None  # [V·s/rad] (torque: N·m·s/rad)
    resonance: tuple[float, float] | None = None  # (ω_0 [rad/s], J_0 [kg·m², motor side])
    structural_zeta: float | None = None  # ζ_s of the spring behind --resonance: check the elastic loop
    feedback: str = "link"  # the elastic loop's measurement: link (non-collocated) or motor
    disturbance: float = 0.0  # T_e [N·m] at the motor shaft (load torque, 9.1.4)
    ramp: float | None = None  # A [rad/s]
    derivative: str = "measurement"
    control_period: float = field(default_factory=lambda: _sim().control_period)
    timestep: float = field(default_factory=lambda: _sim().timestep)
    integrator: str = field(default_factory=lambda: _sim().integrator)
    delay: int = 0  # control periods


def parse_loads(text: str) -> tuple[float, ...]:
    """``4``, ``2,4,8`` or a range ``2:8`` (its ends) / ``2:8:5`` (5 values) [kg·m²]."""
    import numpy as np

    path = "--load-inertia"
    try:
        if ":" in text:
            parts = [float(p) for p in text.split(":")]
            if len(parts) not in (2, 3):
                raise ValueError
            count = int(parts[2]) if len(parts) == 3 else 2
            if count < 2 or parts[1] < parts[0]:
                raise ValueError
            values = tuple(float(v) for v in np.linspace(parts[0], parts[1], count))
        else:
            values = tuple(float(p) for p in text.split(","))
    except ValueError:
        raise ConfigError(
            path, f"expected a value, a list a,b,c or a range lo:hi[:count], got {text!r}"
        ) from None
    if not values or any(not (math.isfinite(v) and v >= 0) for v in values):
        raise ConfigError(path, f"load inertias must be >= 0 kg·m², got {text!r}")
    return values


def parse_resonance(text: str) -> tuple[float, float]:
    """``ω_0@J_0``: a resonance ω_0 [rad/s] measured at the motor-side inertia J_0 [kg·m²]."""
    w, sep, j = text.partition("@")
    try:
        w0, j0 = float(w), float(j)
    except ValueError:
        raise ConfigError("--resonance", f"expected w0@J0 (rad/s @ kg·m²), got {text!r}") from None
    if not sep or not (w0 > 0 and j0 > 0 and math.isfinite(w0) and math.isfinite(j0)):
        raise ConfigError("--resonance", f"expected w0@J0 with both > 0, got {text!r}")
    return w0, j0


# ---------------------------------------------------------------- the design


def _figures(tf: design.TF) -> dict[str, float | None]:
    from trackctl.chapter import design

    fig = design.step_response_figures(tf)
    return {
        "rise_time": _num(fig.rise_time),
        "settling_time": _num(fig.settling_time),
        "overshoot": _num(fig.overshoot),
        "peak_time": _num(fig.peak_time),
    }


def _num(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _poles(poles: np.ndarray) -> list[list[float]]:
    return [[float(p.real), float(p.imag)] for p in sorted(poles, key=lambda z: (z.real, z.imag))]


#: A closed loop whose least damped pole has ζ below this rings for many periods: "poorly damped".
POORLY_DAMPED = 0.05
#: The relative move of the sampled loop's poles that the integrator may cause before ``gains`` warns.
INTEGRATOR_SHIFT_MAX = 0.1


def _pole_shift(poles: np.ndarray, reference: np.ndarray) -> float:
    """The largest relative distance [-] between the continuous-equivalent ``poles`` and the
    ``reference`` ones, matched by size (both sorted by magnitude, then argument)."""
    import numpy as np

    a = sorted(np.asarray(poles, dtype=complex), key=lambda z: (abs(z), np.angle(z)))
    b = sorted(np.asarray(reference, dtype=complex), key=lambda z: (abs(z), np.angle(z)))
    if len(a) != len(b) or not a:
        return 0.0
    return float(max(abs(x - y) / max(abs(y), 1e-12) for x, y in zip(a, b, strict=True)))


def _kp_limit_two_inertia(req: GainsRequest, j_effs: Sequence[float], voltage: bool) -> float:
    """The largest k_p [V/rad or N·m/rad] keeping ω_n ≤ ω_r/2 at every load, with the two-inertia ω_r
    (:func:`~trackctl.chapter.design.two_inertia_resonance_at`): ω_n² = k_a k_p/(J_eff R_a) (voltage) or
    k_p n²/J_eff (torque)."""
    from trackctl.chapter import design

    assert req.resonance is not None
    w0, j0 = req.resonance
    dr = req.drive
    limits = []
    for je in j_effs:
        w_r = design.two_inertia_resonance_at(w0, j0, je, dr.rotor_inertia)
        wn = design.wn_limit(w_r)
        limits.append(wn * wn * je * dr.resistance / dr.k if voltage else wn * wn * je / dr.n**2)
    return min(limits)  # inf only if no load has a resonance (every J_L = 0)


def design_gains(req: GainsRequest) -> dict[str, Any]:
    """The design of one joint as a JSON-able mapping (module docstring); warnings under ``warnings``."""
    import numpy as np

    from trackctl.chapter import design

    dr = req.drive
    n = dr.n
    r, k = dr.resistance, dr.k
    voltage = dr.mode == "voltage"
    warnings: list[str] = []
    notes: list[str] = []
    j_effs = [design.j_eff(dr.rotor_inertia, j_l, n) for j_l in req.loads]
    f_eff = design.f_eff(dr.motor_damping, req.load_damping, n)
    j_min, j_max = min(j_effs), max(j_effs)
    if j_min <= 0:
        raise ConfigError(
            "--load-inertia", "J_eff = J_m + n² J_L must be > 0 (rotor inertia and load both 0)"
        )
    # joint-side inertia/friction for torque drives
    m_min, m_max, b_joint = j_min / (n * n), j_max / (n * n), f_eff / (n * n)
    if req.resonance is not None and not req.resonance[1] > dr.rotor_inertia:
        raise ConfigError(
            "--resonance",
            f"J_0 = {req.resonance[1]:g} kg·m² must exceed the rotor's J_m = {dr.rotor_inertia:g} kg·m² (the "
            "motor-side inertia the resonance was measured at includes it)",
        )

    def kv_for(kp: float, zeta: float) -> float:
        if voltage:
            return design.voltage_kv_for_zeta(kp, zeta, j_max, f_eff, r, k, k)
        return design.torque_kv_for_zeta(kp, zeta, m_max, b_joint)

    rule: str
    if req.kp is not None:
        kp = req.kp
        kv = req.kv if req.kv is not None else kv_for(kp, req.zeta)
        rule = "given" if req.kv is not None else f"k_p given; k_v for ζ = {req.zeta:g} at the heaviest load"
    elif req.wn is not None:
        kp = (
            design.pd_voltage_gains(req.wn, req.zeta, j_min, f_eff, r, k, k)[0]
            if voltage
            else design.pd_torque_gains(req.wn, req.zeta, m_min, b_joint)[0]
        )
        kv = req.kv if req.kv is not None else kv_for(kp, req.zeta)
        rule = f"ω_n = {req.wn:g} rad/s at the lightest load, ζ = {req.zeta:g} at the heaviest"
    elif req.resonance is not None:
        # the largest k_p with ω_n ≤ ω_r/2 at every load, ω_r of the two-inertia joint (the chapter's
        # one-inertia ω_r = ω_0 sqrt(J_0/J_eff) gives design.kp_limit, too high when J_m is not ≪ n²J_L)
        kp = _kp_limit_two_inertia(req, j_effs, voltage)
        kv = req.kv if req.kv is not None else kv_for(kp, req.zeta)
        rule = "largest k_p with ω_n ≤ ω_r/2 (9.1.3, two-inertia ω_r), k_v for ζ at the heaviest load"
    else:
        raise ConfigError(
            "--wn", "give the gains (--kp [--kv]), a target (--wn [--zeta]) or --resonance w0@J0"
        )
    if kp <= 0:
        raise ConfigError("--kp", f"must be > 0, got {kp!r}")
    if voltage and kv < 0:
        bare = min(design.pd_voltage_wn_zeta(kp, 0.0, je, f_eff, r, k, k)[1] for je in j_effs)
        notes.append(
            f"k_v = {kv:.4g} V·s/rad < 0: the back-EMF k_a k_b alone damps more than ζ asks for (9.1.3), "
            f"at least ζ = {bare:.3g} with k_v = 0; in a scenario, controller.negative_kv chooses: clamp "
            "(k_v = 0, that ζ; the default, warned), error, or allow (this k_v)"
        )
    integrator = req.integrator
    loads_out = []
    for j_l, je in zip(req.loads, j_effs, strict=True):
        if voltage:
            loop = design.JointLoop.voltage_pd(kp, kv, je, f_eff, r, k, k, n, req.derivative)  # type: ignore[arg-type]
            closed = design.pd_closed_loop(kp, kv, je, f_eff, r, k, k, dr.inductance, "measurement")
            closed_zero = design.pd_closed_loop(kp, kv, je, f_eff, r, k, k, dr.inductance, "error")
        else:
            loop = design.JointLoop.torque_pd(kp, kv, je / (n * n), b_joint, req.derivative)  # type: ignore[arg-type]
            closed = ((kp,), (loop.m, loop.damping, loop.kp))
            closed_zero = ((kv, kp), (loop.m, loop.damping, loop.kp))
        wn, zeta = loop.wn_zeta()
        poles = design.tf_poles(closed)
        entry: dict[str, Any] = {
            "load_inertia": j_l,
            "J_eff": je,
            "f_eff": f_eff,
            "motor_gain": design.motor_gain(r, f_eff, k, k),
            "T_m": design.mechanical_time_constant(r, je, f_eff, k, k),
            "wn": wn,
            "zeta": zeta,
            "poles": _poles(poles),
            "step": _figures(closed),
            "step_with_zero": _figures(closed_zero),
        }
        if dr.inductance > 0:
            entry["T_e_electrical"] = design.electrical_time_constant(dr.inductance, r)
            if np.any(poles.real >= 0):
                warnings.append(
                    f"J_L = {j_l:g}: with L_a = {dr.inductance:g} H the third-order loop is unstable "
                    f"(poles {', '.join(f'{p:.3g}' for p in poles)})"
                )
        if voltage:
            entry["e_ssp"] = design.steady_state_position_error(req.disturbance, n, r, k, kp)
        else:
            entry["e_ssp"] = loop.steady_state_error(-req.disturbance / n)
        if req.ramp is not None:
            if voltage:
                entry["e_ssv"] = design.ramp_error(
                    req.ramp,
                    kp,
                    f_eff,
                    r,
                    k,
                    k,
                    req.disturbance,
                    n,
                    kv,
                    req.derivative,  # type: ignore[arg-type]
                )
            else:
                entry["e_ssv"] = loop.ramp_error(req.ramp, -req.disturbance / n)
        rule_holds = True
        spring: tuple[float, float] | None = None  # (k_s, c_s) joint side, of the plant or of --resonance
        if req.resonance is not None:
            w0, j0 = req.resonance
            w_r = design.resonance_at(w0, j0, je)
            w_r2 = design.two_inertia_resonance_at(w0, j0, je, dr.rotor_inertia)
            entry["w_r"] = w_r  # the chapter's: one inertia J_eff on a grounded spring
            # the rotor J_m and the load on the spring between them (None without a load: no resonance)
            entry["w_r_two_inertia"] = w_r2 if math.isfinite(w_r2) else None
            entry["wn_over_wr"] = wn / w_r2
            entry["e_ssp_bound"] = design.steady_state_error_bound(req.disturbance, n, w0, j0)
            rule_holds = wn <= design.wn_limit(w_r2) * (1 + 1e-9)
            if not rule_holds:
                warnings.append(
                    f"J_L = {j_l:g}: ω_n = {wn:.4g} rad/s exceeds ω_r/2 = {w_r2 / 2:.4g} rad/s (ω_r = "
                    f"{w_r2:.4g} rad/s of the two-inertia joint; the chapter's one-inertia estimate: "
                    f"{w_r:.4g}): the gains excite the structural resonance (9.1.3)"
                )
            if req.structural_zeta is not None and dr.joint_stiffness is None and dr.rotor_inertia > 0 \
                    and math.isfinite(w_r2):  # fmt: skip
                j_r, j_load = dr.rotor_inertia / (n * n), (je - dr.rotor_inertia) / (n * n)
                k_s = design.elastic_stiffness_for(w_r2, j_r, j_load)
                spring = (k_s, 2.0 * req.structural_zeta * w_r2 * j_r * j_load / (j_r + j_load))
        if dr.joint_stiffness is not None:  # the plant really has the spring
            spring = (dr.joint_stiffness, dr.joint_damping)
            _, w_plant = design.elastic_joint_frequencies(
                dr.joint_stiffness, dr.rotor_inertia / (n * n), je / (n * n) - dr.rotor_inertia / (n * n)
            )
            rule_holds = rule_holds and wn <= design.wn_limit(w_plant) * (1 + 1e-9)
        if spring is not None:
            # the rigid design's loop on the two-mass joint: rotor, spring, link, the gains
            j_rotor = dr.rotor_inertia / (n * n)
            poles4 = design.elastic_closed_loop_poles(
                loop,
                j_rotor,
                spring[0],
                spring[1],
                req.load_damping,
                req.feedback,  # type: ignore[arg-type]
            )
            mode = max(poles4, key=lambda z: abs(z.imag))
            mode_zeta = float(-mode.real / abs(mode)) if abs(mode) > 0 else 1.0
            margin = design.least_damping(poles4)
            entry["elastic"] = {
                "poles": _poles(poles4),
                "mode_frequency": float(abs(mode.imag)),
                "mode_zeta": mode_zeta,
                "least_zeta": margin,
                "feedback": req.feedback,
            }
            where = f"on the elastic joint (k_s = {spring[0]:.4g} N·m/rad, {req.feedback}-side measurement)"
            if np.any(poles4.real >= 0):
                warnings.append(
                    f"J_L = {j_l:g}: {where} the loop is unstable: the mode at {abs(mode.imag):.4g} rad/s "
                    f"has ζ = {mode_zeta:.3f}"
                    + (" although the chapter's rule ω_n ≤ ω_r/2 holds" if rule_holds else "")
                )
            elif rule_holds and margin < POORLY_DAMPED:
                warnings.append(
                    f"J_L = {j_l:g}: the chapter's rule ω_n ≤ ω_r/2 holds, but {where} the loop is "
                    f"poorly damped: stability margin ζ = {margin:.3f} (mode at {abs(mode.imag):.4g} rad/s)"
                )
        sampled = design.sampled_loop(loop, req.control_period, req.timestep, integrator, req.delay)  # type: ignore[arg-type]
        eq = sampled.equivalent_poles()
        # the integrator's own effect: the same sampled loop with the plant integrated exactly (h → 0)
        exact = design.sampled_loop(loop, req.control_period, req.timestep, "exact", req.delay)
        shift = _pole_shift(eq, exact.equivalent_poles())
        osc = eq[np.abs(eq.imag) > 1e-9]
        zeta_s = float(np.min(-osc.real / np.abs(osc))) if osc.size else 1.0  # real poles: not oscillatory
        entry["sampled"] = {
            "spectral_radius": sampled.spectral_radius,
            "stable": sampled.stable,
            "zeta": zeta_s,
            "control_period": req.control_period,
            "timestep": req.timestep,
            "integrator": integrator,
            "delay": req.delay,
            "integrator_pole_shift": shift,
        }
        where = f"control period {req.control_period:g} s, timestep {req.timestep:g} s, {integrator}"
        where += f", delay {req.delay}" if req.delay else ""
        if not sampled.stable:
            warnings.append(
                f"J_L = {j_l:g}: gains too high for the simulation ({where}): the sampled loop is unstable, "
                f"spectral radius {sampled.spectral_radius:.4f} ≥ 1"
            )
        elif shift > INTEGRATOR_SHIFT_MAX:
            warnings.append(
                f"J_L = {j_l:g}: the integrator ({integrator}, timestep {req.timestep:g} s) moves the "
                f"loop's poles by {100 * shift:.0f} % from the step-free loop: the simulated error will be "
                "partly the integrator's; a smaller timestep (same control period) avoids it (`trackctl "
                "run --check-step` measures it)"
            )
        elif zeta_s < min(zeta, 1.0) - 0.1:
            warnings.append(
                f"J_L = {j_l:g}: the sampled loop ({where}) is much less damped than designed: "
                f"ζ ≈ {zeta_s:.3f} instead of {zeta:.3f} (spectral radius {sampled.spectral_radius:.4f})"
            )
        loads_out.append(entry)
    units = {"kp": "V/rad", "kv": "V·s/rad"} if voltage else {"kp": "N·m/rad", "kv": "N·m·s/rad"}
    return {
        "joint": req.joint,
        "mode": dr.mode,
        "derivative": req.derivative,
        "drive": {
            "gear": dr.gear,
            "n": n,
            "rotor_inertia": dr.rotor_inertia,
            "motor_damping": dr.motor_damping,
            "torque_constant": k,
            "resistance": r,
            "inductance": dr.inductance,
        },
        "load_damping": req.load_damping,
        "gains": {"kp": kp, "kv": kv, "rule": rule, "units": units},
        "resonance": None
        if req.resonance is None
        else {
            "w0": req.resonance[0],
            "J0": req.resonance[1],
            "kp_max_chapter": design.kp_limit(req.resonance[0], req.resonance[1], r, k)
            if voltage
            else req.resonance[0] ** 2 * req.resonance[1] / (4 * n * n),
            "kp_max": _kp_limit_two_inertia(req, j_effs, voltage),
        },
        "disturbance_T_e": req.disturbance,
        "ramp": req.ramp,
        "loads": loads_out,
        "warnings": warnings,
        "notes": notes,
    }


# ---------------------------------------------------------------- from the command line / a scenario


def _drive_from_flags(base: DriveConfig, args: Any) -> DriveConfig:
    changes: dict[str, Any] = {}
    for flag, key in (
        ("gear", "gear"), ("rotor_inertia", "rotor_inertia"), ("torque_constant", "torque_constant"),
        ("resistance", "resistance"), ("motor_damping", "motor_damping"), ("inductance", "inductance"),
        ("mode", "mode"),
    ):  # fmt: skip
        value = getattr(args, flag, None)
        if value is not None:
            changes[key] = value
    cfg = replace(base, **changes)
    if changes.get("torque_constant") is not None:
        cfg = replace(cfg, back_emf_constant=None)
    from trackctl.sim.drive import validate_drive

    try:
        validate_drive(cfg, "drive")
    except ConfigError as exc:
        flag = "--" + exc.field.rsplit(".", 1)[-1].replace("_", "-")
        raise ConfigError(flag, exc.message) from None
    return cfg


def requests_from_args(args: Any) -> list[GainsRequest]:
    """The design problems of the ``gains`` command's arguments (one per joint)."""
    common: dict[str, Any] = {}
    for key in ("wn", "kp", "kv", "ramp"):
        value = getattr(args, key)
        if value is not None:
            common[key] = value
    for key, unit in (("wn", "rad/s"), ("kp", ""), ("zeta", "")):
        value = getattr(args, key)
        if value is not None and not (math.isfinite(value) and value > 0):
            raise ConfigError(f"--{key}", f"must be > 0{' ' + unit if unit else ''}, got {value!r}")
    if args.kp is not None and args.wn is not None:
        raise ConfigError("--wn", "give either --kp/--kv or --wn/--zeta, not both")
    if args.kv is not None and args.kp is None and args.wn is None and args.resonance is None:
        raise ConfigError("--kv", "needs --kp (or --wn, --resonance)")
    if args.zeta is not None:
        common["zeta"] = args.zeta
    if args.resonance is not None:
        common["resonance"] = parse_resonance(args.resonance)
    if args.structural_zeta is not None:
        if args.resonance is None:
            raise ConfigError("--structural-zeta", "needs --resonance W0@J0 (the spring it damps)")
        if not (math.isfinite(args.structural_zeta) and args.structural_zeta >= 0):
            raise ConfigError("--structural-zeta", f"must be >= 0, got {args.structural_zeta!r}")
        common["structural_zeta"] = args.structural_zeta
    if args.feedback is not None:
        if args.structural_zeta is None:
            raise ConfigError(
                "--feedback", "chooses the elastic loop's measurement: give --structural-zeta too"
            )
        common["feedback"] = args.feedback
    if args.disturbance is not None:
        common["disturbance"] = args.disturbance
    if args.derivative is not None:
        common["derivative"] = args.derivative
    for key in ("control_period", "timestep", "integrator", "delay"):
        value = getattr(args, key)
        if value is not None:
            common[key] = value
    for key in ("control_period", "timestep"):
        if key in common and not common[key] > 0:
            raise ConfigError(f"--{key.replace('_', '-')}", f"must be > 0 s, got {common[key]!r}")
    if "delay" in common and common["delay"] < 0:
        raise ConfigError("--delay", f"must be >= 0 control periods, got {common['delay']!r}")
    loads = parse_loads(args.load_inertia) if args.load_inertia is not None else None
    if args.load_damping is not None and args.load_damping < 0:
        raise ConfigError("--load-damping", f"must be >= 0, got {args.load_damping!r}")
    if args.scenario is None:
        from trackctl.sim.drive import DriveConfig

        drive = _drive_from_flags(DriveConfig(), args)
        req = GainsRequest(
            joint="joint",
            loads=loads or (4.0,),
            load_damping=args.load_damping or 0.0,
            drive=drive,
            **common,
        )
        _check_sim(req)
        return [req]
    return _requests_from_scenario(args, common, loads)


def _check_sim(req: GainsRequest) -> None:
    ratio = req.control_period / req.timestep
    if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio) or round(ratio) < 1:
        raise ConfigError(
            "--control-period", f"must be a whole multiple of the timestep ({req.timestep:g} s)"
        )


def _requests_from_scenario(
    args: Any, common: dict[str, Any], loads: tuple[float, ...] | None
) -> list[GainsRequest]:
    from trackctl.chapter import design
    from trackctl.scenario.build import build_robot
    from trackctl.scenario.schema import load_scenario
    from trackctl.sim.disturbance import ConstantTorque, Delay
    from trackctl.sim.plant import joint_inertia_diagonal, joint_viscous_friction

    scenario = load_scenario(args.scenario)
    robot = build_robot(scenario)
    dofs = robot.dof_adr
    q0 = scenario.trajectory.initial()
    inertia = joint_inertia_diagonal(robot.model, q0, dofs)
    friction = joint_viscous_friction(robot.model, dofs)
    # the scenario's gains, where its controller declares a PD's closed loop (voltage or torque units)
    from trackctl.run import make_controller

    model = make_controller(scenario, robot, q0).linear_model()
    pd_like = model is not None and all(s.units in ("voltage", "torque") for s in model.joints)
    params = scenario.controller.params if pd_like else {}
    base: dict[str, Any] = {
        "control_period": scenario.sim.control_period,
        "timestep": scenario.sim.timestep,
        "integrator": scenario.sim.integrator,
    }
    for dist in scenario.disturbances:
        if isinstance(dist, Delay):
            base["delay"] = dist.periods
    if scenario.trajectory.type == "ramp":
        rate: Any = scenario.trajectory.rate  # type: ignore[attr-defined]
    else:
        rate = None
    out = []
    for i, (name, drive) in enumerate(zip(robot.joint_names, scenario.drives, strict=True)):
        drive = _drive_from_flags(drive, args)
        n = drive.n
        gear2 = drive.gear**2
        j_l = (inertia[i] - drive.rotor_inertia * gear2) if loads is None else None
        f_l = friction[i] - drive.motor_damping * gear2
        req_common = dict(base)
        if model is not None and pd_like:
            servo = model.joints[i]
            if "wn" in params:  # a design request: ω_n (and ζ) at the scenario's load range
                for key in ("wn", "zeta"):
                    if key in params:
                        value = params[key]
                        req_common[key] = float(value[i] if isinstance(value, list | tuple) else value)
            else:  # the controller's resolved gains
                req_common["kp"], req_common["kv"] = servo.kp, servo.kv
            req_common["derivative"] = "error" if servo.loop.rate_weight else "measurement"
        if "kp" in common or "wn" in common:  # flags replace the scenario's gains
            for key in ("kp", "kv", "wn", "zeta"):
                req_common.pop(key, None)
        t_e = 0.0
        for dist in scenario.disturbances:
            if isinstance(dist, ConstantTorque):
                index = dist.joint if isinstance(dist.joint, int) else robot.joint_names.index(dist.joint)
                if index == i:
                    t_e += design.motor_side_load_torque(dist.value, n)
        req_common["disturbance"] = t_e
        if rate is not None:
            req_common["ramp"] = float(rate[i])
        if drive.joint_stiffness is not None and j_l is not None:
            # an elastic joint has its resonance in the plant: ω_r measured at this J_eff (9.1.3)
            j_rotor = drive.rotor_inertia * gear2
            _, w_r = design.elastic_joint_frequencies(drive.joint_stiffness, j_rotor, float(j_l))
            req_common["resonance"] = (w_r, design.j_eff(drive.rotor_inertia, float(j_l), n))
        req_common.update(common)
        if "wn" in req_common and "kp" in req_common:
            req_common.pop("wn")
        out.append(
            GainsRequest(
                joint=name,
                loads=loads if loads is not None else (float(max(j_l or 0.0, 0.0)),),
                load_damping=args.load_damping if args.load_damping is not None else float(max(f_l, 0.0)),
                drive=drive,
                **req_common,
            )
        )
        _check_sim(out[-1])
    return out


# ---------------------------------------------------------------- output


def _f(x: Any, fmt: str = ".4g") -> str:
    if x is None:
        return "—"
    if isinstance(x, float) and not math.isfinite(x):
        return "—"
    return format(x, fmt)


def text_report(designs: Sequence[dict[str, Any]]) -> str:
    """The human-readable design."""
    lines: list[str] = []
    for d in designs:
        dr, g = d["drive"], d["gains"]
        lines.append(
            f"joint {d['joint']}: {d['mode']} drive, n = 1/{dr['gear']:g}, "
            f"J_m = {dr['rotor_inertia']:g} kg·m², f_m = {dr['motor_damping']:g}, "
            f"k_a = k_b = {dr['torque_constant']:g}, R_a = {dr['resistance']:g} Ω, "
            f"L_a = {dr['inductance']:g} H; f_L = {d['load_damping']:g} N·m·s/rad"
        )
        lines.append(
            f"  gains: k_p = {g['kp']:.6g} {g['units']['kp']}, "
            f"k_v = {g['kv']:.6g} {g['units']['kv']}  ({g['rule']})"
        )
        if d["resonance"] is not None:
            res = d["resonance"]
            lines.append(
                f"  resonance ω_0 = {res['w0']:g} rad/s at J_0 = {res['J0']:g} kg·m²: "
                f"0 < k_p ≤ {res['kp_max']:.6g} {g['units']['kp']} keeps ω_n ≤ ω_r/2 with the two-inertia "
                f"ω_r (rotor J_m and load on the spring); the chapter's one-inertia "
                f"ω_r = ω_0 sqrt(J_0/J_eff) allows k_p ≤ {res['kp_max_chapter']:.6g}"
            )
        header = (
            f"  {'J_L':>8}{'J_eff':>11}{'T_m [s]':>10}{'ω_n':>9}{'ζ':>7}{'rise [s]':>10}{'settle [s]':>11}"
            f"{'OS [%]':>8}{'OS zero':>9}{'e_ssp':>11}"
        )
        extra = []
        if d["ramp"] is not None:
            header += f"{'e_ssv':>11}"
            extra.append("e_ssv")
        if d["resonance"] is not None:
            header += f"{'ω_r ch.':>9}{'ω_r 2-in.':>10}{'ω_n/ω_r':>9}"
            extra += ["w_r", "wn_over_wr"]
        header += f"{'ρ sampled':>11}"
        lines.append(header)
        for e in d["loads"]:
            row = (
                f"  {e['load_inertia']:>8.4g}{e['J_eff']:>11.5g}{e['T_m']:>10.4g}"
                f"{e['wn']:>9.4g}{e['zeta']:>7.3f}"
                f"{_f(e['step']['rise_time']):>10}{_f(e['step']['settling_time']):>11}"
                f"{_f(e['step']['overshoot'], '.2f'):>8}{_f(e['step_with_zero']['overshoot'], '.2f'):>9}"
                f"{e['e_ssp']:>11.4g}"
            )
            if "e_ssv" in extra:
                row += f"{e['e_ssv']:>11.4g}"
            if "w_r" in extra:
                row += f"{e['w_r']:>9.4g}{_f(e['w_r_two_inertia']):>10}{e['wn_over_wr']:>9.3f}"
            row += f"{e['sampled']['spectral_radius']:>11.6f}"
            lines.append(row)
        first = d["loads"][0]
        lines.append("  poles [rad/s] at J_L = " + f"{first['load_inertia']:g}: " + ", ".join(
            f"{re:.4g}{im:+.4g}j" if im else f"{re:.4g}" for re, im in first["poles"]
        ))  # fmt: skip
        if "elastic" in first:
            el = first["elastic"]
            lines.append(
                f"  elastic joint ({el['feedback']}-side measurement): the design's loop on the two-mass "
                f"plant has its mode at {el['mode_frequency']:.4g} rad/s with ζ = {el['mode_zeta']:.3f}; "
                f"stability margin (least ζ of its poles) {el['least_zeta']:.3f}"
            )
        if d["resonance"] is not None and d["disturbance_T_e"]:
            lines.append(
                f"  e_ssp bound 4 n T_e/(ω_0² J_0) = {first['e_ssp_bound']:.4g} rad "
                f"(T_e = {d['disturbance_T_e']:g} N·m)"
            )
        for note in d["notes"]:
            lines.append(f"  note: {note}")
    lines.append(
        "units: J [kg·m²], ω [rad/s], e [rad]; T_e: load torque at the motor shaft [N·m]; OS zero: overshoot "
        "with the PD zero; ρ: spectral radius of the sampled loop (< 1 stable)"
    )
    return "\n".join(lines)


def main(args: Any) -> int:
    """``trackctl gains``."""
    designs = [design_gains(r) for r in requests_from_args(args)]
    warnings = [f"joint {d['joint']}: {w}" for d in designs for w in d["warnings"]]
    if args.json:
        print(json.dumps({"joints": designs, "warnings": warnings}, indent=2))
    else:
        print(text_report(designs))
    for w in warnings:
        print(f"trackctl: warning: {w}", file=sys.stderr)
    return 0


def add_arguments(parser: Any) -> None:
    """The ``gains`` subcommand's flags."""
    parser.add_argument("scenario", nargs="?", type=Path, help="scenario YAML (optional; flags override it)")
    parser.add_argument(
        "--load-inertia", metavar="J_L", help="J_L [kg·m²]: 4, a list 2,4,8 or a range 2:8[:count]"
    )
    parser.add_argument("--load-damping", type=float, metavar="f_L", help="f_L [N·m·s/rad]")
    parser.add_argument("--gear", type=float, metavar="1/n", help="motor turns per joint turn")
    parser.add_argument("--rotor-inertia", type=float, metavar="J_m", help="J_m [kg·m²]")
    parser.add_argument("--torque-constant", type=float, metavar="k_a", help="k_a = k_b [N·m/A]")
    parser.add_argument("--resistance", type=float, metavar="R_a", help="R_a [Ω]")
    parser.add_argument("--motor-damping", type=float, metavar="f_m", help="f_m [N·m·s/rad]")
    parser.add_argument("--inductance", type=float, metavar="L_a", help="L_a [H] (third-order loop)")
    parser.add_argument("--mode", choices=("voltage", "torque"), help="drive mode (default voltage)")
    parser.add_argument("--wn", type=float, help="closed-loop ω_n [rad/s]")
    parser.add_argument("--zeta", type=float, help="damping ratio ζ (default 1, critical)")
    parser.add_argument("--kp", type=float, help="position gain k_p [V/rad] (torque mode N·m/rad)")
    parser.add_argument("--kv", type=float, help="velocity gain k_v [V·s/rad] (torque mode N·m·s/rad)")
    parser.add_argument(
        "--resonance", metavar="W0@J0", help="structural resonance ω_0 [rad/s] at J_0 [kg·m²]"
    )
    parser.add_argument(
        "--structural-zeta", type=float, metavar="ZETA_S",
        help="with --resonance: the spring's own damping ratio ζ_s; checks the design on the two-mass joint",
    )  # fmt: skip
    parser.add_argument(
        "--feedback", choices=("link", "motor"),
        help="the elastic loop's measurement: link angle (non-collocated, default, as trackctl's plant) "
        "or motor angle",
    )  # fmt: skip
    parser.add_argument(
        "--disturbance", type=float, metavar="T_e", help="constant load torque T_e at the motor shaft [N·m]"
    )
    parser.add_argument("--ramp", type=float, metavar="A", help="ramp rate A of θ_d = A t [rad/s]")
    parser.add_argument("--derivative", choices=("measurement", "error"), help="ė = −q̇ (default) or q̇_d − q̇")
    parser.add_argument("--control-period", type=float, help="controller period [s] (default 0.001)")
    parser.add_argument("--timestep", type=float, help="physics step [s] (default 0.0005)")
    parser.add_argument(
        "--integrator", choices=catalog.integrator_names(), help="MuJoCo integrator (default implicitfast)"
    )
    parser.add_argument("--delay", type=int, help="control delay [control periods]")
    parser.add_argument("--json", action="store_true", help="machine-readable output")


__all__ = ["GainsRequest", "add_arguments", "design_gains", "main", "requests_from_args", "text_report"]
