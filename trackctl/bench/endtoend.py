"""End to end: ``trackctl run`` against a hand-written script, as the user waits for them
(``trackctl bench --end-to-end``, ``python -m trackctl.bench.endtoend``).

Two measurements of issue 16 ("performance where the user waits"), in one run:

1. **Interleaved pairs.** ``trackctl run scenarios/ur5_quintic_pd.yaml`` against
   :mod:`trackctl.bench.baseline_script` (mujoco, numpy, pyarrow, yaml and rerun only: the same model,
   steps, law and outputs; ``tests/test_bench_endtoend.py`` holds their tables, metrics and recordings
   equal), each in a fresh interpreter, with the recording and with ``--no-rerun``. Before anything is
   timed the model is exported (``trackctl model … --export``) and the scenario resolved (a run's
   ``scenario.resolved.yaml``: the gains), and each command runs once untimed (bytecode and page
   caches). A pair is the two commands back to back, who goes first alternating from pair to pair; the
   ratio is taken per pair (target ≤ 1.15).
2. **Costs that grow with the run.** ``trackctl run`` at T (5 s, and 500 s unless ``--no-long``) and at
   T0 = 0.05 s, alternating: with loop = ``metrics.json``'s ``timing.wall_time_s`` and outside = the
   process's wall time − loop, the ratio (outside(T) − outside(T0)) / loop(T) per repeat (target
   ≤ 0.3); beside it the same in CPU time, and the growth of trackctl's timed phases outside the loop
   alone (no interpreter start, imports or exit: on a loaded machine the whole process's time at 5 s is
   mostly the other tenants' noise). These runs are instrumented (:mod:`trackctl.bench.phases`:
   trackctl's functions wrapped in clocks from outside, the product's code unchanged), so each row also
   says in which phase the time outside the loop goes.

Wall time is what the issue measures; on a shared machine it carries the other tenants' load, so the
CPU time of each command (user + system, all its threads, from ``wait4``) is given beside it. Every
command runs with ``PYTHONDONTWRITEBYTECODE`` removed from its environment (a user's interpreter caches
bytecode; with it set in a fresh editable checkout, which has no cached bytecode, trackctl's ~50 modules
are compiled from source at every start: ~0.1–0.2 s of CPU a run). Medians and (min–max) over the
repeats.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from trackctl.bench import phases as phased

SCENARIO = "ur5_quintic_pd"
BASELINE = Path(__file__).with_name("baseline_script.py")
DEFAULT_PAIRS = 7
QUICK_PAIRS = 3
T0 = 0.05  # [s] the short run whose cost outside the loop is the fixed cost
SHORT, LONG = 5.0, 500.0  # [s] the per-second rows
LONG_REPEATS = 3
TARGET_RATIO, TARGET_PER_SECOND = 1.15, 0.3
VARIANTS = ("recording", "--no-rerun")


def _outside(phases: Sequence[phased.Phase]) -> list[str]:
    """The innermost timed phases outside the loop's clock (their times add up without overlap): all but
    the loop itself, whose inner phases (the binding, the blocks sent on) its clock leaves out."""
    out = []
    for p in phases:
        out += _outside(p.inner) if p.inner else ([] if p.label == phased.LOOP_LABEL else [p.label])
    return out


def _loop_inner() -> list[str]:
    """The innermost phases inside ``Simulation._loop`` that its clock (``wall_time_s``) leaves out."""
    found: list[str] = []

    def walk(phases: Sequence[phased.Phase]) -> None:
        for p in phases:
            if p.label == phased.LOOP_LABEL:
                found.extend(_outside(p.inner))
            else:
                walk(p.inner)

    walk(phased.PHASES)
    return found


#: The run's own work outside the loop, phase by phase (the argument parser is its imports today).
OUTSIDE = tuple(label for label in _outside(phased.PHASES) if label != phased.PHASES[0].label)


# ---------------------------------------------------------------- preparing (outside the timing)


@dataclass(frozen=True)
class Prepared:
    """What both commands read: the scenario file, the exported model, the resolved scenario."""

    directory: Path
    scenario: Path  # the shipped scenario file trackctl runs
    model: Path  # FILE.xml of ``trackctl model SCENARIO --export`` (meshes in assets/ beside it)
    resolved: Path  # scenario.resolved.yaml of a run of the scenario (the gains trackctl computed)


def prepare(
    directory: Path, scenario: str = SCENARIO, overrides: Mapping[str, Any] | None = None
) -> Prepared:
    """Export ``scenario``'s model (as ``trackctl model SCENARIO --export``) and resolve it (a run
    without recording) into ``directory``."""
    from trackctl.output.export import export_model
    from trackctl.run import run_scenario
    from trackctl.scenario.schema import resolve_scenario_path

    directory.mkdir(parents=True, exist_ok=True)
    path = resolve_scenario_path(scenario).resolve()
    model = export_model(str(path), directory / f"{path.stem}.xml", overrides)
    run_scenario(str(path), overrides, out_dir=directory / "resolved-run", rerun=False, overwrite=True)
    resolved = directory / "scenario.resolved.yaml"
    shutil.copyfile(directory / "resolved-run" / "scenario.resolved.yaml", resolved)
    return Prepared(directory, path, model, resolved)


def run_arguments(scenario: Path, out: Path, rerun: bool, duration: float | None = None) -> list[str]:
    """``run SCENARIO --out OUT [--no-rerun] [--set sim.duration=T]``: the arguments of ``trackctl``."""
    args = ["run", str(scenario), "--out", str(out)]
    if not rerun:
        args.append("--no-rerun")
    if duration is not None:
        args += ["--set", f"sim.duration={duration!r}"]
    return args


def trackctl_executable() -> list[str]:
    """``trackctl`` as the user types it: the console script beside this interpreter (or ``-m``)."""
    beside = Path(sys.executable).with_name("trackctl")
    return [str(beside)] if beside.is_file() else [sys.executable, "-m", "trackctl"]


def trackctl_command(scenario: Path, out: Path, rerun: bool) -> list[str]:
    """``trackctl run …`` as the user types it."""
    return [*trackctl_executable(), *run_arguments(scenario, out, rerun)]


def baseline_command(prepared: Prepared, out: Path, rerun: bool) -> list[str]:
    """The hand-written script on the prepared model and resolved scenario."""
    files = ["--model", str(prepared.model), "--resolved", str(prepared.resolved)]
    return [sys.executable, str(BASELINE), *files, "--out", str(out), *([] if rerun else ["--no-rerun"])]


def environment() -> dict[str, str]:
    """The commands' environment: this one without ``PYTHONDONTWRITEBYTECODE``, with what the
    ``trackctl`` command sets for itself (:func:`trackctl.environment.missing_defaults`: one BLAS
    thread, no MuJoCo OpenGL) set for both, so that the script is not timed with a BLAS thread pool
    trackctl runs without."""
    from trackctl.environment import missing_defaults

    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    return {**env, **missing_defaults()}


# ---------------------------------------------------------------- running one command


@dataclass(frozen=True)
class Sample:
    """One command's run [s]: wall time, CPU time (user + system), its loop's wall time (``metrics.json``)
    and, for an instrumented run, each phase's wall and CPU time and the loop's CPU time."""

    wall: float
    cpu: float
    loop: float
    peak_rss: float = 0.0  # [MB] the process's peak resident memory
    phases: Mapping[str, float] = field(default_factory=dict)
    phases_cpu: Mapping[str, float] = field(default_factory=dict)

    @property
    def outside(self) -> float:
        """Wall time outside the loop."""
        return self.wall - self.loop


def timed(cmd: Sequence[str], out: Path, cwd: Path, env: Mapping[str, str]) -> Sample:
    """Run ``cmd`` (which writes into ``out``); its wall and CPU time and its loop's; ``out`` is removed."""
    log = cwd / "stderr.txt"
    with log.open("wb") as err:
        start = time.perf_counter()
        proc = subprocess.Popen(list(cmd), cwd=cwd, env=dict(env), stdout=subprocess.DEVNULL, stderr=err)
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - start
    proc.returncode = code = os.waitstatus_to_exitcode(status)
    try:
        if code != 0:
            tail = log.read_text(encoding="utf-8", errors="replace").strip().splitlines()[-5:]
            raise RuntimeError(f"{' '.join(cmd)} exited {code}: " + " / ".join(tail))
        metrics = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
        loop = float(metrics["timing"]["wall_time_s"])
        return Sample(wall, usage.ru_utime + usage.ru_stime, loop, usage.ru_maxrss / 1024.0)  # kB on Linux
    finally:
        shutil.rmtree(out, ignore_errors=True)


