"""Golden regression suite: every shipped scenario's metrics match tests/golden/<name>.json.

Each scenario runs once at the duration of tests/golden/durations.yaml (``full`` for all of them
today) and is compared with its golden file within trackctl.output.golden.TOLERANCE (rtol 1e-6,
atol 1e-9; integers and strings exact; wall-clock metrics excluded). A second run of the same
scenario must reproduce the first bit for bit. A scenario without a golden file fails with the
command that creates it. Regenerate on purpose: ``trackctl golden --update [NAME ...]``.
"""

from __future__ import annotations

import json
import math
import shutil

import pytest

from trackctl.cli.main import main
from trackctl.output import golden
from trackctl.run import make_controller
from trackctl.scenario.build import build_robot
from trackctl.scenario.expect import METRICS
from trackctl.scenario.schema import load_scenario

SCENARIOS = list(golden.scenario_paths())
_RUNS: dict[str, golden.Measurement] = {}


def measured(name: str) -> golden.Measurement:
    """The suite's run of ``name`` (once per session)."""
    if name not in _RUNS:
        [case] = golden.golden_cases([name])
        _RUNS[name] = golden.measure(case)
    return _RUNS[name]


@pytest.mark.parametrize("name", SCENARIOS)
def test_metrics_match_the_golden_file(name):
    [case] = golden.golden_cases([name])
    if not case.golden_path.is_file():
        pytest.fail(
            f"scenario {name} has no golden file {case.golden_path}: run `trackctl golden --update {name}` "
            "(and commit the file)"
        )
    result = golden.check_case(case, measured(name))
    assert result.ok, result.report()


@pytest.mark.parametrize("name", SCENARIOS)
def test_a_shipped_scenario_runs_its_whole_trajectory_within_the_joint_ranges(name):
    """No hint: the trajectory ends within the run, the reference stays in every joint's range."""
    assert measured(name).warnings == ()


@pytest.mark.parametrize("name", SCENARIOS)
def test_same_scenario_and_seed_give_identical_metrics(name):
    first = measured(name)
    again = golden.measure(first.case)
    assert golden.exact_changes(first.metrics, again.metrics) == []


@pytest.mark.parametrize("name", SCENARIOS)
def test_every_scalar_metric_can_be_bounded_by_expect(name):
    """A new scalar metric in metrics.json must be declared: the run's own in
    trackctl.scenario.expect.METRICS, a controller's by its metric_units()."""
    scalars = {
        k
        for k, v in measured(name).raw_metrics.items()
        if isinstance(v, int | float) and not isinstance(v, bool)
    }
    scenario = load_scenario(golden.scenario_paths()[name])
    declared = make_controller(scenario, build_robot(scenario)).metric_units()
    undeclared = scalars - set(METRICS) - set(declared) - {"diverged_at_s"}
    assert not undeclared, f"declare {sorted(undeclared)} in METRICS or the controller's metric_units()"


@pytest.mark.parametrize("name", SCENARIOS)
def test_the_integrator_makes_under_a_tenth_of_every_shipped_error(name):
    """#15: every shipped scenario's step is small enough that MuJoCo's first-order integrator makes
    under 10 % of each tracking metric it reports (the run again at h/2, Richardson sample by sample:
    trackctl.run.integration_error). A scenario over it needs a smaller sim.timestep."""
    [(_, h, _, shares)] = golden.step_check_rows([name])
    assert shares, "no tracking metric was checked"
    over = {k: round(v, 3) for k, v in shares.items() if v > golden.STEP_SHARE_MAX}
    assert not over, f"{name} at h = {h:g} s: the integrator's share {over}; halve sim.timestep"


def test_no_stale_golden_files():
    assert golden.stale_entries() == [], "remove them, or run `trackctl golden --update`"


#: Physics steps a golden run may take (~4 s of wall time on 2 cores here): the work, not its wall time,
#: which a loaded machine stretches several times over.
STEP_BUDGET = 600_000


def test_suite_fits_its_step_budget():
    """Each run is within the per-run budget that keeps the suite under ~3 minutes on 2 cores."""
    heavy = {
        n: m.raw_metrics["sim_steps"] for n, m in _RUNS.items() if m.raw_metrics["sim_steps"] > STEP_BUDGET
    }
    assert not heavy, f"shorten these in tests/golden/durations.yaml (physics steps): {heavy}"


# ---------------------------------------------------------------- the comparison itself


def test_tolerance_relative_absolute_nan_and_exact_types():
    tol = golden.TOLERANCE
    assert tol.accepts(1.0, 1.0 + 0.5e-6) and not tol.accepts(1.0, 1.0 + 2e-6)
    assert tol.accepts(0.0, 5e-10) and not tol.accepts(0.0, 5e-9)
    assert tol.accepts(math.nan, math.nan) and not tol.accepts(math.nan, 0.0)
    assert tol.accepts(math.inf, math.inf) and not tol.accepts(math.inf, 1e300)
    diffs = golden.compare_metrics(
        {"sim_steps": 200, "status": "ok", "rms_error": 0.1, "gone": 1.0},
        {"sim_steps": 201, "status": "ok", "rms_error": 0.1 * (1 + 1e-9), "new": 2.0},
    )
    assert [d.key for d in diffs] == ["sim_steps", "gone", "new"]
    assert "no longer measured" in diffs[1].describe() and "not in the golden file" in diffs[2].describe()


