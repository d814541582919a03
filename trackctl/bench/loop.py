"""The control loop against raw MuJoCo stepping: ``trackctl bench`` / ``python -m trackctl.bench.loop``.

For each (robot, controller) case of the table, in one process and on the same compiled
model, each repeat measures (cases interleaved, so background load hits all alike):

(a) ``raw``: ``mj_step`` per physics step with constant controls (the drives' command that
    holds the arm against gravity at the start, or the engine controller's first setpoint);
(b) ``loop``: trackctl's whole loop per physics step with the controller updating every
    physics step (``control_period = timestep``), logging on, the time series assembled
    and the rerun file written at the end (:func:`trackctl.output.recording.write_recording`);

and, to split (b), the loop with logging off and with logging but no rerun file. Printed:
medians over the repeats with the interquartile range, the ratio b/a (per repeat, then
the median), the real-time factor of (b), and what logging and the rerun file add on top
of the bare loop. Once per robot, raw stepping with link-to-link contacts on and off.
``--json FILE`` writes every sample. Times are wall-clock (``time.perf_counter``); the bare
loop is measured right after (a), so that the two of a pair see the same load.

On a shared machine the wall clock also counts the time other processes hold the CPU. So (a)
and the bare loop are also timed in CPU time of this thread (``time.thread_time``: neither of
them starts a thread): ``bare/a CPU`` is the ratio without the time slices lost to other
processes (it still counts what they do to the caches and a shared core).
"""

from __future__ import annotations

import argparse
import gc
import json
import math
import os
import platform
import statistics
import sys
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

# MuJoCo, NumPy and the simulator are imported where they are used: `trackctl bench --help` (and every
# other command's parser, which declares this one's options) must not pay for them.
if TYPE_CHECKING:
    import numpy as np

    from trackctl.sim.robot import Robot

TIMESTEP = 0.0005  # [s] physics step of every case (the shipped arm scenarios' step)
ROBOTS = ("ur5", "panda")
CONTROLLERS = ("pd", "pd_gravity", "computed_torque", "cartesian_decoupled")  # the default table
OPTIONAL = ("pid",)  # on request (--controllers)
DEFAULT_STEPS = 6000  # 3 s simulated: the shipped arm scenarios' length
DEFAULT_REPEATS = 7
QUICK_REPEATS = 3  # ``--quick``: the same runs, fewer rounds (the spread gets wider, the numbers stay)

# joint trajectories (quintic through waypoints) for the joint-space controllers
_WAYPOINTS: Mapping[str, tuple[list[Any], list[float]]] = {
    "ur5": (
        ["home", [0.6, -1.2, 1.2, -1.9, -1.3, 0.5], [-0.4, -1.8, 1.9, -1.2, -1.8, -0.3]],
        [0.0, 1.3, 2.6],
    ),
    "panda": (
        ["home", [0.4, -0.5, 0.3, -2.0, 0.3, 1.9, 0.4], [-0.3, -1.0, -0.2, -2.6, -0.3, 1.3, 1.1]],
        [0.0, 1.3, 2.6],
    ),
}
# Cartesian cases: the shipped scenarios (torque drives)
_CARTESIAN = {"ur5": "ur5_circle_cartesian_decoupled", "panda": "panda_line_cartesian_decoupled"}
# (label, controller type, parameters) of the joint-space cases
_JOINT_CASES: tuple[tuple[str, str, dict[str, Any]], ...] = (
    ("pd", "pd", {"wn": 30.0, "zeta": 1.0}),
    ("pd engine", "pd", {"wn": 30.0, "zeta": 1.0, "engine": True}),
    ("pd_gravity", "pd_gravity", {"wn": 30.0, "zeta": 1.0}),
    ("pd_gravity gravity:engine", "pd_gravity", {"wn": 30.0, "zeta": 1.0, "gravity": "engine"}),
    ("pd_gravity engine", "pd_gravity", {"wn": 30.0, "zeta": 1.0, "engine": True, "gravity": "engine"}),
    ("computed_torque", "computed_torque", {"wn": 30.0, "zeta": 1.0}),
    ("pid", "pid", {"wn": 30.0, "zeta": 1.0, "integral_time": 0.1}),
    ("pid engine", "pid", {"wn": 30.0, "zeta": 1.0, "integral_time": 0.1, "engine": True}),
)