def instrumented(scenario: Path, duration: float, rerun: bool, work: Path, env: Mapping[str, str]) -> Sample:
    """One instrumented ``trackctl run`` of ``duration`` (:mod:`trackctl.bench.phases`): the sample with
    every phase, the interpreter's start and exit included (perf_counter is the system's monotonic
    clock: parent and child share it)."""
    out, report = work / "phased", work / "phases.json"
    cmd = phased.command(sys.executable, report, run_arguments(scenario, out, rerun, duration))
    launched = time.perf_counter()
    sample = timed(cmd, out, work, env)
    data = json.loads(report.read_text(encoding="utf-8"))
    report.unlink()
    walls = {phased.STARTUP: data["started"] - launched, **data["seconds"]}
    walls[phased.TEARDOWN] = launched + sample.wall - data["ended"]
    return dataclasses.replace(sample, phases=walls, phases_cpu=data["cpu"])


def _run_line(label: str, sample: Sample) -> str:
    return f"{label} {sample.wall:.3f} s (cpu {sample.cpu:.3f} s, loop {sample.loop * 1e3:.1f} ms)"


# ---------------------------------------------------------------- 1. interleaved pairs


@dataclass
class Pairs:
    """Per variant (recording, --no-rerun): the samples of each side, pair by pair."""

    trackctl: dict[str, list[Sample]] = field(default_factory=lambda: {v: [] for v in VARIANTS})
    baseline: dict[str, list[Sample]] = field(default_factory=lambda: {v: [] for v in VARIANTS})

    def ratios(self, variant: str, cpu: bool = False) -> list[float]:
        """trackctl / hand-written per pair (wall time, or CPU time)."""
        pairs = zip(self.trackctl[variant], self.baseline[variant], strict=True)
        return [(a.cpu / b.cpu) if cpu else (a.wall / b.wall) for a, b in pairs]


