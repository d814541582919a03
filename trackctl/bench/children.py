"""The child processes of the sweep benchmark's part 1 (:mod:`trackctl.bench.sweep`): the whole
``trackctl`` command with the sweep's timings written out, and a raw ``mj_step`` loop.

Only the standard library at the top: what a child imports is what it measures.
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any


def cli_child(argv: Sequence[str]) -> int:
    """``trackctl ARGV`` in this process (a child of :func:`trackctl.bench.sweep.run_command`), the
    sweep's :attr:`~trackctl.sweep.runner.SweepResult.timings` written to the JSON file ``argv[0]``."""
    import trackctl.sweep.runner as runner
    from trackctl.cli.main import main as cli_main

    path, rest = argv[0], list(argv[1:])
    real = runner.run_sweep
    found: dict[str, Any] = {}

    def timed(*args: Any, **kwargs: Any) -> Any:
        result = real(*args, **kwargs)
        found.update(result.timings, n_cases=len(result.rows), plots=len(result.plots))
        return result

    runner.run_sweep = timed
    code = cli_main(rest)
    Path(path).write_text(json.dumps(found), encoding="utf-8")
    return code


def raw_child(argv: Sequence[str]) -> None:
    """A raw ``mj_step`` loop of the model of sweep ``argv[1]``'s first case (a child of
    :func:`trackctl.bench.sweep.raw_loops`), constant controls: build it, say ``ready``, wait for a line
    on stdin, then step for ``argv[0]`` seconds and print the steps per second."""
    import mujoco

    from trackctl.scenario.build import build_robot
    from trackctl.scenario.schema import apply_overrides, parse_scenario
    from trackctl.sweep.spec import expand_cases, load_sweep, unset_keys

    seconds, sweep = float(argv[0]), load_sweep(argv[1])
    case = expand_cases(sweep)[0]
    scenario = parse_scenario(apply_overrides(unset_keys(sweep.base, sweep.unset), case.overrides),
                              sweep.base_source)  # fmt: skip
    model = build_robot(scenario).model
    data = mujoco.MjData(model)
    step = mujoco.mj_step
    for _ in range(2000):  # warm: caches, the interpreter's specialisation
        step(model, data)
    print("ready", flush=True)
    sys.stdin.readline()
    steps, start = 0, time.perf_counter()
    end = start + seconds
    while True:
        for _ in range(500):
            step(model, data)
        steps += 500
        now = time.perf_counter()
        if now >= end:
            break
    print(f"{steps / (now - start):.1f}", flush=True)
