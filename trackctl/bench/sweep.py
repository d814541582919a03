"""Sweep benchmark: ``python -m trackctl.bench.sweep [--command-repeats N] [--repeats R] ...``.

Two parts, one run:

1. **The whole command** as a user runs it: ``trackctl sweep single_joint_gains --quiet`` (the shipped
   sweep: 24 cases, results.parquet and four plots) with ``--workers 1`` and ``--workers 2``, each a
   fresh process (interpreter start, imports, fork server, validation, pilot, cases, results, plots),
   ``--command-repeats`` times, interleaved (1, 2, then 2, 1, ...). Its wall time is measured from
   outside; the sweep's own :attr:`~trackctl.sweep.runner.SweepResult.timings` say how long its
   case execution took (first case started to last row received). Between the sweeps, the
   machine's own parallel limit for this work: one raw ``mj_step`` loop of the sweep's model alone,
   then two at once in two processes (started together, after their imports); the ratio of their
   throughput (ideally 2) is what two workers can reach here. Printed: the whole command's speed-up
   2 vs 1 workers (target >= 1.6), the case execution's, the host limit and the case execution's
   speed-up over that limit (target >= 0.9).
2. **Scaling** (``--no-scaling`` skips it): one sweep (default: the UR5 quintic scenario, 3 s
   simulated per case, 64 cases over controller.wn × controller.zeta) run in this process with the
   local pool at 1 and 2 workers and on a local Ray with 2 CPUs, ``--repeats`` times each
   (interleaved). Each time is a whole :func:`trackctl.sweep.runner.run_sweep` call (validation,
   pilot, worker start-up, results file; no plots); each pool run starts its fork server anew, as a
   ``trackctl sweep`` command does. Ray is started before each of its runs, left to settle until the
   machine is idle, and stopped after the run; its start-up time is reported on its own line.
   Prints the medians, the speed-up of 2 workers over 1 (target >= 1.8x) and Ray against the
   2-worker pool (target within 15 %), and checks that all three give the same result rows (wall
   times aside). Per run it also reports the CPU time used by anything else on the machine
   (``other CPU``): on a shared or virtual machine, runs with a large value are not comparable.

The module imports only the standard library at its top (``trackctl bench --targets`` imports it
for its targets); the child processes of part 1 are :mod:`trackctl.bench.children`, which must not
cost the measured command anything extra.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

#: The shipped sweep that part 1 runs, and the targets of issue 16.
SHIPPED_SWEEP = "single_joint_gains"
COMMAND_TARGET = 1.6  # whole command, 2 workers over 1
LIMIT_TARGET = 0.9  # case execution's speed-up over the host's parallel limit


def machine() -> str:
    """One line: CPUs, model, Python, MuJoCo and Ray versions."""
    import mujoco

    from trackctl.bench.loop import cpu_model

    try:
        import ray

        ray_version = ray.__version__
    except ImportError:
        ray_version = "not installed"
    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return (
        f"nproc {cpus}, {cpu_model()}, Python {platform.python_version()}, "
        f"MuJoCo {mujoco.__version__}, Ray {ray_version}"
    )


def sweep_spec(scenario: str, cases: int, duration: float) -> dict[str, Any]:
    """``cases`` cases (a wn × zeta grid, 4 zeta values) of ``duration`` simulated seconds."""
    n_wn = max(1, -(-cases // 4))
    wn = [15.0 + 2.5 * i for i in range(n_wn)]
    return {
        "name": "bench",
        "base": scenario,
        "overrides": {"sim.duration": duration, "output.rerun": False},
        "grid": {"controller.wn": wn, "controller.zeta": [0.7, 0.85, 1.0, 1.2]},
    }


def _cpu_seconds() -> tuple[float, float]:
    """(busy CPU seconds of the machine incl. steal, CPU seconds of this process and its reaped children)."""
    try:
        fields = [
            int(x) for x in Path("/proc/stat").read_text(encoding="utf-8").split("\n", 1)[0].split()[1:]
        ]
    except (OSError, ValueError):
        return 0.0, 0.0
    user, nice, system, _idle, _iowait, irq, softirq, steal = (fields + [0] * 8)[:8]
    hz = os.sysconf("SC_CLK_TCK")
    t = os.times()
    return (
        user + nice + system + irq + softirq + steal
    ) / hz, t.user + t.system + t.children_user + t.children_system


def _others() -> dict[int, float]:
    """CPU seconds so far of every process on the machine that is neither this one nor a descendant of
    it (``/proc/<pid>/stat``): what else runs here, for :func:`_other_cpu`."""
    hz = os.sysconf("SC_CLK_TCK")
    stats: dict[int, tuple[int, float]] = {}  # pid -> (parent, CPU seconds)
    for entry in Path("/proc").iterdir() if Path("/proc/self/stat").exists() else ():
        if not entry.name.isdigit():
            continue
        try:
            text = (entry / "stat").read_text(encoding="utf-8")
        except OSError:
            continue
        fields = text.rsplit(")", 1)[-1].split()  # after "pid (name)": state ppid ... utime stime
        stats[int(entry.name)] = (int(fields[1]), (int(fields[11]) + int(fields[12])) / hz)
    mine = {os.getpid()}
    grew = True
    while grew:  # descendants, by parent
        found = {pid for pid, (parent, _cpu) in stats.items() if parent in mine} - mine
        grew, mine = bool(found), mine | found
    return {pid: cpu for pid, (_parent, cpu) in stats.items() if pid not in mine}


def _other_cpu(before: dict[int, float], after: dict[int, float]) -> float:
    """CPU seconds used between two :func:`_others` by the other processes alive at both."""
    return sum(max(0.0, after[pid] - before[pid]) for pid in before.keys() & after.keys())


def _stop_fork_server() -> None:
    """Stop this process's multiprocessing fork server, if one runs (the next pool starts it anew)."""
    from multiprocessing import forkserver

    stop = getattr(getattr(forkserver, "_forkserver", None), "_stop", None)  # private, CPython ≥ 3.8
    if callable(stop):
        stop()