def measure_pairs(prepared: Prepared, n: int, report: Callable[[str], None] | None = None) -> Pairs:
    """``n`` interleaved pairs of each variant (after one untimed run of each command)."""
    env, cwd = environment(), prepared.directory
    out = prepared.directory / "out"
    for variant in VARIANTS:  # warm-up: bytecode and page caches
        rerun = variant == "recording"
        timed(trackctl_command(prepared.scenario, out, rerun), out, cwd, env)
        timed(baseline_command(prepared, out, rerun), out, cwd, env)
    pairs = Pairs()
    for i in range(n):
        for k, variant in enumerate(VARIANTS):
            rerun = variant == "recording"
            sides = [(pairs.trackctl, trackctl_command(prepared.scenario, out, rerun)),
                     (pairs.baseline, baseline_command(prepared, out, rerun))]  # fmt: skip
            if (i + k) % 2:  # who goes first alternates
                sides.reverse()
            for into, cmd in sides:
                into[variant].append(timed(cmd, out, cwd, env))
            if report is not None:
                a, b = pairs.trackctl[variant][-1], pairs.baseline[variant][-1]
                runs = f"{_run_line('trackctl', a)}, {_run_line('hand-written', b)}"
                report(f"  pair {i + 1}/{n} {variant}: {runs}, ratio {a.wall / b.wall:.3f}")
    return pairs


