"""Where a control tick's instructions go: ``python -m trackctl.bench.tickprofile`` (needs valgrind).

For each case of the loop benchmark (:mod:`trackctl.bench.loop`: the same scenarios), valgrind's
callgrind counts the instructions of (a) the raw loop, ``mj_step`` with constant controls, and (b) the
bare loop, ``Simulation.run(log=False)``, each in a fresh process at two run lengths; their difference
divided by the ticks between them is the cost of one tick, without imports or set-up. Each tick's
instructions are split by where the code lives:

* ``MuJoCo C``: ``libmujoco`` (the physics, and the law's Jacobians, ``mj_solveM`` …);
* ``bindings``: MuJoCo's Python bindings (pybind11: argument checks, array conversion);
* ``NumPy``: NumPy's C code (ufuncs, ``ndarray.dot``, BLAS);
* ``Python``: the CPython interpreter (the loop's and the law's bytecode, calls, attribute lookups);
* ``other``: libc, the allocator, the dynamic linker.

The ratio b/a of instructions is what the timed ratio of ``trackctl bench`` would be if every
instruction took the same time; counts do not change with the machine's load. ``--quick`` profiles
the UR5 only.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path

#: The parts a tick's instructions are split into, and the shared objects each one lives in.
PARTS = ("MuJoCo C", "bindings", "NumPy", "Python", "other")
_OBJECTS = (
    ("MuJoCo C", re.compile(r"libmujoco")),
    ("bindings", re.compile(r"/mujoco/_[a-z_]+\.cpython")),
    ("NumPy", re.compile(r"numpy|openblas")),
    ("Python", re.compile(r"libpython|/bin/python")),
)
_LINE = re.compile(r"^\s*([\d,]+)\s+\([^)]*\)\s+.*\[(.+)\]\s*$")


def part_of(obj: str) -> str:
    """The part (:data:`PARTS`) of the shared object ``obj``."""
    for part, pattern in _OBJECTS:
        if pattern.search(obj):
            return part
    return "other"


def split_by_part(annotated: str) -> dict[str, int]:
    """Exclusive instructions per part from ``callgrind_annotate --inclusive=no`` output."""
    out = dict.fromkeys(PARTS, 0)
    for line in annotated.splitlines():
        match = _LINE.match(line)
        if match:
            out[part_of(match.group(2))] += int(match.group(1).replace(",", ""))
    return out


def child(robot: str, controller: str, label: str, kind: str, steps: int, built: int) -> None:
    """In the profiled process: one raw or bare run of the first ``steps`` physics steps of one case
    built for ``built`` steps (so that building it, the reference included, costs the same in both
    processes of a pair)."""
    import warnings

    from trackctl.bench.loop import Bench, cases

    warnings.simplefilter("ignore")
    case = next(c for c in cases([robot], [controller], built) if c.label == label)
    with tempfile.TemporaryDirectory(prefix="trackctl-tickprofile-") as tmp:
        bench = Bench(case, Path(tmp))
        bench.steps = steps
        if kind == "raw":
            bench.raw()
        else:
            bench.sim.n_ticks = steps // bench.sim.substeps  # the first ticks of the built run
            bench.sim.run(log=False)


def count(case: tuple[str, str, str], kind: str, steps: int, built: int, tmp: Path) -> dict[str, int]:
    """Instructions per part of one profiled child."""
    robot, controller, label = case
    out = tmp / f"cg.{robot}.{controller}.{kind}.{steps}"
    code = (
        "from trackctl.bench.tickprofile import child; "
        f"child({robot!r}, {controller!r}, {label!r}, {kind!r}, {steps}, {built})"
    )
    # the same hashes in every child (imports then cost the same); BLAS without a thread pool, whose
    # idle threads callgrind would count
    env = {**os.environ, "MUJOCO_GL": "disable", "PYTHONHASHSEED": "0", "OPENBLAS_NUM_THREADS": "1"}
    subprocess.run(
        ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", sys.executable, "-c", code],
        check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env,
    )  # fmt: skip
    annotated = subprocess.run(
        ["callgrind_annotate", "--inclusive=no", "--threshold=100", str(out)],
        check=True, capture_output=True, text=True,
    ).stdout  # fmt: skip
    out.unlink()
    return split_by_part(annotated)


def per_tick(short: Mapping[str, int], long: Mapping[str, int], ticks: int) -> dict[str, float]:
    """Instructions per tick and part: the difference of two run lengths."""
    return {p: (long[p] - short[p]) / ticks for p in PARTS}


def profile(cases: Sequence[tuple[str, str, str]], short: int, long: int) -> list[dict[str, object]]:
    """For each (robot, controller type, label) case: raw and bare instructions per tick and part."""
    rows: list[dict[str, object]] = []
    with tempfile.TemporaryDirectory(prefix="trackctl-tickprofile-") as tmp:
        for case in cases:
            row: dict[str, object] = {"robot": case[0], "case": case[2]}
            for kind in ("raw", "bare"):
                row[kind] = per_tick(
                    count(case, kind, short, long, Path(tmp)),
                    count(case, kind, long, long, Path(tmp)),
                    long - short,
                )
            rows.append(row)
            print(table([row], header=len(rows) == 1), flush=True)
    return rows


def table(rows: Sequence[Mapping[str, object]], header: bool = True) -> str:
    """Markdown rows: per tick, raw total, bare total, b/a, and the bare tick's parts beyond raw."""
    lines = []
    if header:
        cols = ["robot", "case", "raw [k instr]", "bare [k instr]", "b/a"]
        cols += [f"+ {p} [k]" for p in PARTS]
        lines += ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        raw, bare = r["raw"], r["bare"]
        assert isinstance(raw, dict) and isinstance(bare, dict)
        a, b = sum(raw.values()), sum(bare.values())
        extra = [f"{(bare[p] - raw[p]) / 1e3:+.1f}" for p in PARTS]
        lines.append(f"| {r['robot']} | {r['case']} | {a / 1e3:.1f} | {b / 1e3:.1f} | {b / a:.2f} | "
                     + " | ".join(extra) + " |")  # fmt: skip
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m trackctl.bench.tickprofile", description=__doc__)
    parser.add_argument("--robots", default="ur5,panda")
    parser.add_argument("--controllers", default="pd,pd_gravity,computed_torque,cartesian_decoupled")
    parser.add_argument("--ticks", type=int, default=2000, help="ticks between the two run lengths")
    parser.add_argument("--quick", action="store_true", help="the UR5 only")
    parser.add_argument("--json", metavar="FILE", help="also write the counts as JSON")
    args = parser.parse_args(argv)
    if shutil.which("valgrind") is None or shutil.which("callgrind_annotate") is None:
        print("tickprofile: needs valgrind (apt-get install -y valgrind)", file=sys.stderr)
        return 2
    from trackctl.bench.loop import cases

    robots = ["ur5"] if args.quick else args.robots.split(",")
    chosen = [
        (c.robot, c.controller, c.label)
        for c in cases(robots, args.controllers.split(","), 1)
        if c.label == c.controller  # the Python laws, as the loop-ratio targets name them
    ]
    print(f"instructions per tick (callgrind; difference of {200} and {200 + args.ticks} ticks, thousands)")
    rows = profile(chosen, 200, 200 + args.ticks)
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
