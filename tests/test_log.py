"""The loop's log in blocks (trackctl.sim.log): the blocks join into exactly the log of one buffer, and
a thinned log keeps every stride-th tick within its cap."""

from __future__ import annotations

from dataclasses import fields

import numpy as np
import pytest

import trackctl.sim.loop as loop
from trackctl.run import build_simulation
from trackctl.scenario.schema import load_scenario
from trackctl.sim.log import Collect, Log, LogSink, Thinned


def scenario(substeps: int = 1, duration: float = 0.4) -> dict:
    h = 0.0005
    return {
        "robot": {"model": "ur5"},
        "sim": {"timestep": h, "control_period": substeps * h, "duration": duration},
        "trajectory": {"type": "quintic", "waypoints": ["home", [0.3, -1.4, 1.4, -1.6, -1.5, 0.2]],
                       "times": [0, duration]},
        "controller": {"type": "pd", "wn": 20},
        "output": {"rerun": False},
    }  # fmt: skip


class Blocks(LogSink):
    """Records the blocks the loop sends."""

    def __init__(self) -> None:
        self.firsts: list[int] = []
        self.rows: list[int] = []
        self.whole = Collect()

    def add(self, log: Log, first: int) -> None:
        self.firsts.append(first)
        self.rows.append(log.rows)
        self.whole.add(log, first)

    def log(self) -> Log:
        return self.whole.log()


def same(a: Log, b: Log) -> None:
    for f in fields(Log):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            np.testing.assert_array_equal(x, y, err_msg=f.name)
        else:
            assert x == y, f.name


@pytest.mark.parametrize("substeps", [1, 2])  # the drive torque: a tick late from the sensors / copied
def test_blocks_join_into_the_log_of_one_buffer(monkeypatch, substeps):
    sim = build_simulation(load_scenario(scenario(substeps)))
    whole = sim.run().log
    monkeypatch.setattr(loop, "BLOCK_TICKS", 50)
    blocks = Blocks()
    outcome = sim.run(sink=blocks)
    assert len(blocks.rows) > 3 and max(blocks.rows) <= 50 + sim.n_ticks // 200
    assert blocks.firsts == list(np.cumsum([0, *blocks.rows[:-1]]))  # consecutive, in order
    assert sum(blocks.rows) == sim.n_ticks == outcome.log.rows
    same(outcome.log, whole)


def test_a_live_view_reads_the_rows_still_in_the_buffer(monkeypatch):
    monkeypatch.setattr(loop, "BLOCK_TICKS", 50)
    sim = build_simulation(load_scenario(scenario()))
    seen: list[Log] = []
    sim.run(watch=lambda done: seen.append(sim.log_rows(max(0, done - 20), done - 1)))
    whole = sim.run().log
    for part in seen:
        ticks = np.rint(part.time / sim.control_period).astype(int)
        np.testing.assert_array_equal(part.q, whole.q[ticks])


def test_thinned_keeps_every_stride_th_tick_within_its_cap():
    sim = build_simulation(load_scenario(scenario(duration=0.3)))
    whole = sim.run().log
    thin = Thinned(cap=100)
    for first in range(0, whole.rows, 37):  # blocks of any size
        n = min(37, whole.rows - first)
        part = Log(**{f.name: (v[first : first + n] if isinstance(v, np.ndarray) else v)
                      for f in fields(Log) for v in [getattr(whole, f.name)]})  # fmt: skip
        part.rows = n
        thin.add(part, first)
    kept = thin.log()
    assert whole.rows == 600 and thin.stride == 8 and kept.rows == 75 <= thin.cap
    np.testing.assert_array_equal(kept.time, whole.time[::8])
    np.testing.assert_array_equal(kept.body_xquat, whole.body_xquat[::8])
    short = Thinned(cap=1000)
    short.add(whole, 0)
    same(short.log(), whole)  # a run within the cap is kept whole