# ---------------------------------------------------------------- 2. per simulated second


@dataclass
class GrowthRow:
    """Per-second cost outside the loop at ``duration`` for one variant: the runs at T and at T0."""

    variant: str
    duration: float
    long: list[Sample] = field(default_factory=list)
    short: list[Sample] = field(default_factory=list)

    def ratios(self) -> list[float]:
        """(outside(T) − outside(T0)) / loop(T) per repeat, wall time (the issue's measure)."""
        pairs = zip(self.long, self.short, strict=True)
        return [(a.outside - b.outside) / a.loop for a, b in pairs]

    def phase_ratios(self) -> list[float]:
        """The growth of trackctl's own work outside the loop alone: the sum over the timed phases outside
        the loop that do the run's work (:data:`OUTSIDE`: no interpreter start, import, argument parser
        or exit) of phase(T) − phase(T0), over loop(T). The other tenants' load hits the whole process's
        time far more than these phases' (at 500 s the two agree to a few hundredths)."""

        def work(s: Sample) -> float:
            return sum(s.phases.get(label, 0.0) for label in OUTSIDE)

        pairs = zip(self.long, self.short, strict=True)
        return [(work(a) - work(b)) / a.loop for a, b in pairs]

    def cpu_ratios(self) -> list[float]:
        """The same in CPU time (the loop's CPU time from the instrumented run)."""
        inner = _loop_inner()

        def loop(s: Sample) -> float:  # the loop's clock: the loop less what it leaves out
            return s.phases_cpu[phased.LOOP_LABEL] - sum(s.phases_cpu.get(k, 0.0) for k in inner)

        pairs = zip(self.long, self.short, strict=True)
        return [((a.cpu - loop(a)) - (b.cpu - loop(b))) / loop(a) for a, b in pairs]


def measure_growth(
    scenario: Path,
    durations: Sequence[tuple[float, int]],
    work: Path,
    report: Callable[[str], None] | None = None,
) -> list[GrowthRow]:
    """For each (T, repeats) and variant: instrumented runs at T and at T0, alternating."""
    env = environment()
    rows = []
    for duration, repeats in durations:
        for variant in VARIANTS:
            rerun = variant == "recording"
            row = GrowthRow(variant, duration)
            for i in range(repeats):
                order = [(duration, row.long), (T0, row.short)]
                for t, into in order if i % 2 == 0 else order[::-1]:
                    into.append(instrumented(scenario, t, rerun, work, env))
                if report is not None:
                    report(f"  {variant} T = {duration:g} s, repeat {i + 1}/{repeats}: "
                           f"{_run_line('T', row.long[-1])}, {_run_line('T0', row.short[-1])}, "
                           f"ratio {row.ratios()[-1]:.3f}")  # fmt: skip
            rows.append(row)
    return rows


# ---------------------------------------------------------------- printing


def spread(values: Sequence[float], scale: float = 1.0, digits: int = 3) -> str:
    """``median (min–max)`` of ``values`` × ``scale``."""
    v = sorted(x * scale for x in values)
    return f"{statistics.median(v):.{digits}f} ({v[0]:.{digits}f}–{v[-1]:.{digits}f})"


def verdict(values: Sequence[float], target: float) -> str:
    """Whether the median of ``values`` meets ``target`` (and whether the repeats fall on both sides)."""
    met = "met" if statistics.median(values) <= target else "NOT met"
    both = " (repeats on both sides)" if min(values) <= target < max(values) else ""
    return f"≤ {target:g}: {met}{both}"


