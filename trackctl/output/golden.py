"""Golden regression suite: every shipped scenario's metrics against committed values.

Each scenario ``scenarios/<name>.yaml`` has a golden file ``tests/golden/<name>.json`` holding the
metrics of a run (nested per-joint metrics flattened to ``rms_error_per_joint.<joint>``). The
simulated duration of each scenario is set in one table, ``tests/golden/durations.yaml``
(``full``: the scenario's own ``sim.duration``; a number: ``--set sim.duration=<number>``), so
that the suite stays fast; a scenario not listed there uses its ``default``.

``trackctl golden`` runs every scenario and compares (exit 4 on a mismatch, a missing or stale
golden file); ``trackctl golden --update [NAME ...]`` regenerates golden files on purpose and
prints what changed (old -> new per metric); ``trackctl golden --markdown`` prints the README's
scenario table from the golden files.

Tolerances (:data:`TOLERANCE`): floats match within ``|new - old| <= atol + rtol·|old|`` with
rtol = 1e-6, atol = 1e-9 (errors in rad or m, peaks in V, A, N·m); integers, strings and
booleans match exactly; NaN matches NaN. Wall-clock metrics (:data:`EXCLUDED`) are not compared.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import yaml

from trackctl.config import require_mapping, to_float
from trackctl.errors import ConfigError
from trackctl.scenario.expect import TIMING

__all__ = [
    "EXCLUDED",
    "TOLERANCE",
    "CaseResult",
    "Difference",
    "GoldenCase",
    "Tolerance",
    "UpdateResult",
    "check_case",
    "compare_metrics",
    "default_golden_dir",
    "flatten_metrics",
    "golden_cases",
    "markdown_table",
    "measure",
    "stale_entries",
    "step_check_markdown",
    "step_check_rows",
    "update_case",
]

DURATIONS_FILE = "durations.yaml"
FORMAT_VERSION = 1

#: Never compared (nor stored): what depends on the machine's speed, and what describes a result rather
#: than measuring it (the controller's space, the units table).
EXCLUDED = frozenset({TIMING, "units", "space"})

#: Slow scenarios take longer than this [s wall] per run: ``trackctl golden`` suggests a shorter duration.
SLOW_RUN_S = 10.0


@dataclass(frozen=True)
class Tolerance:
    """``|new - old| <= atol + rtol·|old|`` for floats."""

    rtol: float
    atol: float

    def accepts(self, old: float, new: float) -> bool:
        """True if ``new`` matches ``old``; NaN matches NaN, infinities match themselves."""
        if math.isnan(old) or math.isnan(new):
            return math.isnan(old) and math.isnan(new)
        if math.isinf(old) or math.isinf(new):
            return old == new
        return abs(new - old) <= self.atol + self.rtol * abs(old)


#: The tolerance of every float metric (the simulation is deterministic: these only absorb
#: floating-point differences between machines and library builds).
TOLERANCE = Tolerance(rtol=1e-6, atol=1e-9)


def default_golden_dir() -> Path:
    """``tests/golden`` of the source tree trackctl runs from (else of the working directory)."""
    repo = Path(__file__).resolve().parents[2]
    if (repo / "pyproject.toml").is_file() and (repo / "tests").is_dir():
        return repo / "tests" / "golden"
    return Path("tests") / "golden"


def scenario_paths() -> dict[str, Path]:
    """Every shipped scenario, name (file stem) -> path, sorted by name."""
    from trackctl.scenario.schema import builtin_scenarios_dir

    return {p.stem: p for p in sorted(builtin_scenarios_dir().glob("*.yaml"))}


# ---------------------------------------------------------------- the duration table

Duration = float | Literal["full"]


@dataclass(frozen=True)
class DurationTable:
    """``durations.yaml``: simulated duration per scenario (``full`` = the scenario's own)."""

    default: Duration = "full"
    scenarios: Mapping[str, Duration] = field(default_factory=dict)

    def overrides(self, name: str) -> dict[str, Any]:
        """The ``--set`` overrides of scenario ``name`` in the suite (``{}`` for a full run)."""
        duration = self.scenarios.get(name, self.default)
        return {} if duration == "full" else {"sim.duration": duration}


def _duration(value: object, path: str) -> Duration:
    if value == "full":
        return "full"
    seconds = to_float(value, path)
    if seconds <= 0:
        raise ConfigError(path, f"must be > 0 s or 'full', got {value!r}")
    return seconds


def load_durations(golden_dir: Path) -> DurationTable:
    """Read ``golden_dir/durations.yaml`` (absent: every scenario runs in full)."""
    path = golden_dir / DURATIONS_FILE
    if not path.is_file():
        return DurationTable()
    try:
        raw = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
    except yaml.YAMLError as exc:
        raise ConfigError(str(path), f"invalid YAML: {str(exc).splitlines()[0]}") from None
    mapping = require_mapping(raw, str(path))
    for key in mapping:
        if key not in ("default", "scenarios"):
            raise ConfigError(f"{path}: {key}", "unknown key; valid keys: default, scenarios")
    scenarios = require_mapping(mapping.get("scenarios"), f"{path}: scenarios")
    return DurationTable(
        _duration(mapping.get("default", "full"), f"{path}: default"),
        {name: _duration(v, f"{path}: scenarios.{name}") for name, v in scenarios.items()},
    )


# ---------------------------------------------------------------- cases and measurements


@dataclass(frozen=True)
class GoldenCase:
    """One scenario of the suite: where it is, how it is shortened, where its golden file is."""

    name: str
    scenario_path: Path
    overrides: Mapping[str, Any]
    golden_path: Path


def golden_cases(names: Sequence[str] | None = None, golden_dir: Path | None = None) -> list[GoldenCase]:
    """The suite's cases: all shipped scenarios, or ``names`` (a ConfigError for an unknown one)."""
    directory = golden_dir if golden_dir is not None else default_golden_dir()
    table = load_durations(directory)
    shipped = scenario_paths()
    selected = list(shipped) if not names else list(dict.fromkeys(names))
    for name in selected:
        if name not in shipped:
            raise ConfigError("scenario", f"unknown scenario {name!r}; shipped: {', '.join(shipped)}")
    return [GoldenCase(n, shipped[n], table.overrides(n), directory / f"{n}.json") for n in selected]


def stale_entries(golden_dir: Path | None = None) -> list[str]:
    """Golden files and ``durations.yaml`` entries naming no shipped scenario."""
    directory = golden_dir if golden_dir is not None else default_golden_dir()
    shipped = scenario_paths()
    stale = [
        f"{p.name} (no scenario {p.stem})" for p in sorted(directory.glob("*.json")) if p.stem not in shipped
    ]
    stale += [
        f"{DURATIONS_FILE}: scenarios.{n} (no such scenario)"
        for n in load_durations(directory).scenarios
        if n not in shipped
    ]
    return stale


def flatten_metrics(metrics: Mapping[str, Any], exclude: Iterable[str] = EXCLUDED) -> dict[str, Any]:
    """Metrics with nested mappings flattened (``rms_error_per_joint.shoulder``), ``exclude`` left out."""
    skip = frozenset(exclude)
    flat: dict[str, Any] = {}
    for key, value in metrics.items():
        if key in skip:
            continue
        if isinstance(value, Mapping):
            for sub, inner in flatten_metrics(value, ()).items():
                flat[f"{key}.{sub}"] = inner
        else:
            flat[key] = value
    return flat


@dataclass(frozen=True)
class Measurement:
    """A suite run of one case: its flat metrics, the full metrics and the wall time [s]."""

    case: GoldenCase
    metrics: dict[str, Any]
    raw_metrics: dict[str, Any]
    wall_time_s: float
    warnings: tuple[str, ...] = ()  # the run's hints (trackctl.scenario.hints)


def measure(case: GoldenCase, progress: Callable[[float], None] | None = None) -> Measurement:
    """Run ``case`` in-process (no files written) and flatten its metrics."""
    from trackctl.run import run_scenario

    start = time.perf_counter()
    result = run_scenario(case.scenario_path, dict(case.overrides), rerun=False, progress=progress)
    wall = time.perf_counter() - start
    return Measurement(case, flatten_metrics(result.metrics), result.metrics, wall, tuple(result.warnings))


def versions() -> dict[str, str]:
    """Versions of the libraries the numbers depend on (stored for diagnosis)."""
    import mujoco
    import numpy

    return {"mujoco": str(mujoco.__version__), "numpy": str(numpy.__version__)}


# ---------------------------------------------------------------- comparing


@dataclass(frozen=True)
class Difference:
    """One metric that does not match: golden value ``old`` (None: absent) vs ``new`` (None: absent)."""

    key: str
    old: Any
    new: Any

    def describe(self) -> str:
        """``rms_error: 0.0716 -> 0.0717 (rel +1.4e-03)``."""
        if self.old is None:
            return f"{self.key}: not in the golden file (now {_show(self.new)})"
        if self.new is None:
            return f"{self.key}: no longer measured (golden {_show(self.old)})"
        text = f"{self.key}: {_show(self.old)} -> {_show(self.new)}"
        if _is_float(self.old) and _is_float(self.new) and self.old != 0 and math.isfinite(self.old):
            text += f" (rel {(self.new - self.old) / abs(self.old):+.2e})"
        return text


def _is_float(value: Any) -> bool:
    return isinstance(value, float) or (isinstance(value, int) and not isinstance(value, bool))


def _show(value: Any) -> str:
    return f"{value:.10g}" if isinstance(value, float) else repr(value)


def _matches(old: Any, new: Any, tolerance: Tolerance) -> bool:
    if isinstance(old, float) or isinstance(new, float):
        if not (_is_float(old) and _is_float(new)):
            return False
        return tolerance.accepts(float(old), float(new))
    return type(old) is type(new) and old == new


def compare_metrics(
    golden: Mapping[str, Any], actual: Mapping[str, Any], tolerance: Tolerance = TOLERANCE
) -> list[Difference]:
    """Every metric that differs beyond ``tolerance``, is missing, or is new."""
    diffs = [
        Difference(key, golden[key], actual.get(key))
        for key in golden
        if key not in actual or not _matches(golden[key], actual[key], tolerance)
    ]
    diffs += [Difference(key, None, actual[key]) for key in actual if key not in golden]
    return diffs


def exact_changes(golden: Mapping[str, Any], actual: Mapping[str, Any]) -> list[Difference]:
    """Every metric whose value changed at all (for ``--update``'s report)."""
    return compare_metrics(golden, actual, Tolerance(0.0, 0.0))


@dataclass(frozen=True)
class GoldenFile:
    """A parsed ``tests/golden/<name>.json``."""

    scenario: str
    overrides: Mapping[str, Any]
    versions: Mapping[str, str]
    metrics: Mapping[str, Any]


def read_golden(path: Path) -> GoldenFile:
    """Parse a golden file (ConfigError naming the file if it is malformed)."""
    try:
        raw = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise ConfigError(str(path), f"cannot read golden file: {exc}") from None
    if not isinstance(raw, dict) or not isinstance(raw.get("metrics"), dict):
        raise ConfigError(str(path), "not a golden file (expected a mapping with 'metrics')")
    return GoldenFile(
        str(raw.get("scenario", path.stem)),
        dict(raw.get("overrides") or {}),
        dict(raw.get("versions") or {}),
        raw["metrics"],
    )


def golden_mapping(measurement: Measurement) -> dict[str, Any]:
    """The JSON content of a golden file."""
    case = measurement.case
    return {
        "format": FORMAT_VERSION,
        "scenario": case.name,
        "overrides": dict(case.overrides),
        "sim_duration_s": measurement.raw_metrics.get("sim_time_s"),
        "versions": versions(),
        "metrics": measurement.metrics,
    }


# ---------------------------------------------------------------- check and update


@dataclass(frozen=True)
class CaseResult:
    """The check of one case."""

    case: GoldenCase
    status: Literal["ok", "mismatch", "missing"]
    differences: tuple[Difference, ...] = ()
    notes: tuple[str, ...] = ()
    wall_time_s: float = 0.0

    @property
    def ok(self) -> bool:
        """True if the metrics match the golden file."""
        return self.status == "ok"

    def report(self) -> str:
        """Lines for the terminal: the verdict, then each difference and note."""
        name = self.case.name
        if self.status == "missing":
            return (
                f"MISSING {name}: no golden file {self.case.golden_path}; "
                f"run `trackctl golden --update {name}`"
            )
        head = f"{'ok' if self.ok else 'FAIL':<8}{name}  ({self.wall_time_s:.2f} s)"
        lines = [head, *(f"    {d.describe()}" for d in self.differences), *(f"    {n}" for n in self.notes)]
        if not self.ok:
            lines.append(f"    if the change is intended: trackctl golden --update {name}")
        return "\n".join(lines)


def check_case(
    case: GoldenCase,
    measurement: Measurement | None = None,
    progress: Callable[[float], None] | None = None,
) -> CaseResult:
    """Run ``case`` (or use ``measurement``) and compare its metrics with its golden file."""
    if not case.golden_path.is_file():
        return CaseResult(case, "missing")
    golden = read_golden(case.golden_path)
    notes: list[str] = []
    overrides_changed = dict(golden.overrides) != dict(case.overrides)
    if overrides_changed:
        notes.append(
            f"golden file made with overrides {dict(golden.overrides)}, {DURATIONS_FILE} now gives "
            f"{dict(case.overrides)}"
        )
    m = measurement if measurement is not None else measure(case, progress)
    diffs = tuple(compare_metrics(golden.metrics, m.metrics))
    if diffs:
        now = versions()
        changed = {k: (v, now.get(k)) for k, v in golden.versions.items() if now.get(k) != v}
        notes += [f"golden file made with {k} {old}, this is {k} {new}" for k, (old, new) in changed.items()]
    if m.wall_time_s > SLOW_RUN_S:
        notes.append(f"slow ({m.wall_time_s:.0f} s): consider a shorter duration in {DURATIONS_FILE}")
    status: Literal["ok", "mismatch"] = "mismatch" if diffs or overrides_changed else "ok"
    return CaseResult(case, status, diffs, tuple(notes), m.wall_time_s)


@dataclass(frozen=True)
class UpdateResult:
    """A regenerated golden file: what changed."""

    case: GoldenCase
    created: bool
    changes: tuple[Difference, ...]
    wall_time_s: float

    def report(self) -> str:
        """Lines for the terminal: new, unchanged, or each change old -> new."""
        name = self.case.name
        if self.created:
            return f"new      {name}: wrote {self.case.golden_path}"
        if not self.changes:
            return f"same     {name}: unchanged"
        lines = [f"updated  {name}: {len(self.changes)} metric(s) changed"]
        lines += [f"    {d.describe()}" for d in self.changes]
        return "\n".join(lines)


def update_case(
    case: GoldenCase,
    measurement: Measurement | None = None,
    progress: Callable[[float], None] | None = None,
) -> UpdateResult:
    """Run ``case`` and (re)write its golden file; report every metric that changed."""
    m = measurement if measurement is not None else measure(case, progress)
    created = not case.golden_path.is_file()
    changes: list[Difference] = []
    if not created:
        old = read_golden(case.golden_path)
        changes = exact_changes(old.metrics, m.metrics)
        if dict(old.overrides) != dict(case.overrides):
            changes.insert(0, Difference("(overrides)", dict(old.overrides), dict(case.overrides)))
    case.golden_path.parent.mkdir(parents=True, exist_ok=True)
    text = json.dumps(golden_mapping(m), indent=2, allow_nan=True) + "\n"
    case.golden_path.write_text(text, encoding="utf-8")
    return UpdateResult(case, created, tuple(changes), m.wall_time_s)


# ---------------------------------------------------------------- the README table


def markdown_table(golden_dir: Path | None = None, names: Iterable[str] | None = None) -> str:
    """A Markdown table of the scenarios with a golden file: robot, controller, duration, errors."""
    directory = golden_dir if golden_dir is not None else default_golden_dir()
    wanted = set(names) if names else None
    rows = [
        "| scenario | robot | controller | duration [s] | RMS error | max \\|error\\| | final error "
        "| ee RMS error [m] |",
        "|---|---|---|---:|---:|---:|---:|---:|",
    ]
    for path in sorted(directory.glob("*.json")):
        if wanted is not None and path.stem not in wanted:
            continue
        g = read_golden(path)
        m = g.metrics
        duration = m.get("sim_time_s")
        cells = [
            f"`{path.stem}`",
            str(m.get("robot", "")),
            f"`{m.get('controller', '')}`",
            f"{duration:g}" if isinstance(duration, float) else "",
            *(_sci(m.get(k)) for k in ("rms_error", "max_abs_error", "final_error", "ee_rms_error")),
        ]
        if m.get("status") not in (None, "ok"):
            cells[0] += f" ({m['status']})"
        rows.append("| " + " | ".join(cells) + " |")
    rows.append("")
    rows.append(
        "Joint errors q_d − q over all joints and samples, in rad (m for slide joints); ee RMS error: "
        "|x_d − x| of the `ee` site (x_d from the task-space reference or the forward kinematics of q_d; "
        "— where not measured). "
        "From `tests/golden/`: regenerate with `trackctl golden --update`, then `trackctl golden --markdown`."
    )
    return "\n".join(rows)


#: The bound ``trackctl golden --check-step`` holds every shipped scenario to: the integrator's share of
#: each tracking metric [-] (:func:`trackctl.run.integration_error`).
STEP_SHARE_MAX = 0.1


def step_check_rows(names: Iterable[str] | None = None) -> list[tuple[str, float, str, dict[str, float]]]:
    """Every shipped scenario (or ``names``) run as shipped and again at half its step: (name, timestep
    [s], integrator, the integrator's share of each tracking metric)."""
    from trackctl.run import run_scenario

    out: list[tuple[str, float, str, dict[str, float]]] = []
    for name in names or sorted(scenario_paths()):
        result = run_scenario(name, rerun=False, check_step=True)
        check = result.metrics.get("integration_error", {"metrics": {}})
        shares = {k: float(m["share"]) for k, m in check["metrics"].items()}
        sim = result.scenario.sim
        out.append((name, sim.timestep, sim.integrator, shares))
    return out


def step_check_markdown(rows: Sequence[tuple[str, float, str, dict[str, float]]]) -> str:
    """The rows of :func:`step_check_rows` as a Markdown table (docs/analysis.md)."""
    keys = ("rms_error", "max_abs_error", "ee_rms_error", "ee_max_error")
    lines = [
        "| scenario | timestep [s] | integrator | " + " | ".join(f"`{k}`" for k in keys) + " |",
        "|---|---:|---|" + "---:|" * len(keys),
    ]
    for name, h, integrator, shares in rows:
        cells = [f"{100 * shares[k]:.1f} %" if k in shares else "—" for k in keys]
        lines.append(f"| `{name}` | {h:g} | {integrator} | " + " | ".join(cells) + " |")
    over = sum(v > STEP_SHARE_MAX for *_, shares in rows for v in shares.values())
    verdict = (
        f"every one is under {100 * STEP_SHARE_MAX:g} %"
        if not over
        else f"{over} of them over {100 * STEP_SHARE_MAX:g} %"
    )
    lines.append("")
    lines.append(
        "The integrator's share of each metric (`trackctl run --check-step`: the run again at half the step, "
        f"Richardson sample by sample); {verdict}. Regenerate with `trackctl golden --check-step`."
    )
    return "\n".join(lines)


def _sci(value: Any) -> str:
    return f"{value:.3e}" if isinstance(value, float) else "—"


# ---------------------------------------------------------------- the command


def run_golden(
    names: Sequence[str] = (),
    *,
    update: bool = False,
    markdown: bool = False,
    golden_dir: Path | None = None,
    quiet: bool = False,
) -> int:
    """``trackctl golden``: check (exit code 4 on a failure), ``--update`` or ``--markdown``."""
    from trackctl.output.progress import ProgressBar

    directory = golden_dir if golden_dir is not None else default_golden_dir()
    if markdown and not update:
        print(markdown_table(directory, names or None))
        return 0
    cases = golden_cases(names or None, directory)
    failed: list[str] = []
    with ProgressBar(len(cases), label="golden", unit="runs", enabled=False if quiet else None) as bar:
        for i, case in enumerate(cases):
            bar.describe(case.name)
            progress = bar.callback(offset=i)
            if update:
                updated = update_case(case, progress=progress)
                text, ok = updated.report(), True
            else:
                checked = check_case(case, progress=progress)
                text, ok = checked.report(), checked.ok
            bar.close()  # erase the bar before printing; it is redrawn on the next update
            if not ok:
                failed.append(case.name)
            if not ok or not quiet:
                print(text)
    stale = stale_entries(directory)
    if update and not names:
        for path in sorted(directory.glob("*.json")):
            if path.stem not in scenario_paths():
                path.unlink()
                print(f"removed  {path.name}: no scenario {path.stem}")
        stale = stale_entries(directory)
    for entry in stale:
        print(f"STALE    {entry}: remove it (`trackctl golden --update` removes stale golden files)")
    if markdown:
        print(markdown_table(directory))
    if update:
        return 0
    if not quiet or failed or stale:
        print(
            f"golden: {len(cases) - len(failed)}/{len(cases)} scenario(s) match {directory}"
            + (f"; failed: {', '.join(failed)}" if failed else "")
            + (f"; {len(stale)} stale entr{'y' if len(stale) == 1 else 'ies'}" if stale else "")
        )
    return 4 if failed or stale else 0
