"""trackctl.run: the integrator's share of a run's error (``--check-step``), checked against runs at a
much finer step."""

from __future__ import annotations

import pytest

from trackctl.cli.main import main
from trackctl.run import integration_error, run_scenario
from trackctl.scenario.schema import load_scenario


def test_richardson_predicts_the_fine_step_error():
    """UR5 circle under cartesian_decoupled at h = 0.5 ms (control at 1 kHz): the error extrapolated from
    h and h/2 sample by sample is the error of a run at h/16 within 3 %, and the integrator's share is
    most of the error at h (the controller's own is a third of it)."""
    coarse = {"sim.timestep": 0.0005, "sim.duration": 2.0}
    scenario = load_scenario("ur5_circle_cartesian_decoupled", coarse)
    result = run_scenario(scenario, rerun=False)
    check = integration_error(scenario, result.timeseries)
    fine = run_scenario(
        "ur5_circle_cartesian_decoupled", {**coarse, "sim.timestep": 0.0005 / 16}, rerun=False
    )
    for key in ("rms_error", "ee_rms_error"):
        m = check["metrics"][key]
        assert m["value"] == pytest.approx(result.metrics[key], rel=1e-12)
        assert m["extrapolated"] == pytest.approx(fine.metrics[key], rel=0.03)
        assert m["share"] > 0.8
    # a Richardson on the RMS values instead would be far off: the two parts are not aligned
    rms = check["metrics"]["rms_error"]
    assert abs((2 * rms["half_step"] - rms["value"]) / fine.metrics["rms_error"] - 1) > 0.3


def test_check_step_on_the_cli_prints_the_shares_and_writes_them(tmp_path, capsys):
    code = main(["run", "single_joint_step", "--check-step", "--no-rerun", "--out", str(tmp_path / "r")])
    out = capsys.readouterr().out
    assert code == 0 and "integrator's error / metric" in out and "h → 0" in out
    import json

    metrics = json.loads((tmp_path / "r" / "metrics.json").read_text(encoding="utf-8"))
    shares = metrics["integration_error"]["metrics"]
    assert set(shares) >= {"rms_error", "max_abs_error"} and shares["rms_error"]["share"] < 0.1


def test_realtime_without_view_is_refused(capsys):
    assert main(["run", "single_joint_step", "--realtime"]) == 2
    assert "--realtime: paces a watched run" in capsys.readouterr().err


def test_the_same_inputs_give_identical_outputs_except_the_timing_section(tmp_path):
    """Determinism (issue 17): two runs of one scenario (noise on, seeded) write byte-identical tables and
    resolved scenarios, and metrics that differ only inside ``timing``; a third seed changes the table."""
    import json

    def once(out, seed):
        overrides = {
            "sim.duration": 0.3,
            "sim.seed": seed,
            "disturbances": [{"type": "sensor_noise", "q_std": 1e-3, "dq_std": 1e-2}],
        }
        run_scenario("planar2_quintic_pd", overrides=overrides, out_dir=out, rerun=False)
        return {p.name: p.read_bytes() for p in sorted(out.iterdir()) if not p.name.startswith(".")}

    first, again, other = once(tmp_path / "a", 7), once(tmp_path / "b", 7), once(tmp_path / "c", 8)
    assert set(first) == {"metrics.json", "timeseries.parquet", "scenario.resolved.yaml"}
    assert first["timeseries.parquet"] == again["timeseries.parquet"]
    assert first["scenario.resolved.yaml"] == again["scenario.resolved.yaml"]
    m1, m2 = json.loads(first["metrics.json"]), json.loads(again["metrics.json"])
    assert set(m1["timing"]) == {"wall_time_s", "real_time_factor"}
    assert not {"wall_time_s", "real_time_factor"} & set(m1), "timing fields only in their section"
    t1, _ = m1.pop("timing"), m2.pop("timing")
    assert m1 == m2 and t1["wall_time_s"] > 0
    assert other["timeseries.parquet"] != first["timeseries.parquet"]  # the seed is honoured