@dataclass(frozen=True)
class Case:
    """One row of the table: a robot, a controller (with its options) and the scenario mapping."""

    robot: str
    label: str
    controller: str
    scenario: Mapping[str, Any]


def cases(robots: Sequence[str], controllers: Sequence[str], steps: int) -> list[Case]:
    """The benchmark table for ``robots`` × ``controllers`` (controller types), ``steps`` physics steps."""
    from trackctl.scenario.schema import load_scenario

    duration = steps * TIMESTEP
    sim = {"timestep": TIMESTEP, "control_period": TIMESTEP, "duration": duration}
    out: list[Case] = []
    for robot in robots:
        if robot not in _WAYPOINTS:
            raise ValueError(f"unknown robot {robot!r}; expected one of {', '.join(_WAYPOINTS)}")
        waypoints, times = _WAYPOINTS[robot]
        trajectory = {"type": "quintic", "waypoints": waypoints, "times": times}
        for label, kind, params in _JOINT_CASES:
            if kind in controllers:
                scenario = {
                    "name": f"bench_{robot}_{label.replace(' ', '_').replace(':', '_')}",
                    "robot": {"model": robot},
                    "sim": sim,
                    "trajectory": trajectory,
                    "controller": {"type": kind, **params},
                }
                out.append(Case(robot, label, kind, scenario))
        if "cartesian_decoupled" in controllers:
            loaded = load_scenario(_CARTESIAN[robot]).to_mapping()
            loaded["sim"] = {**loaded["sim"], **sim}
            loaded.pop("expect", None)
            out.append(Case(robot, "cartesian_decoupled", "cartesian_decoupled", loaded))
    unknown = set(controllers) - set(CONTROLLERS) - set(OPTIONAL)
    if unknown:
        raise ValueError(
            f"unknown controller(s) {sorted(unknown)}; expected some of {', '.join(CONTROLLERS)}"
        )
    return out


# ---------------------------------------------------------------- measuring


@dataclass
class Samples:
    """Per-repeat measurements of one case [s per physics step] and the ratio b/a per repeat."""

    raw: list[float] = field(default_factory=list)
    loop: list[float] = field(default_factory=list)  # (b): logging on, rerun file written
    bare: list[float] = field(default_factory=list)  # the loop with logging off
    logged: list[float] = field(default_factory=list)  # logging on, no rerun file
    raw_cpu: list[float] = field(default_factory=list)  # (a) in CPU time of this thread
    bare_cpu: list[float] = field(default_factory=list)  # the bare loop in CPU time of this thread
    diverged: bool = False

    def ratios(self) -> list[float]:
        """(b)/(a) per repeat."""
        return [b / a for a, b in zip(self.raw, self.loop, strict=True)]

    def bare_ratios(self) -> list[float]:
        """The loop with logging off over (a), per repeat."""
        return [b / a for a, b in zip(self.raw, self.bare, strict=True)]

    def bare_cpu_ratios(self) -> list[float]:
        """The same in CPU time of this thread, per repeat."""
        return [b / a for a, b in zip(self.raw_cpu, self.bare_cpu, strict=True)]


def summary(values: Sequence[float]) -> dict[str, float]:
    """Median, quartiles, min and max of ``values``."""
    data = sorted(values)
    if len(data) >= 2:
        q1, _, q3 = statistics.quantiles(data, n=4, method="inclusive")
    else:
        q1 = q3 = data[0]
    return {"median": statistics.median(data), "q1": q1, "q3": q3, "min": data[0], "max": data[-1]}


