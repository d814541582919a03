"""Sweeps: spec validation, case expansion, backends (local pool, Ray), robustness, resume, plots."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from typing import Any

import pyarrow.parquet as pq
import pytest
import yaml
from conftest import ROOT, SWEEP_BASE, run_cli
from pictures import saved_figures

from trackctl.errors import ConfigError
from trackctl.output.figures import layout_problems
from trackctl.sweep import backends as sweep_backends
from trackctl.sweep.runner import axis_units, run_sweep, validate_cases
from trackctl.sweep.spec import TIMING_COLUMNS, expand_cases, load_sweep, parse_sweep

BASE = SWEEP_BASE
GRID = {"name": "grid", "base": BASE, "grid": {"controller.kp": [5.0, 20.0], "controller.kv": [0.25, 1.0]}}
DIVERGING = {
    "controller.kp": 1e6,
    "sim.integrator": "euler",
    "sim.timestep": 0.001,
    "sim.control_period": 0.002,
}

BOOM = '''
import os
from dataclasses import dataclass

from trackctl.controller import Controller


class Boom(Controller):
    """Test controller: zero command, or raise / kill its process once t > 0.01 s."""

    @dataclass(frozen=True)
    class Params:
        mode: str = "ok"

    def update(self, state, ref, out):
        if state.t > 0.01 and self.params.mode == "raise":
            raise RuntimeError("boom at t > 0.01")
        if state.t > 0.01 and self.params.mode == "crash":
            os._exit(7)
        out[:] = 0.0
'''


def physics(rows: Any) -> list[dict[str, Any]]:
    """Rows without the timing columns, NaN made comparable."""
    out = []
    for row in rows:
        clean = {k: v for k, v in row.items() if k not in TIMING_COLUMNS}
        out.append({k: "nan" if isinstance(v, float) and math.isnan(v) else v for k, v in clean.items()})
    return out


# ---------------------------------------------------------------- spec and cases


def test_grid_cases_and_columns(tmp_path):
    result = run_sweep(GRID, out_dir=tmp_path, backend="serial", plots=False)
    assert [(r["controller.kp"], r["controller.kv"]) for r in result.rows] == [
        (5.0, 0.25), (5.0, 1.0), (20.0, 0.25), (20.0, 1.0)
    ]  # fmt: skip
    table = pq.read_table(tmp_path / "results.parquet")
    names = table.column_names
    assert names[:9] == ["case_id", "case_index", "controller.kp", "controller.kv", "seed", "status", "error",
                         "warnings", "wall_time_s"]  # fmt: skip
    for column in ("rms_error", "rms_error_per_joint/joint", "peak_voltage", "sim_steps"):
        assert column in names
    assert table.column("status").to_pylist() == ["ok"] * 4
    assert len(set(table.column("case_id").to_pylist())) == 4
    # higher kp tracks the step better
    rms = {(r["controller.kp"], r["controller.kv"]): r["rms_error"] for r in result.rows}
    assert rms[(20.0, 0.25)] < rms[(5.0, 0.25)]
    assert (tmp_path / "sweep.resolved.yaml").is_file()
    assert not (tmp_path / "runs").exists()  # no per-case recordings without keep_runs


def test_case_ids_are_deterministic_and_follow_the_overrides():
    a, b = expand_cases(parse_sweep(GRID)), expand_cases(parse_sweep(GRID))
    assert [c.case_id for c in a] == [c.case_id for c in b]
    wider = dict(GRID, grid={"controller.kp": [5.0, 20.0, 40.0], "controller.kv": [0.25, 1.0]})
    assert {c.case_id for c in a} < {c.case_id for c in expand_cases(parse_sweep(wider))}
    other_base = dict(GRID, base=dict(BASE, sim={"duration": 0.3}))
    assert not {c.case_id for c in a} & {c.case_id for c in expand_cases(parse_sweep(other_base))}


def test_blocks_combine_as_a_product_with_repeats():
    spec = parse_sweep(
        {
            "base": BASE,
            "grid": {"controller.kp": [5.0, 10.0]},
            "cases": [{"robot.load_inertia": 2.0}, {"robot.load_inertia": 8.0, "drives.default.gear": 20}],
            "repeats": 3,
        }
    )
    cases = expand_cases(spec)
    assert len(cases) == 2 * 2 * 3
    assert [c.overrides["sim.seed"] for c in cases[:3]] == [0, 1, 2]
    assert spec.axes == ("controller.kp", "robot.load_inertia", "drives.default.gear")


def test_latin_hypercube_is_reproducible_and_stratified():
    raw = {
        "base": BASE,
        "latin_hypercube": {
            "n": 8,
            "seed": 42,
            "ranges": {
                "controller.kp": {"low": 1.0, "high": 100.0, "scale": "log"},
                "robot.load_inertia": [1, 5],
            },
        },
    }
    first = [c.values for c in expand_cases(parse_sweep(raw))]
    assert first == [c.values for c in expand_cases(parse_sweep(raw))]
    other = dict(raw, latin_hypercube={**raw["latin_hypercube"], "seed": 43})
    assert first != [c.values for c in expand_cases(parse_sweep(other))]
    # one sample in each of the 8 equal slices of every axis (log slices for the log axis)
    kp_slices = sorted(int(8 * math.log(v["controller.kp"]) / math.log(100.0)) for v in first)
    inertia_slices = sorted(int(8 * (v["robot.load_inertia"] - 1) / 4) for v in first)
    assert kp_slices == list(range(8)) and inertia_slices == list(range(8))
    rand = {"base": BASE, "random": {"n": 5, "seed": 1, "ranges": {"controller.kp": [1, 2]}}}
    values = [c.values["controller.kp"] for c in expand_cases(parse_sweep(rand))]
    assert values == [c.values["controller.kp"] for c in expand_cases(parse_sweep(rand))]
    assert all(1 <= v < 2 for v in values)


@pytest.mark.parametrize(
    ("raw", "field", "text"),
    [
        ({"base": BASE, "grid": {"controller.kpp": [1, 2]}}, "grid.controller.kpp", "unknown key"),
        ({"base": BASE, "grid": {"controller.kp": [1, "abc"]}}, "grid.controller.kp", "expected a number"),
        ({"base": BASE, "cases": [{"drives.default.gear": "x"}]}, "cases.drives.default.gear", "a number"),
        ({"base": BASE, "grid": {"controller.kp": 5}}, "grid.controller.kp", "non-empty list"),
        ({"base": BASE, "grid": {"controller.kp": [1, 1]}}, "grid.controller.kp", "listed twice"),
        ({"base": BASE, "gird": {}}, "gird", "unknown key"),
        ({"base": BASE, "random": {"n": 3, "ranges": {"controller.kp": [5, 1]}}},
         "random.ranges.controller.kp", "low < high"),
        ({"base": BASE, "grid": {"controller.kp": [1, 2]}, "overrides": {"controller.kp": 3}},
         "grid.controller.kp", "also fixed in overrides"),
        ({"base": BASE, "repeats": 2, "seeds": [1]}, "seeds", "not both"),
        ({"base": BASE, "unset": ["controller.wn"]}, "unset[0]", "not set in the base"),
        ({"base": "no_such_scenario"}, "base", "scenario not found"),
        ({"base": BASE, "grid": {"controller.kp": [1, 2]}, "plot": {"x": "controller.kv"}}, "plot.x",
         "not a varied key"),
    ],
)  # fmt: skip
def test_bad_sweeps_are_rejected_with_the_field(raw, field, text, tmp_path):
    with pytest.raises(ConfigError) as info:
        run_sweep(raw, out_dir=tmp_path / "out", backend="serial")
    assert info.value.field == field
    assert text in info.value.message
    assert not (tmp_path / "out").exists()


def test_wn_zeta_conflict_suggests_unset(tmp_path):
    with pytest.raises(ConfigError, match="unset"):
        run_sweep(
            {"base": "single_joint_step", "grid": {"controller.kp": [1, 2]}},
            out_dir=tmp_path,
            backend="serial",
        )
    spec = load_sweep("single_joint_gains")  # the shipped example drops wn/zeta
    assert spec.unset == ("controller.wn", "controller.zeta") and len(expand_cases(spec)) == 24


def test_every_shipped_sweep_loads_and_its_cases_validate():
    from trackctl.sweep.spec import builtin_sweeps_dir

    for path in sorted(builtin_sweeps_dir().glob("*.yaml")):
        spec = load_sweep(path.stem)
        validate_cases(spec, expand_cases(spec))


def test_the_model_error_sweep_shows_the_error_grow_with_an_unmodelled_payload(tmp_path):
    """9.5.4 on the UR5: with an exact model the error is the integrator's (< 1e-3 rad); a payload the
    plant carries and the model lacks raises it, the more the heavier (cases of the shipped sweep)."""
    spec = load_sweep("ur5_model_error").to_mapping()
    spec["grid"] = {"controller.model_error.mass_scale": [1.0]}
    spec["cases"] = [c for c in spec["cases"] if c["robot.payload_mass"] in (0.0, 1.0, 4.0)]
    assert all(c["robot.payload_mass"] == c["controller.model_error.payload_mass"] for c in spec["cases"])
    spec.pop("plot")
    result = run_sweep(spec, out_dir=tmp_path, backend="serial", plots=False)
    errors = [r["rms_error"] for r in sorted(result.rows, key=lambda r: r["robot.payload_mass"])]
    assert errors[0] < 1e-3 and errors[0] < errors[1] < errors[2] and errors[2] > 10 * errors[0]


def test_an_axis_that_follows_x_and_hue_leaves_their_plots_as_they_are(tmp_path):
    """A case that sets two keys together (a payload on the plant and in the model) is still plotted as
    a line per hue over x, not as scatters of every axis."""
    from trackctl.sweep.plots import plan_plots

    rows = [{"s": s, "m": m, "m2": m, "rms_error": s * m} for s in (1.0, 2.0, 3.0) for m in (0.0, 1.0)]
    kinds = {(j.kind, j.x, j.other) for j in plan_plots(rows, ["s", "m", "m2"], tmp_path, x="s", hue="m")}
    assert kinds == {("heatmap", "s", "m"), ("line", "s", "m")}
    kinds = {(j.kind, j.x) for j in plan_plots(rows, ["s", "m", "m2"], tmp_path)}  # no x, hue given
    assert kinds == {("scatter", "s"), ("scatter", "m"), ("scatter", "m2")}


def test_bad_axis_is_exit_2_before_any_simulation(tmp_path):
    bad = tmp_path / "bad.yaml"
    unset = ["controller.wn", "controller.zeta"]
    grid = {"controller.kp": [1.0, 2.0], "controller.kpp": [1.0]}
    bad.write_text(yaml.safe_dump({"base": "single_joint_step", "unset": unset, "grid": grid}))
    proc = run_cli("sweep", str(bad), "--out", str(tmp_path / "out"))
    assert proc.returncode == 2, proc.stderr
    assert "grid.controller.kpp: unknown key" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr
    assert not (tmp_path / "out").exists()
    bad.write_text(yaml.safe_dump({"base": BASE, "grid": {"controller.kp": [1.0, [1, 2, 3]]}}))
    proc = run_cli("sweep", str(bad), "--out", str(tmp_path / "out"))
    assert proc.returncode == 2 and "grid.controller.kp" in proc.stderr, proc.stderr
    assert not (tmp_path / "out").exists()


def test_ray_flag_without_ray_is_exit_2(tmp_path, monkeypatch, capsys):
    from trackctl.cli.main import main

    monkeypatch.setitem(sys.modules, "ray", None)  # import ray fails as if not installed
    assert main(["sweep", "single_joint_gains", "--ray", "--out", str(tmp_path / "out")]) == 2
    assert "Ray is not installed" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


# ---------------------------------------------------------------- robustness


def test_diverging_case_is_a_row_not_an_abort(tmp_path):
    spec = {"base": BASE, "cases": [DIVERGING, {"controller.kp": 20.0}]}
    result = run_sweep(spec, out_dir=tmp_path, workers=2)
    assert [r["status"] for r in result.rows] == ["diverged", "ok"]
    diverged = result.rows[0]
    assert diverged["error"] is None and "unstable" in diverged["diverged_reason"]
    assert result.counts == {"ok": 1, "diverged": 1, "failed": 0}
    assert pq.read_table(tmp_path / "results.parquet").column("status").to_pylist() == ["diverged", "ok"]


def test_exception_and_dead_worker_are_failed_rows(tmp_path, monkeypatch):
    (tmp_path / "boom_ctrl.py").write_text(BOOM)
    monkeypatch.syspath_prepend(str(tmp_path))  # spawned workers get the parent's sys.path
    base = dict(BASE, controller={"type": "boom_ctrl:Boom"})
    spec = {"base": base, "grid": {"controller.mode": ["ok", "raise", "crash", "fine"]}}
    result = run_sweep(spec, out_dir=tmp_path / "out", workers=2, plots=False)
    by_mode = {r["controller.mode"]: r for r in result.rows}
    assert by_mode["ok"]["status"] == by_mode["fine"]["status"] == "ok"
    assert (
        by_mode["raise"]["status"] == "failed"
        and "raised: RuntimeError: boom at t > 0.01" in by_mode["raise"]["error"]
    )
    assert (
        by_mode["crash"]["status"] == "failed"
        and "worker process died (exit code 7)" in by_mode["crash"]["error"]
    )
    assert len(result.rows) == 4


def test_resume_skips_finished_cases(tmp_path, monkeypatch):
    spec = {"base": BASE, "grid": {"controller.kp": [5.0, 10.0, 20.0, 40.0]}}
    first = run_sweep(spec, out_dir=tmp_path, backend="serial", plots=False)
    table = pq.read_table(tmp_path / "results.parquet")
    pq.write_table(table.slice(0, 2), tmp_path / "results.parquet")  # as if stopped after two cases
    simulated: list[str] = []
    real = sweep_backends.run_case

    def counting(job, case):
        simulated.append(case.case_id)
        return real(job, case)

    monkeypatch.setattr(sweep_backends, "run_case", counting)
    with pytest.raises(ConfigError, match="--resume"):
        run_sweep(spec, out_dir=tmp_path, backend="serial")
    again = run_sweep(spec, out_dir=tmp_path, backend="serial", resume=True, plots=False)
    assert simulated == [c.case_id for c in first.cases[2:]] and again.n_run == 2
    assert physics(again.rows) == physics(first.rows)
    assert [r["wall_time_s"] for r in again.rows[:2]] == [r["wall_time_s"] for r in first.rows[:2]]
    simulated.clear()
    assert run_sweep(spec, out_dir=tmp_path, backend="serial", resume=True, plots=False).n_run == 0
    assert simulated == []
    narrower = {"base": BASE, "grid": {"controller.kp": [5.0]}}
    with pytest.raises(ConfigError, match="not in this sweep"):
        run_sweep(narrower, out_dir=tmp_path, backend="serial", resume=True)


def long_sweep(
    tmp_path, cases: int, duration: float = 1.0, **popen: Any
) -> tuple[Any, Any, subprocess.Popen[str]]:
    """A sweep of ``cases`` runs of ``duration`` s started as ``trackctl sweep`` on one worker: (its
    file, its output directory, the process)."""
    sweep_file = tmp_path / "long.yaml"
    spec = {
        "base": BASE,
        "overrides": {"sim.duration": duration},
        "grid": {"controller.kp": [float(k) for k in range(1, cases + 1)]},
    }
    sweep_file.write_text(yaml.safe_dump(spec))
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [sys.executable, "-m", "trackctl", "sweep", str(sweep_file), "--out", str(out), "--workers", "1"],
        text=True, cwd=ROOT, **popen,
    )  # fmt: skip
    return sweep_file, out, proc


def test_ctrl_c_keeps_finished_rows_and_resume_completes(tmp_path):
    # ~60 ms a case: seconds of cases still to run when the first rows are in the journal
    sweep_file, out, proc = long_sweep(tmp_path, 60, 3.0, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    journal = out / "results.rows.jsonl"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None:
        if journal.exists() and len(journal.read_text().splitlines()) >= 3:
            break
        time.sleep(0.02)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "interrupted" in err and "--resume" in err and "Traceback" not in err
    kept = pq.read_table(out / "results.parquet").num_rows
    assert 1 <= kept < 60
    assert not list(out.glob(".*.tmp"))
    result = run_sweep(sweep_file, out_dir=out, backend="serial", resume=True, plots=False)
    assert result.n_run == 60 - kept and len(result.rows) == 60
    assert {r["status"] for r in result.rows} == {"ok"}


# ---------------------------------------------------------------- backends and outputs


@pytest.mark.skipif(
    not sweep_backends.ray_available(), reason="ray is not installed (pip install 'trackctl[ray]')"
)
def test_local_pool_and_ray_give_the_same_rows(tmp_path, monkeypatch):
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    spec = {
        "base": BASE,
        "overrides": {"sim.timestep": 0.001, "sim.control_period": 0.002},
        "grid": {"controller.kp": [5.0, 20.0, 1e6], "sim.integrator": ["euler", "implicitfast"]},
    }
    pool = run_sweep(spec, out_dir=tmp_path / "pool", workers=2, plots=False)
    ray = run_sweep(spec, out_dir=tmp_path / "ray", backend="ray", workers=2, plots=False)
    assert ray.backend.startswith("local Ray") and ray.workers == 2
    assert len(pool.rows) == 6 and pool.rows[4]["status"] == "diverged"  # kp 1e6, euler
    assert {r["status"] for r in pool.rows[:4]} == {"ok"}
    assert physics(pool.rows) == physics(ray.rows)
    files = [pq.read_table(tmp_path / d / "results.parquet").to_pylist() for d in ("pool", "ray")]
    assert physics(files[0]) == physics(files[1])


def test_keep_runs_writes_each_case_directory(tmp_path):
    spec = {"base": BASE, "grid": {"controller.kp": [5.0, 10.0]}}
    result = run_sweep(spec, out_dir=tmp_path, backend="serial", keep_runs=True, plots=False)
    for case in result.cases:
        assert (tmp_path / "runs" / case.case_id / "metrics.json").is_file()


def test_plots_are_written(tmp_path):
    grid = {"controller.kp": [5.0, 10.0, 20.0], "controller.kv": [0.25, 1.0]}
    spec = {"name": "gains", "base": BASE, "grid": grid, "plot": {"metrics": ["rms_error", "peak_voltage"]}}
    with saved_figures() as figures:
        result = run_sweep(spec, out_dir=tmp_path / "grid", backend="serial")
    names = sorted(p.name for p in result.plots)
    assert names == [
        "peak_voltage_heatmap_controller.kp_controller.kv.png",
        "peak_voltage_vs_controller.kp_by_controller.kv.png",
        "rms_error_heatmap_controller.kp_controller.kv.png",
        "rms_error_vs_controller.kp_by_controller.kv.png",
    ]
    one = run_sweep({"base": BASE, "cases": [{"controller.kp": 5.0}, DIVERGING]}, out_dir=tmp_path / "one",
                    backend="serial")  # fmt: skip
    ranges = {"controller.kp": [2, 40], "robot.load_inertia": [1, 8]}
    lhs = {"base": BASE, "latin_hypercube": {"n": 6, "seed": 0, "ranges": ranges}}
    with saved_figures() as more:
        scattered = run_sweep(lhs, out_dir=tmp_path / "lhs", backend="serial")
        one_again = run_sweep({"base": BASE, "cases": [{"controller.kp": 5.0}, {"controller.kp": 8.0}]},
                              out_dir=tmp_path / "line", backend="serial")  # fmt: skip
    assert len(one_again.plots) == 1
    # heatmap, lines by hue, scatter, line: nothing overlaps, runs out, covers the data or lacks a unit
    for fig in (*figures, *more):
        assert [str(p) for p in layout_problems(fig)] == [], fig.texts
    assert [p.name for p in one.plots] == ["rms_error_vs_controller.kp.png"]
    assert [p.name for p in scattered.plots] == ["rms_error_scatter_controller.kp_robot.load_inertia.png"]
    for path in (*result.plots, *one.plots, *scattered.plots):
        assert path.is_file() and path.stat().st_size > 15_000
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_sweep_summary(tmp_path):
    sweep_file = tmp_path / "s.yaml"
    sweep_file.write_text(
        yaml.safe_dump({"name": "cli", "base": BASE, "grid": {"controller.kp": [5.0, 20.0]}})
    )
    proc = run_cli("sweep", str(sweep_file), "--out", str(tmp_path / "out"), "--workers", "1")
    assert proc.returncode == 0, proc.stderr
    assert "sweep cli: 2 cases (2 run, on local pool (1 worker))" in proc.stdout
    assert "lowest rms_error" in proc.stdout and "results.parquet" in proc.stdout
    assert proc.stderr == ""  # no progress bar when stderr is not a terminal
    assert os.path.getsize(tmp_path / "out" / "results.parquet") > 0


def test_worker_env_is_set_while_starting_and_respects_the_user(monkeypatch):
    from trackctl.sweep.backends import WORKER_ENV, _worker_env

    monkeypatch.setenv("OMP_NUM_THREADS", "3")  # the user's choice stays
    monkeypatch.delenv("MUJOCO_GL", raising=False)
    with _worker_env():
        assert os.environ["MUJOCO_GL"] == WORKER_ENV["MUJOCO_GL"] == "disable"
        assert os.environ["OMP_NUM_THREADS"] == "3"
    assert "MUJOCO_GL" not in os.environ and os.environ["OMP_NUM_THREADS"] == "3"


def test_script_without_main_guard_is_one_clear_error(tmp_path):
    """Spawned workers re-import a script that calls run_sweep unguarded and die: one message."""
    script = tmp_path / "unguarded.py"
    # 600 cases: validating them takes longer than the workers take to die
    wn, zeta = [10.0 + k for k in range(30)], [0.5 + 0.05 * k for k in range(20)]
    sweep = {"name": "g", "base": "single_joint_step", "overrides": {"sim.duration": 0.05},
             "grid": {"controller.wn": wn, "controller.zeta": zeta}}  # fmt: skip
    script.write_text(
        "from trackctl.sweep.runner import run_sweep\n"
        f"run_sweep({sweep!r}, out_dir={str(tmp_path / 'out')!r}, workers=2, progress=False, plots=False)\n",
        encoding="utf-8",
    )
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120)
    assert proc.returncode != 0
    assert "WorkerStartupError" in proc.stderr and "__name__ == '__main__'" in proc.stderr
    assert "BrokenPipeError" not in proc.stderr


def test_ray_session_already_up_is_warmed_and_used(tmp_path, monkeypatch):
    """With Ray already started, prestart warms one worker per CPU; the sweep then runs on it."""
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    from trackctl.sweep.cases import Job
    from trackctl.sweep.spec import load_sweep

    spec = {"base": BASE, "grid": {"controller.kp": [5.0, 20.0]}}
    with sweep_backends.RayBackend(None, 2) as backend:
        backend.start()
        sweep = load_sweep(spec)
        backend.prestart(Job(dict(sweep.base), sweep.base_source, None), 2)
        assert len(backend._warming) == 2
        ray = backend._ray
        assert ray.get(backend._warming, timeout=60) == [None, None]  # the warm-up ran without error
        result = run_sweep(sweep, out_dir=tmp_path / "warm", backend="ray", workers=2, plots=False)
    assert [r["status"] for r in result.rows] == ["ok", "ok"]


@pytest.mark.parametrize(
    ("controller", "mode", "kp_unit"),
    [
        ({"type": "pd", "kp": 5.0}, "voltage", "V/rad"),
        ({"type": "pd", "kp": 5.0}, "torque", "N·m/rad"),
        ({"type": "pid", "kp": 5.0, "ki": 1.0}, "voltage", "V/rad"),
        ({"type": "computed_torque", "kp": 100.0}, "voltage", "1/s²"),
        ({"type": "cartesian_pd"}, "torque", ""),
    ],
)
def test_axis_units_come_from_the_controller(controller, mode, kp_unit):
    """The unit of a controller.<key> axis is the controller's declared one (its linear model for gains)."""
    base = {
        "robot": {"model": "ur5" if controller["type"] == "cartesian_pd" else "planar2"},
        "drives": {"default": {"mode": mode}},
        "sim": {"duration": 0.01},
        "trajectory": {"type": "line", "offset": [0.0, 0.0, 0.01], "duration": 0.01}
        if controller["type"] == "cartesian_pd"
        else {"type": "step", "from": [0.0, 0.0], "to": [0.1, 0.1]},
        "controller": controller,
    }
    key = "controller.kp_position" if controller["type"] == "cartesian_pd" else "controller.kp"
    spec = parse_sweep({"base": base, "grid": {key: [1.0, 2.0]}})
    units = validate_cases(spec, expand_cases(spec)).units
    assert axis_units([key], units, {})[key] == (kp_unit or "N/m")
    if controller["type"] == "computed_torque":  # nested parameters keep their declared units
        assert axis_units(["controller.model_error.payload_mass"], units, {}) == {
            "controller.model_error.payload_mass": "kg"
        }


