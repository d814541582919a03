"""``trackctl bench --targets``: each figure judged against its target as the issue states it, the
parts wired to the benchmarks that measure them (the speed itself is judged from its output)."""

from __future__ import annotations

import dataclasses
import math

import pytest

from trackctl.bench import targets
from trackctl.bench.sweep import CommandRuns, speedups
from trackctl.bench.targets import Figure, Settings, table


def test_a_ceiling_is_met_at_the_target_and_a_strict_one_is_not():
    assert Figure("loop", (1.4, 1.5, 1.6), 1.5).met  # the median is the target: ≤ 1.5 holds
    assert not Figure("loop", (1.49, 1.51, 1.52), 1.5).met
    assert Figure("report", (1.49,), 1.5, strict=True).met
    assert not Figure("report", (1.5,), 1.5, strict=True).met  # "under 1.5 s"


def test_a_floor_is_met_from_the_target_up():
    assert Figure("speed-up", (1.6,), 1.6, floor=True).met
    assert not Figure("speed-up", (1.59,), 1.6, floor=True).met


def test_an_alternative_meets_a_figure_its_own_target_misses():
    ratio = Figure("", (2.9,), 3.0, unit="× `import yaml`")
    slow = Figure("`trackctl list`", (0.3,), 0.25, unit=" s", strict=True, alternative=ratio)
    assert slow.met  # 0.3 s is not under 0.25 s, but 2.9× import yaml is within 3×
    both_miss = dataclasses.replace(slow, alternative=dataclasses.replace(ratio, values=(3.2,)))
    assert not both_miss.met
    assert slow.target_text() == "< 0.25 s or ≤ 3× `import yaml`"
    assert slow.measured_text() == "0.3 s; 2.9× `import yaml`"


def test_the_table_says_what_is_met_missed_and_not_measured():
    figures = [
        Figure("a", (1.0, 1.2, 1.1), 1.15, unit="×"),
        Figure("b", (1.3,), 1.15, unit="×"),
        Figure("c, 500 s", (), 0.3),
    ]
    text = table(figures)
    assert "| a | ≤ 1.15× | 1.1× (1–1.2) | yes |" in text
    assert "| b | ≤ 1.15× | 1.3× | NO |" in text
    assert "| c, 500 s | ≤ 0.3 | not measured | not measured |" in text
    assert text.splitlines()[-1] == "1 of 2 measured figures meet their target (1 not measured)"


def test_the_loop_part_runs_the_issues_eight_python_cases():
    cases = targets.loop_cases()
    assert {(c.robot, c.controller) for c in cases} == {
        (r, c) for r in ("ur5", "panda") for c in targets.LOOP_TARGETS
    }
    assert all(c.label == c.controller for c in cases) and len(cases) == 8  # no engine-side variant
    assert targets.LOOP_TARGETS == {
        "pd": 1.5, "pd_gravity": 1.8, "computed_torque": 2.0, "cartesian_decoupled": 4.5,
    }  # fmt: skip


def test_sweep_speedups_are_ratios_of_the_medians():
    def run(wall: float, cases: float) -> dict[str, float]:
        return {"wall_s": wall, "cases_s": cases, "other_cpu_s": 0.0}

    found = CommandRuns("s")
    found.runs = {1: [run(10.0, 8.0), run(12.0, 9.0), run(11.0, 8.5)],
                  2: [run(6.0, 4.2), run(7.0, 4.8), run(6.5, 4.5)]}  # fmt: skip
    found.alone = [100.0, 100.0, 100.0]
    found.pairs = [[95.0, 95.0], [90.0, 100.0], [99.0, 99.0]]
    found.raw_other = [0.0, 0.0, 0.0]
    figures = speedups(found)
    assert figures.command == pytest.approx(11.0 / 6.5)
    assert figures.cases == pytest.approx(8.5 / 4.5)
    assert figures.limit == pytest.approx(1.9)  # the median of 1.9, 1.9, 1.98
    assert figures.share == pytest.approx((8.5 / 4.5) / 1.9)
    assert figures.fixed == {1: pytest.approx(2.5), 2: pytest.approx(2.0)}
    assert speedups(found, [0]).command == pytest.approx(10.0 / 6.0)


def test_start_up_is_timed_in_fresh_processes_against_import_yaml():
    help_, listing = targets.startup_figures(1)
    for figure in (help_, listing):
        assert len(figure.values) == 1 and 0.0 < figure.values[0] < 30.0
        assert figure.alternative is not None and figure.alternative.values[0] > 0.0
        assert figure.target == 0.25 and figure.alternative.target == 3.0


def test_the_report_is_timed_after_a_run_in_a_fresh_process():
    (figure,) = targets.report_figures(1, ("single_joint_step",))
    assert figure.name == "`--report` (report.png), single_joint_step"
    assert len(figure.values) == 1 and math.isfinite(figure.values[0]) and figure.values[0] > 0.0


def test_the_cli_passes_each_parts_repeats(monkeypatch, capsys):
    from trackctl.cli.main import main as cli_main

    seen: list[Settings] = []

    def benchmark(settings: Settings) -> list[Figure]:
        seen.append(settings)
        return []

    monkeypatch.setattr(targets, "benchmark", benchmark)
    assert cli_main(["bench", "--targets", "--quiet"]) == 0
    assert cli_main(["bench", "--targets", "--quick", "--repeats", "5"]) == 0
    assert seen[0] == Settings(quiet=True) and seen[0].long > 0  # the 500 s rows
    assert seen[1] == dataclasses.replace(Settings.quick(), loop=5) and seen[1].long == 0


def test_the_figures_are_written_as_json(tmp_path):
    import json

    ratio = Figure("", (2.0,), 3.0)
    figures = [Figure("a", (1.0, 1.2), 1.15, unit="×"), Figure("b", (), 0.3, alternative=ratio)]
    targets.write_json(figures, tmp_path / "t.json")
    rows = json.loads((tmp_path / "t.json").read_text())["figures"]
    assert [r["name"] for r in rows] == ["a", "b"]
    assert rows[0]["values"] == [1.0, 1.2] and rows[0]["median"] == 1.1 and rows[0]["met"] is True
    assert rows[1]["median"] is None and rows[1]["met"] is False and rows[1]["alternative"]["target"] == 3.0


def test_the_loop_benchmarks_choices_are_refused_with_targets(capsys):
    from trackctl.cli.main import main as cli_main

    assert cli_main(["bench", "--targets", "--robots", "ur5", "--end-to-end"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("trackctl: error: --targets:")
    assert "not --end-to-end, --robots" in err[0]