def pairs_table(pairs: Pairs) -> str:
    """The end-to-end ratio per variant: wall time (the target's), CPU time, the loops."""
    lines = [
        "| outputs | trackctl run [s] | hand-written [s] | ratio, wall (per pair) | target | "
        "trackctl cpu [s] | hand-written cpu [s] | ratio, cpu | loop: trackctl [ms] | "
        "loop: hand-written [ms] |",
        "|---|---:|---:|---:|---|---:|---:|---:|---:|---:|",
    ]
    for variant in VARIANTS:
        a, b, ratios = pairs.trackctl[variant], pairs.baseline[variant], pairs.ratios(variant)
        cells = [
            spread([s.wall for s in a]), spread([s.wall for s in b]), spread(ratios),
            verdict(ratios, TARGET_RATIO),
            spread([s.cpu for s in a]), spread([s.cpu for s in b]), spread(pairs.ratios(variant, cpu=True)),
            spread([s.loop for s in a], 1e3, 1), spread([s.loop for s in b], 1e3, 1),
        ]  # fmt: skip
        lines.append(f"| {variant} | {' | '.join(cells)} |")
    return "\n".join(lines)


def growth_table(rows: Sequence[GrowthRow]) -> str:
    """The per-second rows."""
    lines = [
        "| outputs | T [s] | runs | total(T) [s] | loop(T) [s] | outside(T) [s] | "
        f"outside(T0 = {T0:g} s) [s] | ratio (outside(T) − outside(T0)) / loop(T) | target | "
        "the same in cpu time | trackctl's phases outside the loop alone | peak RSS at T [MB] |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---|---:|---:|---:|",
    ]
    for r in rows:
        cells = [
            spread([s.wall for s in r.long], digits=2), spread([s.loop for s in r.long], digits=2),
            spread([s.outside for s in r.long], digits=2), spread([s.outside for s in r.short], digits=2),
            spread(r.ratios()), verdict(r.ratios(), TARGET_PER_SECOND),
            spread(r.cpu_ratios()), spread(r.phase_ratios()), spread([s.peak_rss for s in r.long], digits=0),
        ]  # fmt: skip
        lines.append(f"| {r.variant} | {r.duration:g} | {len(r.long)} | {' | '.join(cells)} |")
    return "\n".join(lines)


def phase_tree(labels: set[str]) -> list[tuple[str, int]]:
    """The phase labels among ``labels`` in display order, with their depth."""
    parents: dict[str, str | None] = {
        phased.STARTUP: None,
        phased.TIMER_IMPORT: None,
        phased.CLI_IMPORT: None,
    }

    def walk(phases: Sequence[phased.Phase], parent: str | None) -> None:
        for p in phases:
            parents[p.label] = parent
            if p.inner:
                parents[f"{p.label} {phased.IMPORTS}"] = p.label
            walk(p.inner, p.label)

    walk(phased.PHASES, None)
    parents[phased.TEARDOWN] = None
    out: list[tuple[str, int]] = []

    def emit(parent: str | None, depth: int) -> None:
        for label, up in parents.items():
            if up == parent and label in labels:
                out.append((label, depth))
                emit(label, depth + 1)

    emit(None, 0)
    return out


