"""Command line: a thin layer over the Python API.

    trackctl run SCENARIO.yaml [--out DIR] [--set key.path=value ...] [--no-rerun] [--report] [--quiet]
    trackctl model NAME_or_SCENARIO.yaml --export FILE.xml
    trackctl replay RUN_DIR_or_FILE.rrd [--web]
    trackctl list
    trackctl golden [SCENARIO ...] [--update] [--markdown] [--dir DIR]
    trackctl compare RUN_DIR RUN_DIR ... [--out DIR] [--no-rerun]
    trackctl sweep SWEEP.yaml [--out DIR] [--workers N] [--ray] [--ray-address ADDR] [--resume]
                   [--keep-runs] [--quiet]
    trackctl bench [--repeats N] [--steps N] [--robots ur5,panda] [--controllers pd,...] [--quick]
                   [--json FILE]
    trackctl gains [SCENARIO] [--load-inertia 2:8] [--wn W [--zeta Z] | --kp KP [--kv KV]]
                   [--resonance W0@J0] [--disturbance T_e] [--ramp A] [drive/sim flags] [--json]
    trackctl analyze RUN_DIR [--no-plot] [--json]

Exit codes: 0 ok, 2 invalid input, 3 simulation diverged, 4 a check failed (an ``expect:`` bound,
a golden value), 1 unexpected failure.
"""

from __future__ import annotations

import argparse
import gc
import os
import signal
import sys
import threading
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NoReturn, TextIO

from trackctl.environment import apply_defaults
from trackctl.errors import ConfigError, TrackctlError, TrackctlWarning

EXIT_CHECK_FAILED = 4  # an ``expect:`` bound or a golden value did not hold


class _Parser(argparse.ArgumentParser):
    """trackctl's parsers: usage errors exit 2; ``declare(parser)``, when given, adds a command's options
    the first time that command is parsed (its --help included), so that its module (``gains``,
    ``bench``) is imported for that command only."""

    def __init__(self, *args: Any, declare: Callable[[argparse.ArgumentParser], None] | None = None,
                 **kwargs: Any) -> None:  # fmt: skip
        super().__init__(*args, **kwargs)
        self._declare = declare

    def parse_known_args(  # type: ignore[override]  # typeshed's overloads, one signature here
        self, args: Sequence[str] | None = None, namespace: argparse.Namespace | None = None
    ) -> tuple[argparse.Namespace, list[str]]:
        declare, self._declare = self._declare, None
        if declare is not None:
            declare(self)
        return super().parse_known_args(args, namespace)

    def error(self, message: str) -> NoReturn:  # argparse's usage errors are invalid input too
        self.print_usage(sys.stderr)
        print(f"trackctl: error: {message}", file=sys.stderr)
        raise SystemExit(2)


def _gains_options(parser: argparse.ArgumentParser) -> None:
    from trackctl.chapter.gains import add_arguments

    add_arguments(parser)