class Bench:
    """One case, built once: the compiled robot, the simulation and the constant control."""

    def __init__(self, case: Case, out_dir: Path) -> None:
        from trackctl.run import build_simulation
        from trackctl.scenario.schema import load_scenario

        scenario = load_scenario(case.scenario)
        self.case = case
        self.scenario = scenario
        self.sim = build_simulation(scenario)
        self.robot: Robot = self.sim.robot
        self.controller = self.sim.controller
        self.q0 = scenario.trajectory.initial()
        self.steps = self.sim.n_ticks * self.sim.substeps
        self.path = out_dir / f"{scenario.name}.rrd"
        self.hold = self._hold_ctrl()
        self.cpu = 0.0  # [s per physics step] CPU time of this thread in the last raw() or loop()

    def _hold_ctrl(self) -> np.ndarray:
        """The constant ``ctrl`` of the raw run: an engine law's first row, or the command that holds
        the arm at rest against gravity at its initial configuration (CommandMap: τ → ctrl)."""
        import mujoco
        import numpy as np

        from trackctl.controller import EngineTable

        m, robot = self.robot.model, self.robot
        self.sim.reset()
        law = self.sim.bind().law
        if isinstance(law, EngineTable):
            return np.array(law.ctrl[0])
        d = mujoco.MjData(m)
        d.qpos[robot.qpos_adr] = self.q0
        mujoco.mj_forward(m, d)
        gravity = np.zeros(m.nv) if m.ngravcomp else d.qfrc_bias  # at rest: the bias is gravity
        commands = self.sim.commands
        ctrl = np.zeros(m.nu)
        tau = gravity[robot.dof_adr]
        ctrl[m.actuator_ctrladr[robot.actuator_ids]] = commands.to_ctrl * commands.torque_gain * tau
        return ctrl

    def raw(self) -> float:
        """(a): seconds per ``mj_step`` with constant controls, on a fresh data at the initial state."""
        import mujoco

        m = self.robot.model
        d = mujoco.MjData(m)
        d.qpos[self.robot.qpos_adr] = self.q0
        mujoco.mj_forward(m, d)
        d.ctrl[:] = self.hold
        step = mujoco.mj_step
        n = self.steps
        cpu, start = time.thread_time(), time.perf_counter()
        for _ in range(n):
            step(m, d)
        wall = (time.perf_counter() - start) / n
        self.cpu = (time.thread_time() - cpu) / n
        return wall

    def loop(self, *, log: bool = True, rerun: bool = True) -> tuple[float, bool]:
        """Seconds per physics step of the loop (and the columns, rerun file), and whether it diverged."""
        from trackctl.output.metrics import timeseries_columns
        from trackctl.output.recording import write_recording

        sim, robot = self.sim, self.robot
        cpu, start = time.thread_time(), time.perf_counter()
        outcome = sim.run(log=log)
        if log:
            columns = timeseries_columns(outcome.log, robot.joint_names)
            if rerun:
                write_recording(
                    self.path, recording_name=f"trackctl/{self.scenario.name}", model=robot.model,
                    times=columns["time"], columns={k: v for k, v in columns.items() if k != "time"},
                    joint_names=robot.joint_names, qpos=outcome.log.qpos,
                    body_poses=(outcome.log.body_xpos, outcome.log.body_xquat)
                    if outcome.log.body_xpos is not None and outcome.log.body_xquat is not None
                    else None,
                )  # fmt: skip
        self.cpu = (time.thread_time() - cpu) / self.steps  # this thread only (rerun encodes on its own)
        return (time.perf_counter() - start) / self.steps, outcome.diverged


def measure(
    benches: Sequence[Bench], repeats: int, report: Callable[[str], None] | None = None
) -> list[Samples]:
    """``repeats`` rounds over every case: raw, bare loop (right after raw: the pair sees the same load),
    loop (b), loop without rerun."""
    samples = [Samples() for _ in benches]
    for bench in benches:  # warm-up: first-call costs (imports, rerun start-up) out of the samples
        bench.raw()
        bench.loop()
    for r in range(repeats):
        for bench, s in zip(benches, samples, strict=True):
            gc.collect()
            s.raw.append(bench.raw())
            s.raw_cpu.append(bench.cpu)
            gc.collect()
            s.bare.append(bench.loop(log=False)[0])
            s.bare_cpu.append(bench.cpu)
            gc.collect()
            b, diverged = bench.loop()
            s.loop.append(b)
            s.diverged |= diverged
            gc.collect()
            s.logged.append(bench.loop(rerun=False)[0])
            if report is not None:
                line = f"  repeat {r + 1}/{repeats}: {bench.case.robot:<6} {bench.case.label:<26} "
                report(line + f"raw {1e6 * s.raw[-1]:7.2f} µs  loop {1e6 * b:7.2f} µs  ×{b / s.raw[-1]:.2f}")
    return samples