def phases_table(row: GrowthRow) -> str:
    """Where the time goes, phase by phase, at T0 and T (medians): wall and CPU time, and what each phase
    adds per simulated second over the loop (the top-level rows but the loop's add up to the ratio)."""
    loop = statistics.median(s.loop for s in row.long)
    span = row.duration - T0

    def med(samples: Sequence[Sample], label: str, cpu: bool = False) -> float:
        return statistics.median((s.phases_cpu if cpu else s.phases).get(label, 0.0) for s in samples)

    lines = [
        f"| phase ({row.variant}) | T0 = {T0:g} s [ms] | T = {row.duration:g} s [ms] | cpu at T0 [ms] | "
        f"cpu at T [ms] | growth [ms per simulated s] | growth / loop(T) |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]

    def line(name: str, a: float, b: float, ca: float | str, cb: float | str) -> str:
        cpu = [f"{c * 1e3:.1f}" if isinstance(c, float) else c for c in (ca, cb)]
        growth = f"{(b - a) / span * 1e3:.2f} | {(b - a) / loop:+.4f}"
        return f"| {name} | {a * 1e3:.1f} | {b * 1e3:.1f} | {cpu[0]} | {cpu[1]} | {growth} |"

    tree = phase_tree({k for s in [*row.long, *row.short] for k in s.phases})
    top = [label for label, depth in tree if depth == 0]

    def between(samples: Sequence[Sample]) -> float:  # per run, then the median (medians do not add)
        return statistics.median(s.wall - sum(s.phases.get(k, 0.0) for k in top) for s in samples)

    for label, depth in tree:
        a, b = med(row.short, label), med(row.long, label)
        measured = label not in (phased.STARTUP, phased.TIMER_IMPORT, phased.TEARDOWN)
        ca, cb = (med(row.short, label, True), med(row.long, label, True)) if measured else ("", "")
        lines.append(line(f"{'  ' * depth}{'└ ' if depth else ''}{label}", a, b, ca, cb))
    whole_short = statistics.median(s.wall for s in row.short)
    whole_long = statistics.median(s.wall for s in row.long)
    cpu_short = statistics.median(s.cpu for s in row.short)
    cpu_long = statistics.median(s.cpu for s in row.long)
    lines.append(line("(between the phases)", between(row.short), between(row.long), "", ""))
    lines.append(line("whole process", whole_short, whole_long, cpu_short, cpu_long))
    return "\n".join(lines)


def machine_line() -> tuple[str, dict[str, Any]]:
    """The machine and the versions, as :mod:`trackctl.bench.loop` prints them (and rerun-sdk's)."""
    from importlib.metadata import version

    from trackctl.bench.loop import machine

    info = machine()
    info["rerun_sdk"] = version("rerun-sdk")
    line = (f"machine: nproc {info['nproc']}, {info['cpu']}, Python {info['python']}, "
            f"MuJoCo {info['mujoco']}, NumPy {info['numpy']}, rerun-sdk {info['rerun_sdk']}, "
            f"load {info['loadavg_1min']}")  # fmt: skip
    return line, info


# ---------------------------------------------------------------- the benchmark


@dataclass(frozen=True)
class Settings:
    """What to measure (:func:`benchmark`)."""

    pairs: int = DEFAULT_PAIRS
    long: bool = True
    long_repeats: int = LONG_REPEATS
    short_repeats: int = DEFAULT_PAIRS
    json: Path | None = None
    quiet: bool = False
    workdir: Path | None = None


@contextlib.contextmanager
def _workdir(base: Path | None) -> Iterator[Path]:
    if base is not None:
        base.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="trackctl-e2e-", dir=base) as tmp:
        yield Path(tmp)


def _plain(samples: Sequence[Sample]) -> list[dict[str, Any]]:
    return [dataclasses.asdict(s) for s in samples]


