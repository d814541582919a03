"""The progress bar: silent off a terminal and with --quiet; drawn on a (fake) terminal after a delay."""

from __future__ import annotations

import io

from trackctl.cli.main import main
from trackctl.output.progress import ProgressBar, format_rate
from trackctl.run import run_scenario
from trackctl.scenario.schema import load_scenario


class FakeTTY(io.StringIO):
    """A text stream that claims to be a terminal."""

    encoding = "utf-8"

    def isatty(self) -> bool:
        return True


class Clock:
    """A clock the test advances by hand."""

    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def test_silent_when_the_stream_is_not_a_terminal():
    stream = io.StringIO()
    clock = Clock()
    bar = ProgressBar(10.0, label="x", stream=stream, clock=clock, delay=0.0, interval=0.0)
    assert not bar.enabled
    for k in range(10):
        clock.now += 1.0
        bar.update(k)
    bar.close()
    assert stream.getvalue() == ""


def test_silent_with_quiet_even_on_a_terminal(monkeypatch):
    stream = FakeTTY()
    bar = ProgressBar.for_scenario(load_scenario("single_joint_step"), quiet=True, stream=stream)
    assert not bar.enabled
    monkeypatch.setattr("sys.stderr", FakeTTY())
    assert ProgressBar(1.0).enabled
    monkeypatch.setenv("TERM", "dumb")
    assert not ProgressBar(1.0).enabled


def test_renders_on_a_fake_terminal_after_the_delay():
    stream, clock = FakeTTY(), Clock()
    bar = ProgressBar(
        2.0,
        label="ur5",
        unit="s",
        rate_scale=2000.0,
        rate_unit="steps/s",
        stream=stream,
        clock=clock,
        delay=1.0,
    )
    bar.fraction(0.0)  # the loop starts: the rate is measured from here
    clock.now += 0.5
    bar.fraction(0.25)
    assert stream.getvalue() == "", "nothing during the first second"
    clock.now += 1.0  # 1.5 s in, 1.5 s of simulated time done in 1.5 s of work
    bar.fraction(0.75)
    text = stream.getvalue()
    assert text.startswith("\rur5 [")
    assert " 75%" in text and "1.50/2.00 s" in text
    assert "2k steps/s" in text  # 1 simulated s per s at 2000 steps per simulated s
    assert "ETA 0.5 s" in text
    assert "█" in text and "░" in text
    clock.now += 0.01
    bar.fraction(0.8)
    assert stream.getvalue() == text, "redrawn at most every interval"
    bar.close()
    assert stream.getvalue().endswith("\r" + " " * (len(text) - 1) + "\r"), "the line is erased"


def test_batch_callback_and_note():
    stream, clock = FakeTTY(), Clock()
    bar = ProgressBar(4, label="golden", unit="runs", stream=stream, clock=clock, delay=0.0, interval=0.0)
    bar.describe("ur5_quintic_pd")
    report = bar.callback(offset=2)
    report(0.0)
    clock.now += 1.0
    report(0.5)
    assert bar.done == 2.5
    line = stream.getvalue().rsplit("\r", 1)[-1]
    assert "2.50/4.00 runs" in line and line.rstrip().endswith("ur5_quintic_pd")
    assert len(bar.render(width=60)) <= 59


def test_ascii_fallback_and_rates():
    class Latin(FakeTTY):
        encoding = "latin-1"

    stream, clock = Latin(), Clock()
    bar = ProgressBar(1.0, stream=stream, clock=clock, delay=0.0, interval=0.0)
    bar.update(0.0)
    clock.now += 1.0
    bar.update(0.5)
    assert "#" in stream.getvalue() and "." in stream.getvalue()
    assert format_rate(12345.6) == "12.3k" and format_rate(2.5e6) == "2.5M" and format_rate(950) == "950"