def contacts(robots: Sequence[str], steps: int, repeats: int) -> list[dict[str, Any]]:
    """Raw ``mj_step`` with link-to-link contacts off (trackctl's default) and on, per robot."""
    import mujoco

    out = []
    for robot in robots:
        waypoints, times = _WAYPOINTS[robot]
        timings: dict[bool, list[float]] = {False: [], True: []}
        flags: dict[bool, int] = {}
        ncon: dict[bool, int] = {}
        benches = {}
        for on in (False, True):
            scenario = {
                "robot": {"model": robot, "contacts": on},
                "sim": {"timestep": TIMESTEP, "control_period": TIMESTEP, "duration": steps * TIMESTEP},
                "trajectory": {"type": "quintic", "waypoints": waypoints, "times": times},
                "controller": {"type": "pd", "wn": 30.0, "zeta": 1.0},
            }
            case = Case(robot, f"contacts {'on' if on else 'off'}", "pd", scenario)
            with tempfile.TemporaryDirectory() as tmp:
                benches[on] = Bench(case, Path(tmp))
            m = benches[on].robot.model
            flags[on] = int(m.opt.disableflags) & int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
            outcome = benches[on].sim.run()
            ncon[on] = int(benches[on].sim.data.ncon)
            del outcome
        for _ in range(repeats):
            for on in (False, True):
                gc.collect()
                timings[on].append(benches[on].raw())
        off, on_ = summary(timings[False]), summary(timings[True])
        out.append({
            "robot": robot,
            "contact_disabled_flag": {"off": bool(flags[False]), "on": bool(flags[True])},
            "contacts_at_end": {"off": ncon[False], "on": ncon[True]},
            "raw_off_s": off, "raw_on_s": on_,
            "ratio_on_off": statistics.median(
                [b / a for a, b in zip(timings[False], timings[True], strict=True)]
            ),
            "samples_off_s": timings[False], "samples_on_s": timings[True],
        })  # fmt: skip
    return out


LIVE_STEPS_FACTOR = 10  # a live view streams every 0.1 s of wall time: a run long enough to stream


def live(robots: Sequence[str], steps: int, repeats: int) -> list[dict[str, Any]]:
    """The loop (logging on, pd) alone and with a live view streaming it (``trackctl run --view``; here
    to an in-memory sink, so no viewer process competes for the CPU), per robot, on a run
    :data:`LIVE_STEPS_FACTOR` times the table's (a 3 s run is over before the first send): what
    watching costs the loop. Repeats alternate the two; medians."""
    from trackctl.output.live import LiveSpec, LiveView

    out = []
    for robot in robots:
        [case] = [c for c in cases([robot], ["pd"], steps * LIVE_STEPS_FACTOR) if c.label == "pd"]
        with tempfile.TemporaryDirectory() as tmp:
            bench = Bench(case, Path(tmp))
        sim = bench.sim
        plain, watched, sends = [], [], []
        sim.run()  # warm-up
        for _ in range(repeats):
            gc.collect()
            start = time.perf_counter()
            sim.run()
            plain.append(time.perf_counter() - start)
            view = LiveView(sim, case.scenario["name"], LiveSpec("memory"))
            view.open()
            gc.collect()
            start = time.perf_counter()
            sim.run(watch=view.watch)
            watched.append(time.perf_counter() - start)
            sends.append(view.sends)
            view.close()
        ratios = [b / a for a, b in zip(plain, watched, strict=True)]
        out.append({
            "robot": robot, "steps": bench.steps, "loop_s": summary(plain), "live_s": summary(watched),
            "slowdown": summary([r - 1.0 for r in ratios]), "sends": statistics.median(sends),
            "samples_loop_s": plain, "samples_live_s": watched,
        })  # fmt: skip
    return out