def _bench_options(parser: argparse.ArgumentParser) -> None:
    from trackctl.bench.loop import add_arguments

    add_arguments(parser)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every command."""
    parser = _Parser(
        prog="trackctl", description="MuJoCo manipulator trajectory-control simulator (chapter 9)."
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    parser.set_defaults(no_plugins=False)  # the flag of run and sweep

    code_note = ("A scenario whose controller.type is a file or module (./my_law.py:MyLaw, "
                 "package.module:Class) runs that Python code: --no-plugins refuses it (for scenarios "
                 "from others).")  # fmt: skip
    run = sub.add_parser("run", help="run a scenario and write metrics, time series and a rerun recording",
                         description="Run a scenario and write metrics, time series and a rerun recording. "
                         + code_note)  # fmt: skip
    run.add_argument("scenario", help="scenario YAML file, or the name of a shipped scenario")
    run.add_argument("--out", type=Path, help="output directory (default runs/<name>-<timestamp>/)")
    run.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY.PATH=VALUE",
                     help="override a scenario value (YAML syntax), repeatable")  # fmt: skip
    run.add_argument("--no-rerun", action="store_true", help="do not write recording.rrd")
    run.add_argument("--no-plugins", action="store_true",
                     help="refuse controllers named as a file or module (Python code)")  # fmt: skip
    run.add_argument("--overwrite", action="store_true", help="replace a run already in --out")
    run.add_argument("--quiet", action="store_true", help="print nothing but errors")
    run.add_argument("--report", action="store_true", help="also write report.png (plots and metrics table)")
    run.add_argument(
        "--check-step", action="store_true",
        help="also run at half the timestep and say how much of the tracking error is the integrator's "
        "(metrics.json: integration_error)",
    )  # fmt: skip
    run.add_argument(
        "--view", nargs="?", const="native", choices=("native", "web"),
        help="watch the run while it is computed: the native viewer, or 'web' (a browser, no display needed)",
    )  # fmt: skip
    run.add_argument(
        "--realtime", action="store_true", help="with --view: pace the simulation to the wall clock"
    )

    model = sub.add_parser("model", help="export a compiled model (drives included) as MJCF")
    model.add_argument("target", help="built-in model name or scenario YAML")
    model.add_argument("--export", type=Path, required=True, metavar="FILE.xml")
    model.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY.PATH=VALUE")

    replay = sub.add_parser(
        "replay", help="open a recording in the rerun viewer",
        description="Open a run's recording.rrd (or any .rrd) in the rerun viewer shipped with rerun-sdk; "
        "--web serves it to a browser on localhost, for machines without a display.",
    )  # fmt: skip
    replay.add_argument("target", type=Path, help="run directory or .rrd file")
    replay.add_argument("--web", action="store_true", help="serve to a browser instead of the native viewer")

    listing = sub.add_parser("list", help="list models, controllers (built-in and installed) and scenarios")
    listing.add_argument("controller", nargs="?", help="a controller: its parameters, units and defaults")

    sub.add_parser("gains", help="the chapter's gain design (9.1.3/9.1.4)", declare=_gains_options)
    analyze = sub.add_parser("analyze", help="a step/ramp/sine-sweep run against the chapter's predictions")
    analyze.add_argument("run_dir", type=Path, metavar="RUN_DIR", help="run directory")
    analyze.add_argument("--no-plot", action="store_true", help="do not write analysis.png / bode.png")
    analyze.add_argument("--json", action="store_true", help="print analysis.json instead of the table")

    sweep = sub.add_parser("sweep", help="run a gain / robustness sweep: results.parquet and plots")
    sweep.add_argument("sweep", help="sweep YAML file, or the name of a shipped sweep")
    sweep.add_argument("--out", type=Path, help="output directory (default runs/sweep-<name>-<timestamp>/)")
    sweep.add_argument("--workers", type=int, help="processes, or CPUs of a local Ray (default: all cores)")
    sweep.add_argument("--ray", action="store_true", help="run the cases as Ray tasks (needs trackctl[ray])")
    sweep.add_argument("--ray-address", metavar="ADDR",
                       help="Ray cluster HEAD:6379 (implies --ray; default $RAY_ADDRESS)")  # fmt: skip
    sweep.add_argument("--resume", action="store_true", help="skip the cases already in DIR/results.parquet")
    sweep.add_argument("--overwrite", action="store_true", help="start again in a --out that holds results")
    sweep.add_argument("--keep-runs", action="store_true", help="keep each case's run in DIR/runs/<case_id>/")
    sweep.add_argument("--no-plugins", action="store_true",
                       help="refuse controllers named as a file or module (code)")  # fmt: skip
    sweep.add_argument("--quiet", action="store_true", help="no progress bar, no summary")

    golden = sub.add_parser("golden", help="check (or --update) the golden metrics of the shipped scenarios")
    golden.add_argument("scenarios", nargs="*", metavar="SCENARIO", help="scenario names (default: all)")
    golden.add_argument("--update", action="store_true", help="regenerate the golden files; show changes")
    golden.add_argument("--markdown", action="store_true", help="print the scenario table (Markdown)")
    golden.add_argument(
        "--check-step", action="store_true",
        help="print how much of each shipped scenario's error is the integrator's (Markdown; runs each "
        "twice)",
    )  # fmt: skip
    golden.add_argument("--dir", type=Path, help="golden directory (default tests/golden)")
    golden.add_argument("--quiet", action="store_true", help="print only failures")

    compare = sub.add_parser("compare", help="compare runs: metrics table, error plot, merged recording")
    compare.add_argument("runs", nargs="+", type=Path, metavar="RUN_DIR", help="two or more run directories")
    compare.add_argument("--out", type=Path, help="output directory (default runs/compare-<timestamp>/)")
    compare.add_argument("--no-rerun", action="store_true", help="do not write compare.rrd")
    compare.add_argument("--overwrite", action="store_true", help="replace a comparison already in --out")

    sub.add_parser(
        "bench", help="benchmark the control loop against raw MuJoCo stepping", declare=_bench_options
    )
    return parser


def _overrides(items: Sequence[str]) -> dict[str, object]:
    from trackctl.scenario.schema import parse_override

    return dict(parse_override(item) for item in items)


def cmd_run(args: argparse.Namespace) -> int:
    """``trackctl run``."""
    from trackctl.output.progress import ProgressBar
    from trackctl.output.tables import expect_table, run_summary
    from trackctl.run import default_out_dir, divergence_message, run_scenario
    from trackctl.scenario.schema import load_scenario

    if args.realtime and not args.view:
        raise ConfigError("--realtime", "paces a watched run: give --view (or --view web) with it")
    scenario = load_scenario(args.scenario, _overrides(args.overrides))
    out = args.out or default_out_dir(scenario.name)
    live = None
    if args.view:
        from trackctl.output.live import LiveSpec

        live = LiveSpec(args.view, realtime=args.realtime)
    with ProgressBar.for_scenario(scenario, quiet=args.quiet) as bar:  # through the files written after
        result = run_scenario(
            scenario,
            out_dir=out,
            rerun=False if args.no_rerun else None,
            overwrite=args.overwrite,
            progress=bar.fraction,
            step=bar.step,
            live=live,
            check_step=args.check_step,
        )
        expect = result.check_expectations()
        if args.report:
            from trackctl.output.report import report_for_result

            bar.step("writing report.png")
            bounds = expect if scenario.expect else None
            result.files.append(report_for_result(result, out / "report.png", bounds))
    if not args.quiet:
        print(run_summary(result.metrics))
        if "integration_error" in result.metrics:
            from trackctl.output.tables import step_check_table

            print()
            print(step_check_table(result.metrics))
        if scenario.expect:
            print()
            print(expect_table(expect))
        print(f"wrote {', '.join(p.name for p in result.files)} to {out}")
    if not expect.passed:
        print(f"trackctl: {expect.failure_message()}", file=sys.stderr)
    if result.view is not None:  # --view web: the browser may still be loading the run
        result.view.hold()
    if result.outcome.interrupted_time is not None:
        print(f"trackctl: {divergence_message(result)}; outputs so far kept in {out}", file=sys.stderr)
        return 130
    if not result.ok:  # divergence takes precedence over failed expectations
        print(f"trackctl: {divergence_message(result)}; outputs so far kept in {out}", file=sys.stderr)
        return 3
    return 0 if expect.passed else EXIT_CHECK_FAILED


def cmd_model(args: argparse.Namespace) -> int:
    """``trackctl model NAME --export FILE.xml``."""
    from trackctl.output.export import export_model

    path = export_model(args.target, args.export, _overrides(args.overrides))
    print(f"wrote {path}")
    return 0


def cmd_replay(args: argparse.Namespace) -> int:
    """``trackctl replay``."""
    from trackctl.output.recording import open_viewer

    target: Path = args.target
    path = target / "recording.rrd" if target.is_dir() else target
    if not path.is_file():
        raise ConfigError("target", f"no recording at {path} (expected a run directory or an .rrd file)")
    code = open_viewer(path, web=args.web)
    if code != 0 and not args.web:
        print(f"trackctl: the viewer exited with code {code}; without a working display: "
              f"trackctl replay {target} --web", file=sys.stderr)  # fmt: skip
    return code


def cmd_list(args: argparse.Namespace) -> int:
    """``trackctl list [CONTROLLER]``: the registries read from their source (trackctl.catalog), so that
    listing them does not import MuJoCo."""
    from trackctl import catalog

    if args.controller:
        return _list_controller(args.controller)
    print("models:      " + ", ".join(catalog.model_names()))
    print("controllers:")
    infos = catalog.controllers()
    width = max(len(info.name) for info in infos) + 2
    for info in infos:
        origin = "" if info.origin == "built-in" else f"  [plug-in: {info.origin}, {info.target}]"
        print(f"  {info.name:<{width}}{info.space + ' space':<13}{info.summary}{origin}")
    print("scenarios:   " + ", ".join(catalog.scenario_names()))
    print(
        "A scenario's controller.type may also name your own class: ./file.py:Class or package.module:Class"
    )
    print("(that runs your Python code; docs/controllers.md#write-your-own-controller).")
    return 0


def _list_controller(ref: str) -> int:
    """``trackctl list CONTROLLER``: its parameters with kind, default and unit."""
    import dataclasses

    from trackctl import plugins
    from trackctl.config import parameter_table

    cls = plugins.resolve(ref, None, "controller")
    summary = (cls.__doc__ or "").strip().splitlines()
    print(f"{cls.name}  ({cls.space} space)  {summary[0] if summary else ''}")
    rows = parameter_table(cls.Params)
    if not rows:
        print("  no parameters")
        return 0
    width = max(len(r.name) for r in rows) + 2
    for r in rows:
        default: object
        if r.default is dataclasses.MISSING:
            default = "required"
        elif r.default is None:
            default = ""
        elif isinstance(r.default, bool):
            default = "true" if r.default else "false"
        elif dataclasses.is_dataclass(r.default):
            default = "{}"
        elif isinstance(r.default, tuple):
            default = r.default[0] if len(r.default) == 1 else list(r.default)
        else:
            default = r.default
        unit = f" [{r.unit}]" if r.unit else ""
        print(f"  {r.name:<{width}}{r.kind:<28}{default!s:<14}{r.doc}{unit}")
    return 0


def cmd_golden(args: argparse.Namespace) -> int:
    """``trackctl golden``: check, ``--update`` or ``--markdown`` the golden regression suite."""
    from trackctl.output.golden import run_golden, step_check_markdown, step_check_rows

    if args.check_step:
        rows = step_check_rows(args.scenarios or None)
        print(step_check_markdown(rows))
        worst = max((v for *_, shares in rows for v in shares.values()), default=0.0)
        return 0 if worst <= 0.1 else EXIT_CHECK_FAILED
    return run_golden(args.scenarios, update=args.update, markdown=args.markdown, golden_dir=args.dir,
                      quiet=args.quiet)  # fmt: skip


def cmd_compare(args: argparse.Namespace) -> int:
    """``trackctl compare RUN_DIR RUN_DIR ...``."""
    from trackctl.output.compare import run_compare

    return run_compare(args.runs, out=args.out, rerun=not args.no_rerun, overwrite=args.overwrite)


def cmd_sweep(args: argparse.Namespace) -> int:
    """``trackctl sweep``: exit 0 when every case ran (diverged cases included), 1 if any failed."""
    from trackctl.sweep.runner import SweepInterrupted, format_summary, run_sweep

    try:
        result = run_sweep(
            args.sweep,
            out_dir=args.out,
            backend="ray" if args.ray or args.ray_address else "local",
            workers=args.workers,
            ray_address=args.ray_address,
            resume=args.resume,
            overwrite=args.overwrite,
            keep_runs=args.keep_runs,
            progress=not args.quiet,
        )
    except SweepInterrupted as exc:
        print(f"trackctl: interrupted; {exc.done} of {exc.total} cases kept in {exc.path} "
              "(run again with --resume to finish)", file=sys.stderr)  # fmt: skip
        return 130
    for hint, count in result.warnings:  # said once, however many cases gave it
        print(f"trackctl: warning: {count} of {len(result.rows)} cases: {hint}", file=sys.stderr)
    if not args.quiet:
        print(format_summary(result))
    failed = result.counts["failed"]
    if failed:
        print(f"trackctl: {failed} case(s) failed; see the error column of {result.results_path}",
              file=sys.stderr)  # fmt: skip
        return 1
    return 0


COMMANDS = {"run": cmd_run, "model": cmd_model, "replay": cmd_replay, "list": cmd_list}
COMMANDS.update({"golden": cmd_golden, "compare": cmd_compare})
COMMANDS["sweep"] = cmd_sweep


def cmd_gains(args: argparse.Namespace) -> int:
    """``trackctl gains``: the design of trackctl.chapter.gains."""
    from trackctl.chapter.gains import main as gains_main

    return gains_main(args)


def cmd_analyze(args: argparse.Namespace) -> int:
    """``trackctl analyze RUN_DIR``: measured vs predicted (trackctl.chapter.analyze)."""
    from trackctl.chapter.analyze import main as analyze_main

    return analyze_main(args.run_dir, plot=not args.no_plot, as_json=args.json)


COMMANDS.update({"gains": cmd_gains, "analyze": cmd_analyze})


def cmd_bench(args: argparse.Namespace) -> int:
    """``trackctl bench``: the loop against raw ``mj_step`` (trackctl.bench.loop)."""
    from trackctl.bench.loop import run as bench_run

    if args.targets:  # trackctl.bench.targets
        from trackctl.bench.targets import from_bench as targets

        return targets(args)
    if args.end_to_end:  # trackctl.bench.endtoend
        from trackctl.bench.endtoend import from_bench

        return from_bench(args)
    return bench_run(args, build_parser())


COMMANDS["bench"] = cmd_bench


def _show_warning(message: Warning | str, category: type[Warning], filename: str, lineno: int,
                  file: TextIO | None = None, line: str | None = None) -> None:  # fmt: skip
    """``trackctl: warning: …`` on one line for trackctl's own warnings; Python's format for others."""
    if issubclass(category, TrackctlWarning):
        from trackctl.output.progress import ProgressBar

        ProgressBar.clear_active()  # a line of its own, not over the progress bar
        print(f"trackctl: warning: {message}", file=file or sys.stderr)
    else:
        _python_show_warning(message, category, filename, lineno, file, line)


_python_show_warning = warnings.showwarning


def _terminate(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def _mujoco_warning(message: str) -> None:
    """MuJoCo's warnings as trackctl's, instead of MuJoCo's default (stderr and ./MUJOCO_LOG.TXT: a file
    outside the run's directory). The loop installs its own while it runs (divergence detection)."""
    warnings.warn(f"MuJoCo: {message.strip()}", TrackctlWarning, stacklevel=2)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``trackctl`` console script."""
    if argv is None:  # the process is this command (console script, python -m trackctl), not a caller's
        # one BLAS thread, no MuJoCo OpenGL context, as in a sweep's workers; the user's settings win
        apply_defaults()
    args = build_parser().parse_args(argv)
    from trackctl.plugins import NO_PLUGINS_ENV

    previous = os.environ.get(NO_PLUGINS_ENV)
    if args.no_plugins:
        os.environ[NO_PLUGINS_ENV] = "1"  # for this command (a sweep's worker processes inherit it)
    try:
        return _main(args)
    finally:
        if previous is None:
            os.environ.pop(NO_PLUGINS_ENV, None)
        else:
            os.environ[NO_PLUGINS_ENV] = previous
        if argv is None:
            # The process ends next. Its last garbage collection would walk every object NumPy, MuJoCo
            # and pyarrow made (50-85 ms, 10-15 % of a short `trackctl run`): frozen, they are left to
            # the exit. Threads are still joined, atexit handlers run, modules are torn down as usual;
            # only an object that a reference cycle alone keeps is not finalised (trackctl closes its
            # files itself, and so must a plug-in).
            gc.freeze()


def _main(args: argparse.Namespace) -> int:
    """The command, with SIGTERM stopping like Ctrl-C and MuJoCo's warnings as trackctl's (both set back
    afterwards: ``main`` may be called from a notebook or a test)."""
    main_thread = threading.current_thread() is threading.main_thread()
    previous_term = signal.signal(signal.SIGTERM, _terminate) if main_thread else None  # what ran is kept
    simulates = args.command in ("run", "model", "gains", "sweep", "golden", "bench", "analyze", "compare")
    if simulates:
        import mujoco

        previous_warning = mujoco.get_mju_user_warning()
        mujoco.set_mju_user_warning(_mujoco_warning)
    try:
        return _command(args)
    finally:
        if simulates:
            mujoco.set_mju_user_warning(previous_warning)
        if main_thread:
            signal.signal(signal.SIGTERM, previous_term)


def _command(args: argparse.Namespace) -> int:
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("default", TrackctlWarning)  # shown, once each, whatever the caller filters
            warnings.showwarning = _show_warning
            return COMMANDS[args.command](args)
    except TrackctlError as exc:
        print(f"trackctl: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("trackctl: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `trackctl run ... | head`: the reader left, that is fine
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
