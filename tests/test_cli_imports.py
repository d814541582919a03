"""The command line imports what a command needs: --help and ``list`` nothing of the simulator (MuJoCo,
NumPy), ``run`` neither the gain designer nor the benchmark, SciPy, matplotlib or rerun (with --no-rerun).
Checked in fresh interpreters on sys.modules, never on times; and the cheap reads of trackctl.catalog
against the modules they stand for."""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import textwrap

import pytest

from trackctl import catalog

#: Never imported by the parser, by --help or by ``list``.
SIMULATOR = ("mujoco", "numpy", "scipy", "matplotlib", "rerun", "pyarrow")
COMMANDS = ("run", "model", "replay", "list", "gains", "analyze", "sweep", "golden", "compare", "bench")


def fresh(code: str, *, env: dict[str, str] | None = None) -> dict:
    """Run ``code`` in a new interpreter; it prints one JSON value, returned here."""
    proc = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, env=env, timeout=300,
        check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_building_the_parser_and_every_help_import_nothing_of_the_simulator():
    loaded = fresh(f"""
        import contextlib, io, json, sys
        from trackctl.cli.main import build_parser, main
        build_parser()
        found = {{"build_parser": [m for m in {SIMULATOR!r} if m in sys.modules]}}
        for argv in [["--help"]] + [[c, "--help"] for c in {COMMANDS!r}]:
            with contextlib.redirect_stdout(io.StringIO()), contextlib.suppress(SystemExit):
                main(argv)
            found[" ".join(argv)] = [m for m in {SIMULATOR!r} if m in sys.modules]
        print(json.dumps(found))
    """)
    assert not any(loaded.values()), {k: v for k, v in loaded.items() if v}


def test_the_gains_and_bench_modules_are_imported_for_their_command_only():
    loaded = fresh("""
        import contextlib, io, json, sys
        from trackctl.cli.main import main
        mods = ("trackctl.chapter.gains", "trackctl.bench.loop")
        found = {}
        for argv in (["--help"], ["run", "--help"], ["gains", "--help"], ["bench", "--help"]):
            with contextlib.redirect_stdout(io.StringIO()), contextlib.suppress(SystemExit):
                main(argv)
            found[" ".join(argv)] = [m for m in mods if m in sys.modules]
        print(json.dumps(found))
    """)
    assert loaded == {
        "--help": [],
        "run --help": [],
        "gains --help": ["trackctl.chapter.gains"],
        "bench --help": ["trackctl.chapter.gains", "trackctl.bench.loop"],
    }


@pytest.mark.parametrize("command", ["gains", "bench"])
def test_options_declared_on_use_give_the_help_declared_at_once(command, capsys):
    from trackctl.bench.loop import add_arguments as bench_arguments
    from trackctl.chapter.gains import add_arguments as gains_arguments
    from trackctl.cli.main import main

    with pytest.raises(SystemExit):
        main([command, "--help"])
    shown = capsys.readouterr().out
    eager = argparse.ArgumentParser(prog=f"trackctl {command}")
    {"gains": gains_arguments, "bench": bench_arguments}[command](eager)
    assert shown == eager.format_help()


def test_list_reads_the_registries_without_importing_them():
    out = fresh(f"""
        import contextlib, io, json, sys
        from trackctl.cli.main import main
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            code = main(["list"])
        print(json.dumps({{"code": code, "loaded": [m for m in {SIMULATOR!r} if m in sys.modules],
                          "controllers": [m for m in sys.modules if m.startswith("trackctl.controllers.")],
                          "stdout": buf.getvalue()}}))
    """)  # fmt: skip
    assert out["code"] == 0 and out["loaded"] == [] and out["controllers"] == [], out
    from trackctl import models, plugins
    from trackctl.scenario.schema import builtin_scenarios_dir

    lines = out["stdout"].splitlines()
    assert lines[0] == "models:      " + ", ".join(models.names())
    for info in plugins.available():
        assert any(line.split()[:2] == [info.name, info.space] and info.summary in line for line in lines)
    scenarios = sorted(p.stem for p in builtin_scenarios_dir().glob("*.yaml"))
    assert "scenarios:   " + ", ".join(scenarios) in lines