def live_table(rows: Sequence[Mapping[str, Any]]) -> str:
    """The live view's cost as a Markdown table."""
    head = "| robot | physics steps | loop [ms] | loop + live view [ms] | slowdown | sends per run |"
    lines = [head, "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(
            f"| {r['robot']} | {r['steps']} | {_fmt(r['loop_s'], 1e3, 1)} | {_fmt(r['live_s'], 1e3, 1)} | "
            f"{overhead(r['slowdown'])} | {r['sends']:.0f} |"
        )
    return "\n".join(lines)


# ---------------------------------------------------------------- reporting


def cpu_model() -> str:
    """``model name`` from /proc/cpuinfo (or the platform's processor string)."""
    try:
        for line in Path("/proc/cpuinfo").read_text(encoding="utf-8").splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def machine() -> dict[str, Any]:
    """CPUs, model, load and versions."""
    import mujoco
    import numpy as np

    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    try:
        load = Path("/proc/loadavg").read_text(encoding="utf-8").split()[0]
    except OSError:
        load = "?"
    return {
        "nproc": cpus, "cpu": cpu_model(), "python": platform.python_version(),
        "mujoco": mujoco.__version__, "numpy": np.__version__, "loadavg_1min": load,
    }  # fmt: skip


def _fmt(values: dict[str, float], scale: float = 1e6, digits: int = 2) -> str:
    median, q1, q3 = (scale * values[k] for k in ("median", "q1", "q3"))
    return f"{median:.{digits}f} ({q1:.{digits}f}–{q3:.{digits}f})"


def results(benches: Sequence[Bench], samples: Sequence[Samples]) -> list[dict[str, Any]]:
    """Per case: summaries [s per step], ratio b/a, real-time factor, logging and rerun shares."""
    out = []
    for bench, s in zip(benches, samples, strict=True):
        bare = [max(v, 1e-15) for v in s.bare]
        out.append({
            "robot": bench.case.robot, "controller": bench.case.controller, "label": bench.case.label,
            "steps": bench.steps, "nu": int(bench.robot.model.nu), "diverged": s.diverged,
            "raw_s": summary(s.raw), "loop_s": summary(s.loop), "bare_s": summary(s.bare),
            "logged_s": summary(s.logged), "ratio": summary(s.ratios()),
            "bare_ratio": summary(s.bare_ratios()), "bare_cpu_ratio": summary(s.bare_cpu_ratios()),
            "real_time_factor": summary([TIMESTEP / v for v in s.loop]),
            "logging_share": summary([lg / b - 1.0 for lg, b in zip(s.logged, bare, strict=True)]),
            "rerun_share": summary([(lp - lg) / b for lp, lg, b in zip(s.loop, s.logged, bare, strict=True)]),
            "logging_and_rerun_share": summary([lp / b - 1.0 for lp, b in zip(s.loop, bare, strict=True)]),
            "samples": {"raw_s": s.raw, "loop_s": s.loop, "bare_s": s.bare, "logged_s": s.logged,
                        "raw_cpu_s": s.raw_cpu, "bare_cpu_s": s.bare_cpu},
        })  # fmt: skip
    return out


def noise(summary_: Mapping[str, float], repeats: int) -> float | None:
    """Half the interquartile range relative to the median: how far apart two repeats typically are
    (None: fewer than 3 repeats, or no positive median, tell nothing)."""
    median = summary_["median"]
    if repeats < 3 or median <= 0:
        return None
    return 0.5 * (summary_["q3"] - summary_["q1"]) / median


def overhead(share: Mapping[str, float]) -> str:
    """A share of added time (+ logging, + rerun file): the median with its spread, never negative (a
    negative median is a cost below the noise: ≈ 0)."""
    median, spread = share["median"], 0.5 * (share["q3"] - share["q1"])
    shown = f"+{100 * median:.1f} %" if median >= 0 else "≈ 0 %"
    return f"{shown} (±{100 * spread:.1f})"