def test_run_scenario_drives_the_bar_about_200_times():
    calls: list[float] = []
    run_scenario("single_joint_step", {"sim.duration": 0.5}, progress=calls.append)
    assert 150 <= len(calls) <= 250
    assert calls == sorted(calls) and 0 < calls[0] < 0.05 and calls[-1] > 0.95


def test_cli_run_prints_no_bar_when_stderr_is_captured(tmp_path, capsys):
    code = main(
        ["run", "single_joint_step", "--set", "sim.duration=0.1", "--out", str(tmp_path / "r"), "--no-rerun"]
    )
    assert code == 0
    assert capsys.readouterr().err == ""


# ---------------------------------------------------------------- the steps after the loop


def test_the_steps_of_a_run_are_named_in_order(tmp_path):
    steps: list[str] = []
    run_scenario("planar2_quintic_pd", {"sim.duration": 0.2}, out_dir=tmp_path / "run", step=steps.append)
    assert steps == ["building planar2 and the reference", "simulating and writing the files",
                     "computing the metrics", "finishing the files"]  # fmt: skip


def test_a_step_is_drawn_at_once_once_the_bar_is_up_and_replaces_rate_and_eta():
    stream, clock = FakeTTY(), Clock()
    bar = ProgressBar(4.0, label="run", unit="s", rate_scale=2000.0, rate_unit="steps/s", stream=stream,
                      clock=clock, delay=1.0, interval=0.0)  # fmt: skip
    clock.now += 2.0
    bar.update(4.0)
    bar.step("writing recording.rrd")
    line = stream.getvalue().split("\r")[-1]
    assert line.endswith("100%  writing recording.rrd")  # the step in place of counts, rate and ETA
    assert "steps/s" not in line and "ETA" not in line and "4.00" not in line
    bar.close()
    assert stream.getvalue().endswith("\r")  # erased


def test_a_step_of_a_short_run_is_drawn_only_if_it_outlasts_the_delay():
    import time

    stream = FakeTTY()
    bar = ProgressBar(1.0, label="run", unit="s", stream=stream, delay=0.05, interval=0.0)
    bar.step("writing timeseries.parquet")
    assert stream.getvalue() == ""  # not yet: a short run prints nothing
    time.sleep(0.3)  # the step is still running after the delay: named
    assert "writing timeseries.parquet" in stream.getvalue()
    bar.close()
    quick = FakeTTY()
    bar = ProgressBar(1.0, stream=quick, delay=0.2, interval=0.0)
    bar.step("writing metrics.json")
    bar.close()  # done before the delay: the timer never draws
    time.sleep(0.3)
    assert quick.getvalue() == ""


def test_quiet_silences_the_steps(monkeypatch):
    stream = FakeTTY()
    bar = ProgressBar.for_scenario(load_scenario("planar2_quintic_pd"), quiet=True, stream=stream)
    bar.step("writing recording.rrd")
    bar.close()
    assert stream.getvalue() == ""


def test_the_cli_names_the_report_as_a_step(tmp_path, monkeypatch):
    steps: list[str] = []
    monkeypatch.setattr(ProgressBar, "step", lambda self, name: steps.append(name))
    code = main(["run", "planar2_quintic_pd", "--set", "sim.duration=0.1", "--out", str(tmp_path / "r"),
                 "--report", "--quiet"])  # fmt: skip
    assert code == 0
    assert steps[-3:] == ["computing the metrics", "finishing the files", "writing report.png"]


def test_a_warning_clears_the_bar_first():
    stream, clock = FakeTTY(), Clock()
    bar = ProgressBar(1.0, label="run", stream=stream, clock=clock, delay=0.0, interval=0.0)
    clock.now += 1.0
    bar.update(0.5)
    assert ProgressBar._active is bar and stream.getvalue().endswith("0.50/1.00")
    ProgressBar.clear_active()
    assert stream.getvalue().endswith("\r") and stream.getvalue().split("\r")[-2].strip() == ""  # erased
    bar.close()
    assert ProgressBar._active is None