def test_a_hint_of_the_cases_is_said_once_by_the_driver_and_kept_in_the_rows(tmp_path):
    """Every case's trajectory outlasts the run: one stderr line for all of them (not one per worker or
    case, and not the 0.1 s pilot's), and each row's ``warnings`` column holds the hint."""
    import yaml

    base = {**BASE, "sim": {**BASE["sim"], "duration": 0.2},
            "trajectory": {"type": "quintic", "waypoints": [[0.0], [0.5]], "times": [0.0, 0.3]}}  # fmt: skip
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump({"name": "hinted", "base": base, "grid": {"controller.kp": [5.0, 10.0]}}))
    proc = run_cli("sweep", str(path), "--out", str(tmp_path / "out"), "--workers", "2", "--quiet")
    assert proc.returncode == 0, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert lines == [
        "trackctl: warning: 2 of 2 cases: trajectory: the reference runs until t = 0.3 s but sim.duration is "
        "0.2 s: the last 0.1 s are not simulated"
    ]
    rows = pq.read_table(tmp_path / "out" / "results.parquet").to_pylist()
    assert [r["warnings"] for r in rows] == [lines[0].split("cases: ", 1)[1]] * 2


def test_kill_9_loses_only_the_cases_in_flight(tmp_path):
    """#17: every finished row is journalled (appended, flushed, synced) as it arrives, so a kill -9
    between two rewrites of results.parquet loses none of them; --resume runs only the rest."""
    sweep_file, out, proc = long_sweep(tmp_path, 40, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    journal = out / "results.rows.jsonl"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None:
        if journal.exists() and len(journal.read_text().splitlines()) >= 3:
            break
        time.sleep(0.02)
    proc.kill()  # SIGKILL: no handler runs
    proc.wait(timeout=30)
    finished = {
        json.loads(line)["case_id"] for line in journal.read_text().splitlines() if line.endswith("}")
    }
    assert len(finished) >= 3
    result = run_sweep(sweep_file, out_dir=out, backend="serial", resume=True, plots=False)
    assert len(result.rows) == 40 and result.n_run <= 40 - len(finished)
    assert {r["status"] for r in result.rows} == {"ok"} and not journal.exists()