def _row_noise(row: Mapping[str, Any]) -> float | None:
    return noise(row["ratio"], len(row["samples"]["raw_s"]))


def noise_note(rows: Sequence[Mapping[str, Any]]) -> str:
    """One line: the median noise of the ratios and what it means for comparing two runs."""
    values = sorted(v for v in (_row_noise(r) for r in rows) if v is not None)
    if not values:
        return "noise: not measured (it takes 3 repeats or more)"
    typical = statistics.median(values)
    return (
        f"noise: ±{100 * typical:.1f} % on the ratios (median over the cases, {values[0] * 100:.1f}–"
        f"{values[-1] * 100:.1f} %); two benches differ only where they differ by more, and a shared "
        "machine varies more between runs than within one"
    )


def table(rows: Sequence[Mapping[str, Any]]) -> str:
    """The results as a Markdown table: medians (interquartile range), the ratio's noise, the bare loop
    over (a) on the wall clock and in CPU time of this thread, the shares added by logging and by the
    rerun file (median ± half the interquartile range)."""
    head = [
        "robot", "controller", "raw step [µs]", "loop step [µs]", "ratio b/a", "noise", "real-time ×",
        "bare loop [µs]", "bare/a", "bare/a CPU", "+ logging", "+ rerun file",
    ]  # fmt: skip
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        flag = " (diverged)" if r["diverged"] else ""
        ratio = r["ratio"]
        lines.append(
            "| " + " | ".join([
                r["robot"], r["label"] + flag, _fmt(r["raw_s"]), _fmt(r["loop_s"]),
                f"{ratio['median']:.2f} ({ratio['q1']:.2f}–{ratio['q3']:.2f})",
                "n/a" if (n := _row_noise(r)) is None else f"±{100 * n:.1f} %",
                f"{r['real_time_factor']['median']:.0f}", _fmt(r["bare_s"]),
                f"{r['bare_ratio']['median']:.2f}", f"{r['bare_cpu_ratio']['median']:.2f}",
                overhead(r["logging_share"]), overhead(r["rerun_share"]),
            ]) + " |"
        )  # fmt: skip
    return "\n".join(lines)


def contacts_table(rows: Sequence[Mapping[str, Any]]) -> str:
    """Contacts on/off as a Markdown table."""
    lines = [
        "| robot | raw step, contacts off [µs] | contacts on [µs] | on/off | contacts at the end (off/on) |",
        "|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['robot']} | {_fmt(r['raw_off_s'])} | {_fmt(r['raw_on_s'])} | {r['ratio_on_off']:.2f} | "
            f"{r['contacts_at_end']['off']}/{r['contacts_at_end']['on']} |"
        )
    return "\n".join(lines)


