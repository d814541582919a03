"""A sweep's rows say whether each case stayed within its drives' rating, and its "best" case is one
that did (issue 16, item 3)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pyarrow.parquet as pq
from conftest import SWEEP_BASE

from trackctl.sim.drive import DriveConfig
from trackctl.sweep.cases import rating_columns
from trackctl.sweep.runner import best_case, format_summary, run_sweep

BASE = SWEEP_BASE


def series(**peaks: tuple[float, float]) -> dict[str, np.ndarray]:
    """Time series with these (peak voltage, peak current) per joint (the peak reached once, negative)."""
    out = {}
    for joint, (volts, amps) in peaks.items():
        out[f"voltage/{joint}"] = np.array([0.0, -volts, 0.5 * volts])
        out[f"current/{joint}"] = np.array([0.1, 0.5 * amps, -amps])
    return out


def test_within_rating_for_a_case_that_exceeds_the_limit_and_one_that_does_not():
    drive = DriveConfig(voltage_limit=24.0, current_limit=5.0)
    assert rating_columns([drive], ["j"], series(j=(30.0, 2.0))) == {
        "voltage_rating": 24.0, "current_rating": 5.0, "within_rating": False,
    }  # fmt: skip
    assert rating_columns([drive], ["j"], series(j=(24.0, 5.0)))["within_rating"] is True  # at the limit
    assert rating_columns([drive], ["j"], series(j=(12.0, 6.0)))["within_rating"] is False  # the current


def test_a_drive_without_a_voltage_limit_is_unknown_not_within():
    unlimited = DriveConfig()
    assert rating_columns([unlimited], ["j"], series(j=(3200.0, 3200.0))) == {
        "voltage_rating": None, "current_rating": None, "within_rating": None,
    }  # fmt: skip
    current_only = DriveConfig(current_limit=5.0)  # bounds the current, not the voltage asked for
    assert rating_columns([current_only], ["j"], series(j=(1600.0, 5.0)))["within_rating"] is None
    assert rating_columns([current_only], ["j"], series(j=(10.0, 9.0)))["within_rating"] is False
    # joint by joint: one limited joint within its rating, one unlimited joint: unknown; exceeding wins
    limited = DriveConfig(voltage_limit=48.0)
    two = series(a=(40.0, 1.0), b=(400.0, 1.0))
    assert rating_columns([limited, unlimited], ["a", "b"], two)["within_rating"] is None
    assert rating_columns([limited, DriveConfig(voltage_limit=24.0)], ["a", "b"], two) == {
        "voltage_rating": 24.0, "current_rating": None, "within_rating": False,
    }  # fmt: skip
    assert rating_columns([limited], ["a"], {"voltage/a": np.array([np.nan])})["within_rating"] is None


def test_the_rows_say_the_rating_and_whether_the_case_kept_it(tmp_path):
    grid = {"controller.kp": [5.0, 80.0], "drives.default.voltage_limit": [24.0, None]}
    spec = {"base": BASE, "grid": grid}
    result = run_sweep(spec, out_dir=tmp_path, backend="serial", plots=False)
    by = {(r["controller.kp"], r["drives.default.voltage_limit"]): r for r in result.rows}
    limited, free = by[(80.0, 24.0)], by[(80.0, None)]
    assert limited["peak_voltage"] <= 24.0 and limited["voltage_rating"] == 24.0
    assert limited["within_rating"] is True and limited["saturated_fraction"] > 0  # clamped, so within
    assert free["peak_voltage"] > 1000 and free["voltage_rating"] is None and free["within_rating"] is None
    table = pq.read_table(tmp_path / "results.parquet")
    assert table.schema.field("within_rating").type == "bool"
    assert table.column("within_rating").to_pylist() == [True, None, True, None]


def row(index: int, rms: float, within: bool | None, volts: float) -> dict[str, object]:
    return {"case_id": f"c{index}", "case_index": index, "controller.kp": float(index), "status": "ok",
            "rms_error": rms, "peak_voltage": volts, "peak_current": volts / 2, "within_rating": within,
            "voltage_rating": 24.0 if within is not None else None, "current_rating": None}  # fmt: skip


def test_best_skips_the_cases_out_of_rating():
    rows = [row(0, 0.1, False, 30.0), row(1, 0.2, True, 24.0), row(2, 0.15, None, 100.0),
            row(3, 0.3, True, 8.0)]  # fmt: skip
    best = best_case(rows, "rms_error")
    assert best is not None and best.feasible is True and best.row is rows[1] and best.left_out == 2
    none = best_case([row(0, 0.1, False, 30.0), row(1, 0.2, False, 40.0)], "rms_error")
    assert none is not None and none.feasible is False and none.row is None and none.lowest is not None
    unknown = best_case([row(0, 0.2, None, 3200.0), row(1, 0.1, None, 1600.0)], "rms_error")
    assert unknown is not None and unknown.feasible is None and unknown.row is not None
    assert unknown.row["case_id"] == "c1"
    assert best_case([dict(row(0, 0.1, True, 1.0), status="diverged")], "rms_error") is None


def test_the_summary_says_plainly_which_case_is_best_and_why(tmp_path):
    spec = {"name": "r", "base": BASE, "grid": {"controller.kp": [5.0, 80.0]}}
    result = run_sweep(spec, out_dir=tmp_path, backend="serial", plots=False)
    text = format_summary(result)  # the base's drive has no voltage_limit: the best's feasibility unknown
    assert "lowest rms_error" in text and "controller.kp=80.0" in text and "3200 V" in text
    assert "no voltage_limit, so whether a real drive can deliver that is unknown" in text
    rows = (row(0, 0.1, False, 30.0), row(1, 0.2, True, 24.0))
    text = format_summary(dataclasses.replace(result, rows=rows))
    assert (
        "lowest rms_error 0.2 at controller.kp=1.0 (case c1), within the drive rating (24 V and 12 A peak; "
        "the joints' lowest rating 24 V); 1 ok case(s) out of rating or of unknown rating not considered"
    ) in text
    text = format_summary(dataclasses.replace(result, rows=(row(0, 0.1, False, 30.0),)))
    assert (
        "no case is within the drive rating (24 V): none is the best; lowest rms_error regardless 0.1 at "
        "controller.kp=0.0 (case c0), needing 30 V and 15 A peak"
    ) in text
