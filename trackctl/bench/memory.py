"""Peak memory against run length: ``python -m trackctl.bench.memory [--durations 60,600] [--no-rerun]``.

Runs ``trackctl run SCENARIO --set sim.duration=T`` (default the UR5 quintic PD scenario, writing the
table and the recording into a temporary directory) as a fresh process for each duration and prints
its peak resident memory (``ru_maxrss`` of the child), the files' sizes and the wall time. The loop
logs in blocks and the files are written as it runs (:mod:`trackctl.output.stream`); the reference and
the law's own per-tick tables are made one block of ticks at a time (:mod:`trackctl.scenario.reference`,
at most two blocks of :data:`~trackctl.sim.log.BLOCK_TICKS` ticks held). What still grows with the run
is the tick times (8 bytes a tick: 4.8 MB at 600 s) and the files on disk. The target (issue 17): the
longest run's peak within 10 % of the first's.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path


def measure(
    scenario: str, duration: float, out: Path, rerun: bool, settings: Sequence[str] = ()
) -> dict[str, float]:
    """Peak RSS [MB], wall time [s] and file sizes [MB] of one ``trackctl run`` of ``duration`` s (with
    the ``--set`` ``settings``)."""
    command = [sys.executable, "-m", "trackctl", "run", scenario, "--set", f"sim.duration={duration}",
               *(a for s in settings for a in ("--set", s)),
               "--out", str(out), "--overwrite", "--quiet"] + ([] if rerun else ["--no-rerun"])  # fmt: skip
    start = time.perf_counter()
    proc = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - start
    stderr = proc.stderr.read().decode() if proc.stderr is not None else ""
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"trackctl run failed for sim.duration={duration}: {stderr.strip()}")
    sizes = {p.name: p.stat().st_size / 1e6 for p in out.iterdir() if p.suffix in (".parquet", ".rrd")}
    return {
        "rss_mb": usage.ru_maxrss / 1024.0,  # Linux: kB
        "wall_s": wall,
        "parquet_mb": sizes.get("timeseries.parquet", 0.0),
        "rrd_mb": sizes.get("recording.rrd", 0.0),
    }


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m trackctl.bench.memory", description=__doc__)
    parser.add_argument("--scenario", default="ur5_quintic_pd")
    parser.add_argument("--durations", default="60,600", help="simulated seconds, comma-separated")
    parser.add_argument("--no-rerun", action="store_true", help="no recording")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="also this key in every run (repeatable): sim.timestep=0.0005")  # fmt: skip
    args = parser.parse_args(argv)
    from trackctl.scenario.schema import load_scenario

    base = load_scenario(args.scenario)
    durations = [float(d) for d in args.durations.split(",")]
    nj, period = len(base.joint_names), base.sim.control_period
    print(f"peak memory of `trackctl run {args.scenario}` ({nj} joints, control period {period * 1e3:g} ms, "
          f"{'no recording' if args.no_rerun else 'table and recording'})")  # fmt: skip
    header = ("duration [s]", "ticks", "peak RSS [MB]", "vs first", "parquet [MB]", ".rrd [MB]", "wall [s]")
    print(" | ".join(header))
    first = None
    with tempfile.TemporaryDirectory(prefix="trackctl-memory-") as tmp:
        for duration in durations:
            m = measure(args.scenario, duration, Path(tmp) / f"run{duration:g}", not args.no_rerun, args.set)
            ticks = round(duration / period)
            first = m["rss_mb"] if first is None else first
            cells = (f"{duration:g}", str(ticks), f"{m['rss_mb']:.0f}", f"{m['rss_mb'] / first:.2f}",
                     f"{m['parquet_mb']:.1f}", f"{m['rrd_mb']:.0f}",
                     f"{m['wall_s']:.1f}")  # fmt: skip
            print(" | ".join(cells))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