def _names(text: str, allowed: Sequence[str], option: str, parser: argparse.ArgumentParser) -> list[str]:
    names = [n.strip() for n in text.split(",") if n.strip()]
    bad = [n for n in names if n not in allowed]
    if bad or not names:
        parser.error(f"{option}: expected a comma-separated subset of {','.join(allowed)}, got {text!r}")
    return names


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``trackctl bench`` (shared with ``python -m trackctl.bench.loop``)."""
    parser.add_argument("--repeats", type=int, help=f"rounds over every case (default {DEFAULT_REPEATS})")
    parser.add_argument("--steps", type=int, help=f"physics steps per run (default {DEFAULT_STEPS})")
    parser.add_argument(
        "--robots", default=",".join(ROBOTS), help=f"comma-separated (default {','.join(ROBOTS)})"
    )
    parser.add_argument(
        "--controllers",
        default=",".join(CONTROLLERS),
        help=f"comma-separated controller types (default {','.join(CONTROLLERS)}; also {','.join(OPTIONAL)})",
    )
    parser.add_argument("--quick", action="store_true",
                        help=f"the same quantities with {QUICK_REPEATS} repeats instead of {DEFAULT_REPEATS} "
                             "(noisier, never different in kind)")  # fmt: skip
    parser.add_argument("--no-contacts", action="store_true", help="skip the contacts on/off comparison")
    parser.add_argument(
        "--no-live", action="store_true", help="skip the live-view cost (trackctl run --view)"
    )
    parser.add_argument("--json", type=Path, metavar="FILE", help="also write every sample as JSON")
    parser.add_argument("--quiet", action="store_true", help="no per-repeat progress lines")
    parser.add_argument(
        "--end-to-end",
        action="store_true",
        help="instead: trackctl run against a hand-written script (trackctl.bench.endtoend)",
    )
    parser.add_argument(
        "--targets",
        action="store_true",
        help="instead: every figure of the performance issue against its target, in one run "
        "(trackctl.bench.targets, ~4 min; --quick ~1.5 min)",
    )


def settings(args: argparse.Namespace) -> tuple[int, int]:
    """(physics steps per run, repeats): ``--quick`` keeps the runs (a shorter run would measure the
    fixed cost of a run, not the loop) and takes fewer repeats."""
    steps = args.steps or DEFAULT_STEPS
    repeats = args.repeats or (QUICK_REPEATS if args.quick else DEFAULT_REPEATS)
    return steps, repeats


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Run the benchmark for parsed ``args``; print the tables; return the exit code."""
    steps, repeats = settings(args)
    if steps < 10 or repeats < 1:
        parser.error("needs --steps >= 10 and --repeats >= 1")
    robots = _names(args.robots, ROBOTS, "--robots", parser)
    controllers = _names(args.controllers, CONTROLLERS + OPTIONAL, "--controllers", parser)
    info = machine()
    print(f"machine: nproc {info['nproc']}, {info['cpu']}, Python {info['python']}, MuJoCo {info['mujoco']}, "
          f"NumPy {info['numpy']}, load {info['loadavg_1min']}")  # fmt: skip
    print(f"{steps} physics steps of {TIMESTEP * 1e3:g} ms per run, controller every step, "
          f"{repeats} repeats{' (--quick)' if args.quick else ''}; medians (interquartile range); "
          "noise: half the interquartile range of the ratio b/a, relative to its median\n")  # fmt: skip
    report = None if args.quiet else (lambda line: print(line, file=sys.stderr))
    with tempfile.TemporaryDirectory(prefix="trackctl-bench-") as tmp:
        benches = [Bench(case, Path(tmp)) for case in cases(robots, controllers, steps)]
        samples = measure(benches, repeats, report)
        rows = results(benches, samples)
    print(table(rows))
    print("\n" + noise_note(rows))
    contact_rows: list[dict[str, Any]] = []
    if not args.no_contacts:
        contact_rows = contacts(robots, steps, repeats)
        print("\nlink-to-link contacts (raw mj_step; trackctl's default is off):\n")
        print(contacts_table(contact_rows))
    live_rows: list[dict[str, Any]] = []
    if not args.no_live:
        live_rows = live(robots, steps, repeats)
        print("\nthe loop watched live (trackctl run --view; streamed to memory, pd, logging on):\n")
        print(live_table(live_rows))
    info["loadavg_1min_after"] = machine()["loadavg_1min"]
    if args.json is not None:
        payload = {"machine": info, "timestep_s": TIMESTEP, "steps": steps, "repeats": repeats,
                   "cases": rows, "contacts": contact_rows, "live": live_rows}  # fmt: skip
        args.json.write_text(json.dumps(payload, indent=2, allow_nan=True) + "\n", encoding="utf-8")
        print(f"\nwrote {args.json}")
    sane = all(
        math.isfinite(r[key]["median"]) and r[key]["median"] > 0 for r in rows for key in ("raw_s", "loop_s")
    )
    return 0 if sane else 1


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``python -m trackctl.bench.loop``."""
    parser = argparse.ArgumentParser(prog="python -m trackctl.bench.loop", description=__doc__.split("\n")[0])
    add_arguments(parser)
    return run(parser.parse_args(argv), parser)


if __name__ == "__main__":
    sys.exit(main())