def test_run_imports_only_what_running_needs(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}  # the command's own default
    out = fresh(f"""
        import json, sys
        from trackctl.cli.main import main
        sys.argv = ["trackctl", "run", "single_joint_step", "--set", "sim.duration=0.05", "--no-rerun",
                    "--quiet", "--out", {str(tmp_path / "run")!r}]
        code = main()
        never = ("scipy", "matplotlib", "rerun", "glfw", "mujoco.glfw", "trackctl.chapter.gains",
                 "trackctl.chapter.analyze", "trackctl.bench", "trackctl.output.report",
                 "trackctl.output.recording", "trackctl.output.live", "trackctl.sweep")
        print(json.dumps({{"code": code, "loaded": [m for m in never if m in sys.modules],
                          "mujoco": "mujoco" in sys.modules}}))
    """, env=env)  # fmt: skip
    assert out == {"code": 0, "loaded": [], "mujoco": True}


def test_the_catalog_reads_what_the_modules_define():
    from trackctl import models, plugins
    from trackctl.scenario.build import INTEGRATORS
    from trackctl.scenario.schema import builtin_scenarios_dir

    assert catalog.integrator_names() == tuple(INTEGRATORS)
    assert catalog.model_names() == models.names()
    assert catalog.scenario_names() == sorted(p.stem for p in builtin_scenarios_dir().glob("*.yaml"))
    assert catalog.controllers() == plugins.available()


def test_every_builtin_controller_is_read_from_its_source():
    """Else ``trackctl list`` imports it (and MuJoCo): right, but slow."""
    from trackctl import plugins

    unread = [t for t in plugins._builtin().values() if catalog._static_row(t) is None]
    assert not unread
    assert catalog._dict_keys("trackctl.scenario.build", "INTEGRATORS") is not None
    assert catalog._dict_keys("trackctl.models", "_REGISTRY") is not None


def test_a_definition_in_another_form_is_not_read(tmp_path, monkeypatch):
    (tmp_path / "catalog_probe.py").write_text(
        textwrap.dedent("""
        from trackctl.controller import Controller as Base
        import functools

        LITERAL = {"a": 1, "b": 2}
        CALLED = dict(a=1)
        CHANGED = {"a": 1}
        CHANGED["b"] = 2
        SPLAT = {**CALLED}
        TWICE = {"a": 1}
        TWICE = {"b": 1}


        class Inherits(Base):
            "First line.\\n\\n    More."


        class Own(Inherits):
            "Own."
            space = "task"


        class Computed(Base):
            space = "ta" + "sk"


        class Two(Own, Base):
            pass


        @functools.total_ordering
        class Decorated(Own):
            pass
        """),
        encoding="utf-8",
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    assert catalog._dict_keys("catalog_probe", "LITERAL") == ("a", "b")
    for name in ("CALLED", "CHANGED", "SPLAT", "TWICE", "MISSING"):
        assert catalog._dict_keys("catalog_probe", name) is None, name
    assert catalog._static_row("catalog_probe:Inherits") == ("joint", "First line.")
    assert catalog._static_row("catalog_probe:Own") == ("task", "Own.")
    for name in ("Computed", "Two", "Decorated", "Missing"):
        assert catalog._static_row(f"catalog_probe:{name}") is None, name
    assert catalog._dict_keys("no_such_module_anywhere", "X") is None


def test_gains_requests_default_to_the_scenarios_sim_section():
    from trackctl.chapter.gains import GainsRequest
    from trackctl.scenario.schema import SimConfig
    from trackctl.sim.drive import DriveConfig

    req = GainsRequest("joint", (4.0,), 0.0, DriveConfig())
    sim = SimConfig()
    assert (req.control_period, req.timestep, req.integrator) == (
        sim.control_period,
        sim.timestep,
        sim.integrator,
    )
