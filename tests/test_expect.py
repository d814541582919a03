"""``expect:`` bounds: validated at load, checked after the run, exit 4 naming every failed bound."""

from __future__ import annotations

import math

import pytest
import yaml
from conftest import BLOWUP

from trackctl import run_scenario
from trackctl.cli.main import main
from trackctl.errors import ConfigError
from trackctl.run import build_simulation
from trackctl.scenario.expect import METRICS, Bound, Expectations, check, parse_expect
from trackctl.scenario.schema import builtin_scenarios_dir, dump_yaml, load_scenario


def scenario(expect: dict, duration: float = 0.1) -> dict:
    """single_joint_step, shortened, with an ``expect:`` block."""
    raw = yaml.safe_load((builtin_scenarios_dir() / "single_joint_step.yaml").read_text(encoding="utf-8"))
    raw["sim"]["duration"] = duration
    raw["output"] = {"rerun": False}
    raw["expect"] = expect
    return raw


class Proc:
    """The outcome of an in-process ``trackctl`` call (faster than a subprocess)."""

    def __init__(self, capsys: pytest.CaptureFixture[str], *args: str) -> None:
        self.returncode = main(list(args))
        captured = capsys.readouterr()
        self.stdout, self.stderr = captured.out, captured.err


@pytest.fixture
def cli(capsys):
    return lambda *args: Proc(capsys, *args)


def write(tmp_path, raw: dict):
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    return path


def test_parse_keys_into_typed_bounds():
    exp = parse_expect({"rms_error_max": 0.1, "max_abs_error_max": 1, "sim_steps_min": 10})
    assert exp.bounds == (
        Bound("rms_error", "max", 0.1),
        Bound("max_abs_error", "max", 1.0),
        Bound("sim_steps", "min", 10.0),
    )
    assert exp.to_mapping() == {"rms_error_max": 0.1, "max_abs_error_max": 1.0, "sim_steps_min": 10.0}
    assert not Expectations() and exp


@pytest.mark.parametrize(
    ("raw", "message"),
    [
        ({"rms_error": 1}, "expect.rms_error: expected <metric>_max or <metric>_min"),
        ({"rms_error_max": "small"}, "expect.rms_error_max: expected a number"),
        ({"rms_error_min": 2, "rms_error_max": 1}, "expect.rms_error_min: 2 is above rms_error_max"),
        ([1, 2], "expect: expected a mapping"),
    ],
)
def test_invalid_bounds_are_config_errors_naming_the_field(raw, message):
    with pytest.raises(ConfigError) as err:
        parse_expect(raw)
    assert message in str(err.value)


def test_unknown_metric_lists_every_valid_one_before_anything_runs():
    with pytest.raises(ConfigError) as err:
        build_simulation(load_scenario(scenario({"peak_volts_max": 3})))
    assert err.value.field == "expect.peak_volts_max"
    for name in METRICS:
        assert name in err.value.message


def test_a_controllers_declared_metrics_may_be_bounded():
    raw = {
        "robot": {"model": "ur5"},
        "drives": {"default": {"mode": "torque"}},
        "sim": {"duration": 0.1},
        "trajectory": {"type": "line", "offset": [0.0, 0.0, 0.01], "duration": 0.1},
        "controller": {"type": "cartesian_decoupled"},
        "expect": {"singular_fraction_max": 0.0, "min_task_eigenvalue_min": 1e-3},
    }
    assert run_scenario(raw).check_expectations().passed
    raw["controller"] = {"type": "cartesian_pd"}  # declares no such metric
    with pytest.raises(
        ConfigError, match=r"expect\.singular_fraction_max: unknown metric 'singular_fraction'"
    ):
        build_simulation(load_scenario(raw))


def test_check_inclusive_bounds_nan_and_missing_fail():
    exp = parse_expect(
        {"rms_error_max": 0.5, "peak_voltage_min": 10, "final_error_max": 1, "ee_rms_error_max": 1}
    )
    report = check(exp, {"rms_error": 0.5, "peak_voltage": 9.0, "final_error": math.nan})
    assert [r.passed for r in report.results] == [True, False, False, False]
    assert report.results[3].value is None
    assert [r.bound.key for r in report.failed] == ["peak_voltage_min", "final_error_max", "ee_rms_error_max"]
    message = report.failure_message()
    assert message.startswith("3 expectations failed: peak_voltage_min (peak_voltage = 9")
    assert "ee_rms_error_max (not measured" in message


def test_resolved_scenario_keeps_the_bounds():
    s = load_scenario(scenario({"rms_error_max": 0.3}))
    again = load_scenario(yaml.safe_load(dump_yaml(s.to_mapping())))
    assert again.expect == s.expect
    assert "expect" not in load_scenario("single_joint_step").to_mapping()


def test_failed_bounds_exit_4_naming_each(tmp_path, cli):
    raw = scenario({"rms_error_max": 1e-6, "peak_voltage_max": 1.0, "max_abs_error_max": 10.0})
    proc = cli("run", str(write(tmp_path, raw)), "--out", str(tmp_path / "run"))
    assert proc.returncode == 4, proc.stderr
    assert "2 expectations failed: rms_error_max (rms_error = " in proc.stderr
    assert "peak_voltage_max (peak_voltage = " in proc.stderr
    assert "max_abs_error_max" not in proc.stderr
    # each bound is printed with its measured value and verdict
    lines = {line.split()[0]: line for line in proc.stdout.splitlines() if line.split()}
    assert lines["rms_error_max"].endswith("FAIL") and "rms_error <= 1e-06 rad" in lines["rms_error_max"]
    assert lines["max_abs_error_max"].endswith("pass")
    assert (tmp_path / "run" / "metrics.json").is_file(), "outputs are written even when a bound fails"


def test_passing_bounds_exit_0(tmp_path, cli):
    raw = scenario({"rms_error_max": 1.0, "sim_steps_min": 200, "saturated_fraction_max": 0.0})
    proc = cli("run", str(write(tmp_path, raw)), "--out", str(tmp_path / "run"))
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.count(" pass") == 3 and "FAIL" not in proc.stdout


def test_unknown_metric_exits_2_before_running(tmp_path, cli):
    proc = cli("run", str(write(tmp_path, scenario({"rms_eror_max": 1.0}))), "--out", str(tmp_path / "run"))
    assert proc.returncode == 2
    assert "expect.rms_eror_max: unknown metric 'rms_eror'; valid metrics:" in proc.stderr
    assert not (tmp_path / "run").exists()


def test_divergence_takes_precedence_over_failed_bounds(tmp_path, cli):
    raw = {**BLOWUP, "output": {"rerun": False}, "expect": {"rms_error_max": 1e-9}}
    proc = cli("run", str(write(tmp_path, raw)), "--out", str(tmp_path / "run"))
    assert proc.returncode == 3
    assert "rms_error_max" in proc.stderr and "diverged at t = " in proc.stderr