def _settle(limit_s: float = 15.0) -> None:
    """Wait until the machine is idle (a just-started Ray keeps warming up for a few seconds)."""
    end = time.perf_counter() + limit_s
    while time.perf_counter() < end:
        busy0, _ = _cpu_seconds()
        time.sleep(0.5)
        busy1, _ = _cpu_seconds()
        if busy1 - busy0 < 0.05:  # < 10 % of one CPU over the last half second
            return


def loadavg() -> str:
    """The 1-minute load average (``?`` where /proc has none)."""
    try:
        return Path("/proc/loadavg").read_text(encoding="utf-8").split()[0]
    except OSError:
        return "?"


def _physics(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    from trackctl.sweep.spec import TIMING_COLUMNS

    return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in rows]


# ---------------------------------------------------------------- part 1: the whole command


_CLI_CHILD = "import sys; from trackctl.bench.children import cli_child; sys.exit(cli_child(sys.argv[1:]))"
_RAW_CHILD = "import sys; from trackctl.bench.children import raw_child; raw_child(sys.argv[1:])"


def run_command(sweep: str, workers: int, out: Path) -> dict[str, Any]:
    """One ``trackctl sweep SWEEP --workers N --quiet --out OUT`` in a fresh process: its wall time (from
    outside: interpreter start to exit) and the sweep's own timings."""
    timings = out.with_suffix(".json")
    argv = [sys.executable, "-c", _CLI_CHILD, str(timings), "sweep", sweep, "--workers", str(workers),
            "--quiet", "--out", str(out)]  # fmt: skip
    others = _others()
    start = time.perf_counter()
    proc = subprocess.run(argv, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - start
    other = _other_cpu(others, _others())
    if proc.returncode != 0:
        raise RuntimeError(f"trackctl sweep {sweep} --workers {workers} failed:\n{proc.stderr}")
    found: dict[str, Any] = json.loads(timings.read_text(encoding="utf-8"))
    found["wall_s"] = wall
    found["other_cpu_s"] = other  # what other processes used meanwhile: > ~10 % of the wall time, disturbed
    found["stderr"] = proc.stderr.strip()
    return found


def raw_loops(n: int, seconds: float, sweep: str) -> list[float]:
    """``n`` raw ``mj_step`` loops of ``sweep``'s model at once, one process each (started together once
    all are ready): the steps per second of each."""
    from trackctl.environment import missing_defaults

    env = {**os.environ, **missing_defaults()}  # one BLAS thread, no GL: as a sweep's workers
    argv = [sys.executable, "-c", _RAW_CHILD, str(seconds), sweep]
    procs = [
        subprocess.Popen(argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env)
        for _ in range(n)
    ]
    try:
        for proc in procs:
            assert proc.stdout is not None
            if proc.stdout.readline().strip() != "ready":
                raise RuntimeError("a raw mj_step loop did not start")
        for proc in procs:
            assert proc.stdin is not None
            proc.stdin.write("go\n")
            proc.stdin.flush()
        rates = []
        for proc in procs:
            assert proc.stdout is not None
            rates.append(float(proc.stdout.readline()))
        return rates
    finally:
        for proc in procs:
            proc.wait(timeout=60)


def _median(values: Sequence[float]) -> float:
    return statistics.median(values) if values else float("nan")


@dataclass
class CommandRuns:
    """Part 1's samples: per worker count, each command's wall time and the sweep's timings (one dict
    per repeat, :func:`run_command`); per repeat, the raw loop's steps per second alone and of each of
    two at once, and the other processes' CPU time during the raw loops."""

    sweep: str
    runs: dict[int, list[dict[str, Any]]] = field(default_factory=lambda: {1: [], 2: []})
    alone: list[float] = field(default_factory=list)
    pairs: list[list[float]] = field(default_factory=list)
    raw_other: list[float] = field(default_factory=list)

    @property
    def limits(self) -> list[float]:
        """The host's parallel limit per repeat: two raw loops' throughput over one's."""
        return [sum(p) / a for p, a in zip(self.pairs, self.alone, strict=True)]

    def quiet(self, raw_seconds: float) -> list[int]:
        """The repeats in which nothing else took more than 10 % of one CPU (commands and raw loops)."""
        return [i for i in range(len(self.alone))
                if all(self.runs[w][i]["other_cpu_s"] <= 0.1 * self.runs[w][i]["wall_s"] for w in self.runs)
                and self.raw_other[i] <= 0.1 * 4 * raw_seconds]  # fmt: skip


@dataclass(frozen=True)
class Speedups:
    """Part 1's figures over some repeats (medians)."""

    command: float  # whole command, 2 workers over 1 (target >= COMMAND_TARGET)
    cases: float  # case execution, 2 workers over 1
    limit: float  # two raw mj_step loops over one
    fixed: dict[int, float]  # [s] wall time - case execution, per worker count

    @property
    def share(self) -> float:
        """Case execution's speed-up over the host limit (target >= LIMIT_TARGET)."""
        return self.cases / self.limit


def measure_command(sweep: str, repeats: int, raw_seconds: float, settle: float,
                    report: bool = True) -> CommandRuns:  # fmt: skip
    """Part 1's measurements (module docstring): ``repeats`` interleaved runs of the whole command at 1
    and 2 workers, each repeat followed by the raw loops alone and two at once."""
    found = CommandRuns(sweep)
    with tempfile.TemporaryDirectory(prefix="trackctl-bench-") as tmp:
        for repeat in range(repeats):
            _settle(settle)  # each repeat starts on an idle machine (or after ``settle`` s of waiting)
            order = (1, 2) if repeat % 2 == 0 else (2, 1)
            for workers in order:
                out = Path(tmp) / f"{repeat}-{workers}"
                found.runs[workers].append(run_command(sweep, workers, out))
                last = found.runs[workers][-1]
                if report:
                    print(f"  repeat {repeat + 1}: --workers {workers}  {last['wall_s']:6.2f} s  (other CPU "
                          f"{last['other_cpu_s']:.2f} s)", file=sys.stderr)  # fmt: skip
            others = _others()
            found.alone.append(raw_loops(1, raw_seconds, sweep)[0])
            found.pairs.append(raw_loops(2, raw_seconds, sweep))
            found.raw_other.append(_other_cpu(others, _others()))
            if report:
                print(f"  repeat {repeat + 1}: raw mj_step  alone {found.alone[-1]:,.0f}/s, two at once "
                      f"{sum(found.pairs[-1]):,.0f}/s  (other CPU {found.raw_other[-1]:.2f} s)",
                      file=sys.stderr)  # fmt: skip
    return found


def speedups(found: CommandRuns, which: Sequence[int] | None = None) -> Speedups:
    """The medians over the repeats ``which`` (default: all): speed-ups, host limit, fixed costs."""
    runs, limits = found.runs, found.limits
    which = range(len(limits)) if which is None else which
    med = {w: {k: _median([runs[w][i][k] for i in which if k in runs[w][i]]) for k in ("wall_s", "cases_s")}
           for w in runs}  # fmt: skip
    return Speedups(
        command=med[1]["wall_s"] / med[2]["wall_s"],
        cases=med[1]["cases_s"] / med[2]["cases_s"],
        limit=_median([limits[i] for i in which]),
        fixed={w: med[w]["wall_s"] - med[w]["cases_s"] for w in (1, 2)},
    )


def whole_command(args: argparse.Namespace) -> bool:
    """Part 1 (see the module docstring); True if both targets are met."""
    from trackctl.sweep.spec import load_sweep

    base = load_sweep(args.sweep).name
    print(f"## The whole command: trackctl sweep {args.sweep} --quiet --workers 1 | 2, "
          f"{args.command_repeats} runs each, interleaved\n")  # fmt: skip
    found = measure_command(args.sweep, args.command_repeats, args.raw_seconds, args.settle)
    runs = found.runs
    phases = ("wall_s", "cases_s", "validate_s", "pilot_s", "wait_s", "results_s", "plots_s", "total_s")
    med = {w: {k: _median([r[k] for r in runs[w] if k in r]) for k in phases} for w in runs}
    n_cases = runs[1][0]["n_cases"]
    print("| configuration | median wall time [s] | all runs [s] | case execution [s] | validate [s] | "
          "pilot [s] | wait for pool [s] | results [s] | plots [s] | outside run_sweep [s] | "
          "other CPU [s] |")  # fmt: skip
    print("|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---|")
    for w in (1, 2):
        m = med[w]
        every = ", ".join(f"{r['wall_s']:.2f}" for r in runs[w])
        outside = _median([r["wall_s"] - r["total_s"] for r in runs[w]])
        keys = ("cases_s", "validate_s", "pilot_s", "wait_s", "results_s", "plots_s")
        cells = [f"{m[k]:.3f}" for k in keys]
        other = ", ".join(f"{r['other_cpu_s']:.1f}" for r in runs[w])
        print(
            f"| --workers {w} | {m['wall_s']:.2f} | {every} | {' | '.join(cells)} | {outside:.2f} | {other} |"
        )
    ratios = found.limits
    both = _median([sum(p) for p in found.pairs])
    print(f"\nraw mj_step loop of {base}'s model, {args.raw_seconds:g} s each, between the sweeps: alone "
          f"{_median(found.alone):,.0f} steps/s; two at once {both:,.0f} steps/s in all (two / one per "
          f"repeat: {', '.join(f'{r:.2f}' for r in ratios)})")  # fmt: skip
    print(f"{n_cases} cases; case execution = first case started to last row received (the sweep's timings)")
    met = _verdicts(speedups(found), "")
    quiet = found.quiet(args.raw_seconds)  # on a shared machine: the repeats nothing else disturbed
    print("other CPU = CPU time other processes on the machine used during each run (shared machine)")
    if 3 <= len(quiet) < len(ratios):
        listed = ", ".join(str(i + 1) for i in quiet)
        print(f"\nquiet repeats only (other processes used < 10 % of one CPU during both commands and the "
              f"raw loops): {len(quiet)} of {len(ratios)}, repeats {listed}")  # fmt: skip
        _verdicts(speedups(found, quiet), "quiet ")
    elif len(quiet) < 3:
        print(
            f"\nonly {len(quiet)} quiet repeat(s) (other processes < 10 % of one CPU): the machine was busy"
        )
    said = sorted({r["stderr"] for w in runs for r in runs[w] if r["stderr"]})
    for text in said:
        print(f"(the command said: {text})")
    print()
    return met


def _verdicts(figures: Speedups, label: str) -> bool:
    """Print the fixed costs, the speed-ups, the host limit and the targets; True if both are met."""
    fixed = figures.fixed
    print(f"{label}fixed cost (wall time - case execution), medians: 1 worker {fixed[1]:.2f} s, 2 workers "
          f"{fixed[2]:.2f} s")  # fmt: skip
    met_command, met_limit = figures.command >= COMMAND_TARGET, figures.share >= LIMIT_TARGET
    print(f"{label}whole-command speed-up 2 vs 1 workers: {figures.command:.2f}× (target >= "
          f"{COMMAND_TARGET}×: {'met' if met_command else 'NOT met'})")  # fmt: skip
    print(f"{label}case-execution speed-up 2 vs 1 workers: {figures.cases:.2f}×")
    print(f"{label}host parallel limit (two raw mj_step loops / one): {figures.limit:.2f}×")
    print(f"{label}case-execution speed-up / host limit: {figures.share:.2f} (target >= {LIMIT_TARGET}: "
          f"{'met' if met_limit else 'NOT met'})")  # fmt: skip
    return met_command and met_limit


# ---------------------------------------------------------------- part 2: scaling


def scaling(args: argparse.Namespace) -> bool:
    """Part 2 (see the module docstring); True if every backend gave the same rows."""
    from trackctl.sweep.runner import run_sweep

    spec = sweep_spec(args.scenario, args.cases, args.duration)
    n_cases = len(spec["grid"]["controller.wn"]) * len(spec["grid"]["controller.zeta"])
    print(f"## Scaling: {args.scenario}, {n_cases} cases × {args.duration:g} s simulated, {args.repeats} "
          "repeats, in this process (no plots)\n")  # fmt: skip

    configs: list[tuple[str, dict[str, Any]]] = [
        ("local pool, 1 worker", {"backend": "local", "workers": 1}),
        ("local pool, 2 workers", {"backend": "local", "workers": 2}),
    ]
    ray_starts: list[float] = []
    if not args.no_ray:
        from trackctl.sweep.backends import ray_available

        if ray_available():
            os.environ.pop("RAY_ADDRESS", None)
            configs.append(("Ray (local, 2 CPUs)", {"backend": "ray", "workers": 2}))
        else:
            print("ray is not installed: skipping the Ray configuration\n")

    times: dict[str, list[float]] = {name: [] for name, _ in configs}
    case_walls: dict[str, list[float]] = {name: [] for name, _ in configs}
    others: dict[str, list[float]] = {name: [] for name, _ in configs}
    load_before = loadavg()
    rows: dict[str, list[dict[str, Any]]] = {}
    with tempfile.TemporaryDirectory(prefix="trackctl-bench-") as tmp:
        for repeat in range(args.repeats):
            for name, kwargs in configs:
                session = None
                if kwargs["backend"] == "local":
                    _stop_fork_server()  # every pool run starts cold, as `trackctl sweep` does
                # Ray is started apart, and stopped after its run so it never idles beside the pool
                if kwargs["backend"] == "ray":
                    from trackctl.sweep.backends import RayBackend

                    start = time.perf_counter()
                    session = RayBackend(None, 2).start()
                    ray_starts.append(time.perf_counter() - start)
                    _settle()
                try:
                    busy0, mine0 = _cpu_seconds()
                    start = time.perf_counter()
                    out = Path(tmp) / f"{repeat}-{kwargs['backend']}-{kwargs['workers']}"
                    result = run_sweep(spec, out_dir=out, progress=False, plots=False, **kwargs)
                    times[name].append(time.perf_counter() - start)
                    busy1, mine1 = _cpu_seconds()
                    # the pool's workers are the fork server's children, not ours: count their
                    # cases' wall time as their CPU time (clock ticks: never below 0)
                    cases_s = sum(r["wall_time_s"] for r in result.rows)
                    others[name].append(max(0.0, (busy1 - busy0) - (mine1 - mine0) - cases_s))
                    case_walls[name].append(cases_s / len(result.rows))
                    rows.setdefault(name, list(result.rows))
                    print(f"  repeat {repeat + 1}: {name:<24} {times[name][-1]:7.2f} s  "
                          f"(other CPU {others[name][-1]:5.1f} s)", file=sys.stderr)  # fmt: skip
                finally:
                    if session is not None:
                        session.__exit__(None, None, None)

    medians = {name: statistics.median(t) for name, t in times.items()}
    one = medians["local pool, 1 worker"]
    sim_total = n_cases * args.duration
    head = ["configuration", "median wall time [s]", "all runs [s]", "cases/s", "vs 1 worker"]
    head += ["mean case [s]", "other CPU [s]"]
    print("| " + " | ".join(head) + " |")
    print("|---|---:|---|---:|---:|---:|---:|")
    for name, _ in configs:
        runs = ", ".join(f"{t:.2f}" for t in times[name])
        rate = n_cases / medians[name]
        case = statistics.median(case_walls[name])
        gain = one / medians[name]
        other = ", ".join(f"{o:.1f}" for o in others[name]) if not name.startswith("Ray") else "n/a"
        print(f"| {name} | {medians[name]:.2f} | {runs} | {rate:.1f} | {gain:.2f}× | {case:.3f} | {other} |")
    if ray_starts:
        runs = ", ".join(f"{t:.2f}" for t in ray_starts)
        start_median = statistics.median(ray_starts)
        print(
            f"| Ray start-up (before each Ray run, not in its time) | {start_median:.2f} | {runs} | | | | |"
        )
    print(f"\nsimulated {sim_total:g} s per sweep; load average before/after: {load_before} / {loadavg()}")
    print("mean case = one case's own wall time; it grows when the workers do not get a core each.")
    print("other CPU = machine CPU time (incl. hypervisor steal) not used by this benchmark during each run")
    print("(for the pool: minus its cases' wall time, its workers being the fork server's; n/a for Ray).")
    speedup = one / medians["local pool, 2 workers"]
    ok = speedup >= 1.8
    print(f"speed-up 2 workers / 1 worker: {speedup:.2f}× (target >= 1.8×: {'met' if ok else 'NOT met'})")
    if "Ray (local, 2 CPUs)" in medians:
        diff = medians["Ray (local, 2 CPUs)"] / medians["local pool, 2 workers"] - 1.0
        within = abs(diff) <= 0.15
        verdict = "met" if within else "NOT met"
        print(f"Ray vs local pool (2 each): {100 * diff:+.1f} % (target within 15 %: {verdict})")
        ok = ok and within
    reference = _physics(rows["local pool, 1 worker"])
    same = all(_physics(r) == reference for r in rows.values())
    print(f"identical result rows on every backend (wall times aside): {'yes' if same else 'NO'}")
    return same


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark and print its tables (Markdown)."""
    parser = argparse.ArgumentParser(
        prog="python -m trackctl.bench.sweep", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--sweep", default=SHIPPED_SWEEP, help=f"part 1's sweep (default {SHIPPED_SWEEP})")
    parser.add_argument("--command-repeats", type=int, default=7,
                        help="runs of each --workers in part 1 (default 7)")  # fmt: skip
    parser.add_argument("--raw-seconds", type=float, default=1.0,
                        help="length of each raw mj_step loop [s] (default 1)")  # fmt: skip
    parser.add_argument("--settle", type=float, default=15.0,
                        help="part 1: wait up to S s for an idle machine before each repeat")  # fmt: skip
    parser.add_argument("--no-command", action="store_true", help="skip part 1 (the whole command)")
    parser.add_argument("--no-scaling", action="store_true", help="skip part 2 (scaling, pool and Ray)")
    parser.add_argument(
        "--scenario", default="ur5_quintic_pd", help="part 2's base scenario (default ur5_quintic_pd)"
    )
    parser.add_argument("--cases", type=int, default=64, help="part 2: number of cases, >= 16 (default 64)")
    parser.add_argument(
        "--duration", type=float, default=3.0, help="part 2: simulated seconds per case, >= 1 (default 3)"
    )
    parser.add_argument(
        "--repeats", type=int, default=3, help="part 2: runs of each configuration (default 3)"
    )
    parser.add_argument("--no-ray", action="store_true", help="part 2: skip the Ray configuration")
    args = parser.parse_args(argv)
    if args.cases < 16 or args.duration < 1.0 or args.repeats < 1:
        parser.error("needs --cases >= 16, --duration >= 1 and --repeats >= 1")
    if args.command_repeats < 1 or args.raw_seconds <= 0:
        parser.error("needs --command-repeats >= 1 and --raw-seconds > 0")
    print(f"machine: {machine()}; load average {loadavg()}\n")
    same = True
    if not args.no_command:
        whole_command(args)
    if not args.no_scaling:
        same = scaling(args)
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
