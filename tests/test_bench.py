"""``trackctl bench`` runs and reports sane numbers (the speed itself is judged from its output)."""

from __future__ import annotations

import json
import math

import pytest

from trackctl.bench.loop import cases, main
from trackctl.cli.main import main as cli_main


def test_quick_bench_reports_positive_finite_numbers(tmp_path, capsys):
    path = tmp_path / "bench.json"
    code = main(["--quick", "--steps", "60", "--repeats", "1", "--robots", "ur5", "--no-contacts",
                 "--controllers", "pd,cartesian_decoupled", "--json", str(path), "--quiet"])  # fmt: skip
    assert code == 0
    out = capsys.readouterr().out
    assert "nproc" in out and "| ur5 | pd |" in out and "| ur5 | pd engine |" in out
    payload = json.loads(path.read_text())
    assert payload["machine"]["nproc"] >= 1 and payload["steps"] == 60
    labels = [row["label"] for row in payload["cases"]]
    assert labels == ["pd", "pd engine", "cartesian_decoupled"]
    for row in payload["cases"]:
        assert not row["diverged"]
        for key in ("raw_s", "loop_s", "bare_s", "logged_s", "ratio", "real_time_factor"):
            for stat in ("median", "q1", "q3", "min", "max"):
                value = row[key][stat]
                assert math.isfinite(value) and value > 0, (row["label"], key, stat, value)


def test_cli_bench_subcommand(tmp_path, capsys):
    assert cli_main(["bench", "--quick", "--steps", "40", "--repeats", "1", "--robots", "panda",
                     "--controllers", "computed_torque", "--quiet", "--no-contacts"]) == 0  # fmt: skip
    assert "| panda | computed_torque |" in capsys.readouterr().out


def test_bench_table_covers_the_issue_cases():
    table = cases(["ur5", "panda"], ["pd", "pd_gravity", "computed_torque", "cartesian_decoupled"], 100)
    assert {(c.robot, c.controller) for c in table} == {
        (r, c)
        for r in ("ur5", "panda")
        for c in ("pd", "pd_gravity", "computed_torque", "cartesian_decoupled")
    }
    for case in table:
        assert case.scenario["sim"]["control_period"] == case.scenario["sim"]["timestep"]


def test_bad_selection_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as info:
        main(["--robots", "kuka"])
    assert info.value.code == 2
    assert "--robots" in capsys.readouterr().err


def test_sweep_scaling_benchmark_runs_and_reports(capsys):
    """``python -m trackctl.bench.sweep`` at its smallest size: both pool sizes, same rows, a verdict."""
    from trackctl.bench.sweep import main as sweep_main

    assert sweep_main(["--no-command", "--cases", "16", "--duration", "1", "--repeats", "1", "--no-ray"]) == 0
    out = capsys.readouterr().out
    assert "| local pool, 1 worker |" in out and "| local pool, 2 workers |" in out
    assert "speed-up 2 workers / 1 worker:" in out
    assert "identical result rows on every backend (wall times aside): yes" in out
    assert "whole-command" not in out


def test_sweep_benchmark_measures_the_whole_command_against_the_host_limit(capsys):
    """Part 1 once: the shipped sweep as a command at 1 and 2 workers, the raw mj_step loops, the ratios."""
    from trackctl.bench.sweep import main as sweep_main

    code = sweep_main(["--no-scaling", "--command-repeats", "1", "--raw-seconds", "0.2", "--settle", "0"])
    assert code == 0
    out = capsys.readouterr().out
    assert "| --workers 1 |" in out and "| --workers 2 |" in out
    values = {}
    names = (
        "whole-command speed-up 2 vs 1 workers",
        "case-execution speed-up 2 vs 1 workers",
        "host parallel limit (two raw mj_step loops / one)",
        "case-execution speed-up / host limit",
    )
    for name in names:
        line = next(line for line in out.splitlines() if line.startswith(name + ": "))
        values[name] = float(line.split(": ", 1)[1].split("×")[0].split(" ")[0])
    assert all(math.isfinite(v) and v > 0 for v in values.values()), values
    assert "(target >= 1.6×:" in out and "(target >= 0.9:" in out


def test_quick_measures_the_same_runs_with_fewer_repeats():
    import argparse

    from trackctl.bench import loop

    parser = argparse.ArgumentParser()
    loop.add_arguments(parser)
    full, quick = loop.settings(parser.parse_args([])), loop.settings(parser.parse_args(["--quick"]))
    assert full == (loop.DEFAULT_STEPS, loop.DEFAULT_REPEATS)
    assert quick == (loop.DEFAULT_STEPS, loop.QUICK_REPEATS) and loop.QUICK_REPEATS >= 3  # a spread needs 3


def test_an_overhead_below_the_noise_is_never_printed_negative():
    from trackctl.bench.loop import noise, overhead

    assert overhead({"median": -0.03, "q1": -0.08, "q3": 0.02}) == "≈ 0 % (±5.0)"
    assert overhead({"median": 0.161, "q1": 0.15, "q3": 0.17}) == "+16.1 % (±1.0)"
    assert noise({"median": 2.0, "q1": 1.9, "q3": 2.1}, 3) == pytest.approx(0.05)
    assert noise({"median": 2.0, "q1": 1.9, "q3": 2.1}, 2) is None  # two repeats tell no spread
    assert noise({"median": 0.0, "q1": 0.0, "q3": 0.0}, 5) is None