def benchmark(settings: Settings) -> int:
    """Prepare, measure, print (and write ``settings.json``); the exit code."""
    line, info = machine_line()
    print(line)
    if "PYTHONDONTWRITEBYTECODE" in os.environ:
        print("(PYTHONDONTWRITEBYTECODE is set here; the measured commands run without it)")
    report = None if settings.quiet else (lambda text: print(text, file=sys.stderr, flush=True))
    began = time.perf_counter()
    with _workdir(settings.workdir) as work:
        prepared = prepare(work / "prepared")
        print(f"\nend to end: `trackctl run {prepared.scenario.name}` against `python {BASELINE.name}` (the "
              f"same model, steps, law and outputs), {settings.pairs} interleaved pairs per variant, each "
              "command a fresh interpreter; medians (min–max)\n")  # fmt: skip
        pairs = measure_pairs(prepared, settings.pairs, report)
        print(pairs_table(pairs))
        durations = [(SHORT, settings.short_repeats)]
        if settings.long:
            durations.append((LONG, settings.long_repeats))
        rows = measure_growth(prepared.scenario, durations, work, report)
    skipped = "" if settings.long else f"; --no-long: no {LONG:g} s row"
    print(f"\nper simulated second: what trackctl run spends outside the loop, over the loop (instrumented "
          f"runs at T and at T0 = {T0:g} s, alternating; loop = metrics.json timing.wall_time_s)"
          f"{skipped}\n")  # fmt: skip
    print(growth_table(rows))
    for row in rows:
        print(f"\nwhere trackctl run's time goes, {row.variant}, T = {row.duration:g} s (medians of "
              f"{len(row.long)}; functions timed from outside, the loop's ticks untouched):\n")  # fmt: skip
        print(phases_table(row))
    info["loadavg_1min_after"] = machine_line()[1]["loadavg_1min"]
    print(
        f"\nload after: {info['loadavg_1min_after']}; the benchmark took {time.perf_counter() - began:.0f} s"
    )
    if settings.json is not None:
        payload = {
            "machine": info,
            "scenario": SCENARIO,
            "pairs": {side: {v: _plain(samples[v]) for v in VARIANTS}
                      for side, samples in (("trackctl", pairs.trackctl), ("hand_written", pairs.baseline))},
            "growth": [{"variant": r.variant, "duration_s": r.duration, "t0_s": T0, "ratios": r.ratios(),
                        "cpu_ratios": r.cpu_ratios(), "phase_ratios": r.phase_ratios(),
                        "long": _plain(r.long), "short": _plain(r.short)}
                       for r in rows],
        }  # fmt: skip
        settings.json.write_text(json.dumps(payload, indent=2) + "\n", encoding="utf-8")
        print(f"wrote {settings.json}")
    return 0


def from_bench(args: argparse.Namespace) -> int:
    """``trackctl bench --end-to-end [--repeats N] [--quick] [--json FILE] [--quiet]``: N pairs and N runs
    at 5 s (default 7); ``--quick``: 3, and no 500 s row."""
    n = args.repeats or (QUICK_PAIRS if args.quick else DEFAULT_PAIRS)
    return benchmark(
        Settings(pairs=n, long=not args.quick, short_repeats=n, json=args.json, quiet=args.quiet)
    )


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m trackctl.bench.endtoend``."""
    parser = argparse.ArgumentParser(
        prog="python -m trackctl.bench.endtoend", description=__doc__.split("\n")[0]
    )
    parser.add_argument(
        "--pairs", type=int, default=DEFAULT_PAIRS, help=f"pairs per variant (default {DEFAULT_PAIRS})"
    )
    parser.add_argument("--short-repeats", type=int, help=f"runs at {SHORT:g} s and at T0 (default: --pairs)")
    parser.add_argument("--no-long", action="store_true", help=f"no {LONG:g} s row (~1 min a run)")
    parser.add_argument(
        "--long-repeats", type=int, default=LONG_REPEATS, help=f"runs at {LONG:g} s (default {LONG_REPEATS})"
    )
    parser.add_argument("--workdir", type=Path, help="where the runs write (default: a temporary directory)")
    parser.add_argument("--json", type=Path, metavar="FILE", help="also write every sample as JSON")
    parser.add_argument("--quiet", action="store_true", help="no per-run progress lines")
    args = parser.parse_args(argv)
    if min(args.pairs, args.long_repeats, args.short_repeats or 1) < 1:
        parser.error("the repeats must be >= 1")
    return benchmark(Settings(
        pairs=args.pairs, long=not args.no_long, long_repeats=args.long_repeats,
        short_repeats=args.short_repeats or args.pairs, json=args.json, quiet=args.quiet,
        workdir=args.workdir,
    ))  # fmt: skip


if __name__ == "__main__":
    sys.exit(main())