def test_flatten_and_exclusions():
    flat = golden.flatten_metrics(
        {"rms_error": 1.0, "rms_error_per_joint": {"a": 2.0}, "timing": {"wall_time_s": 3.0}}
    )
    assert flat == {"rms_error": 1.0, "rms_error_per_joint.a": 2.0}


# ---------------------------------------------------------------- the command


@pytest.fixture
def golden_dir(tmp_path):
    """A copy of the golden files of two scenarios, with a shortened duration table."""
    d = tmp_path / "golden"
    d.mkdir()
    (d / "durations.yaml").write_text("default: full\nscenarios:\n  single_joint_step: 0.1\n")
    return d


def run(capsys, *args: str) -> tuple[int, str]:
    code = main(["golden", *args])
    return code, capsys.readouterr().out


def test_missing_golden_file_names_the_update_command(golden_dir, capsys):
    code, out = run(capsys, "--dir", str(golden_dir), "single_joint_step")
    assert code == 4
    assert "run `trackctl golden --update single_joint_step`" in out


def test_update_then_check_then_detect_a_change(golden_dir, capsys):
    code, out = run(capsys, "--update", "--dir", str(golden_dir), "single_joint_step")
    assert code == 0 and "new      single_joint_step" in out
    data = json.loads((golden_dir / "single_joint_step.json").read_text())
    assert data["overrides"] == {"sim.duration": 0.1} and data["metrics"]["sim_steps"] == 200
    assert "wall_time_s" not in data["metrics"] and "rms_error_per_joint.joint" in data["metrics"]

    code, out = run(capsys, "--dir", str(golden_dir), "single_joint_step")
    assert code == 0 and out.startswith("ok      single_joint_step")

    old = data["metrics"]["rms_error"]
    data["metrics"]["rms_error"] = old * 1.01
    (golden_dir / "single_joint_step.json").write_text(json.dumps(data))
    code, out = run(capsys, "--dir", str(golden_dir), "single_joint_step")
    assert code == 4
    assert f"rms_error: {old * 1.01:.10g} -> {old:.10g} (rel " in out
    assert "trackctl golden --update single_joint_step" in out

    code, out = run(capsys, "--update", "--dir", str(golden_dir), "single_joint_step")
    assert code == 0 and "updated  single_joint_step: 1 metric(s) changed" in out
    assert f"rms_error: {old * 1.01:.10g} -> {old:.10g}" in out
    code, out = run(capsys, "--update", "--dir", str(golden_dir), "single_joint_step")
    assert "same     single_joint_step: unchanged" in out


def test_changed_duration_table_is_a_mismatch(golden_dir, capsys):
    run(capsys, "--update", "--dir", str(golden_dir), "single_joint_step")
    (golden_dir / "durations.yaml").write_text("scenarios:\n  single_joint_step: 0.2\n")
    code, out = run(capsys, "--dir", str(golden_dir), "single_joint_step")
    assert code == 4 and "golden file made with overrides {'sim.duration': 0.1}" in out


def test_stale_golden_file_fails_the_check(golden_dir, capsys):
    shutil.copy(golden.default_golden_dir() / "single_joint_step.json", golden_dir / "no_such_scenario.json")
    (golden_dir / "single_joint_step.json").unlink(missing_ok=True)
    run(capsys, "--update", "--dir", str(golden_dir), "single_joint_step")
    code, out = run(capsys, "--dir", str(golden_dir), "single_joint_step")
    assert code == 4 and "STALE    no_such_scenario.json" in out


def test_bad_duration_table_is_invalid_input(golden_dir, capsys):
    (golden_dir / "durations.yaml").write_text("scenarios:\n  single_joint_step: -1\n")
    assert main(["golden", "--dir", str(golden_dir), "single_joint_step"]) == 2
    assert "scenarios.single_joint_step: must be > 0 s or 'full'" in capsys.readouterr().err
    assert main(["golden", "nope"]) == 2


def test_markdown_table_from_the_golden_files(capsys):
    code, out = run(capsys, "--markdown")
    assert code == 0
    lines = out.splitlines()
    assert lines[0].startswith("| scenario | robot | controller | duration [s] | RMS error |")
    for name in SCENARIOS:
        path = golden.default_golden_dir() / f"{name}.json"
        if path.is_file():
            metrics = json.loads(path.read_text())["metrics"]
            [row] = [line for line in lines if line.startswith(f"| `{name}` |")]
            assert f"| {metrics['robot']} | `{metrics['controller']}` |" in row
            assert f"{metrics['rms_error']:.3e}" in row
