"""trackctl.output.metrics: the units table of metrics.json and the task-space error columns."""

from __future__ import annotations

import numpy as np

from trackctl.output.metrics import units_table
from trackctl.run import run_scenario


def test_every_numeric_metric_has_its_unit():
    metrics = {"rms_error": 0.1, "rms_error_per_joint": {"a": 0.1}, "peak_voltage": 3.0, "sim_steps": 10,
               "status": "ok", "lyapunov_nonincreasing": True, "mine": 2.0, "ee_rms_error": 1e-3}  # fmt: skip
    units = units_table(metrics, ["rad", "rad"], {"mine": "N·m"})
    assert units == {"rms_error": "rad", "rms_error_per_joint": "rad", "peak_voltage": "V", "sim_steps": "",
                     "mine": "N·m", "ee_rms_error": "m"}  # fmt: skip
    assert units_table(metrics, ["m"], {})["rms_error"] == "m"  # a slide joint
    assert units_table(metrics, ["m", "rad"], {})["rms_error"] == "rad | m"  # mixed, in one fixed order
    assert units_table(metrics, ["rad", "m"], {})["rms_error"] == "rad | m"


def test_a_run_writes_units_and_the_per_axis_task_error():
    result = run_scenario("ur5_line_cartesian_pd", {"sim.duration": 0.3})
    units = result.metrics["units"]
    assert units["ee_rms_error"] == "m" and units["rms_error"] == "rad" and units["peak_current"] == "A"
    numeric = {
        k
        for k, v in result.metrics.items()
        if isinstance(v, int | float | dict) and k not in ("units", "timing")
    }
    assert numeric <= set(units), numeric - set(units)
    ts = result.timeseries
    per_axis = np.stack([ts[f"ee_error/{a}"] for a in "xyz"], axis=1)
    np.testing.assert_allclose(
        np.linalg.norm(per_axis, axis=1), ts["ee_error/position"], rtol=1e-12, atol=1e-15
    )
    np.testing.assert_allclose(per_axis[:, 0], ts["ee_des/x"] - ts["ee/x"])
