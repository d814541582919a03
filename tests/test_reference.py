"""The reference and the law in blocks of ticks (trackctl.scenario.reference, the loop's seams): a run in
small blocks is the same run, to the bit, as one in a single block, for every kind of law and
trajectory; a Cartesian path converted block by block is the whole conversion; memory holds two blocks."""

from __future__ import annotations

import os
import signal
from dataclasses import fields

import numpy as np
import pytest

from trackctl.controller import Controller, EngineTable
from trackctl.errors import ConfigError
from trackctl.run import build_simulation
from trackctl.scenario import reference
from trackctl.scenario.hints import range_violations, reference_range_violations
from trackctl.scenario.schema import load_scenario
from trackctl.sim.log import Collect, Log
from trackctl.sim.loop import Simulation

BLOCK = 37  # ticks: prime, so that the seams fall anywhere in the loop's chunks and the laws' own blocks
FAST = {"sim.timestep": 0.0005, "sim.control_period": 0.001}

CASES = {
    "pd": ("ur5_quintic_pd", {"sim.duration": 0.3}),
    "pid (its integral goes on across the seams)": ("ur5_quintic_pid", {"sim.duration": 0.3}),
    "pd_gravity at the measured state": ("ur5_quintic_pd_gravity", {"sim.duration": 0.3}),
    "pd_gravity at the desired state": (
        "ur5_quintic_pd_gravity", {"sim.duration": 0.3, "controller.compensate_at": "desired"},
    ),
    "computed_torque": ("ur5_quintic_computed_torque", {"sim.duration": 0.3}),
    "feedforward": ("planar2_feedforward", {"sim.duration": 0.3}),
    "partitioned with integral (update form)": (
        "cubic_spring_partitioned_integral", {"sim.duration": 0.3, "disturbances": []},
    ),
    "cartesian_decoupled on a circle (9.6.1 path)": ("ur5_circle_cartesian_decoupled", {"sim.duration": 0.4}),
    "cartesian_decoupled, redundant, on a line": ("panda_line_cartesian_decoupled", {"sim.duration": 0.6}),
    "cartesian_pd": ("ur5_line_cartesian_pd", {"sim.duration": 0.5}),
    "ik_joint (converted reference)": ("ur5_circle_ik_joint", {"sim.duration": 0.4}),
}  # fmt: skip


def run_in_blocks(name: str, overrides: dict, block: int) -> tuple[Log, dict]:
    scenario = load_scenario(name, {**FAST, **overrides})
    sim = build_simulation(scenario, block_ticks=block)
    assert sim.reference.blocks == -(-sim.n_ticks // block)  # in blocks indeed (no hook makes it one)
    outcome = sim.run()
    assert outcome.status == "ok"
    return outcome.log, sim.controller.metrics()


@pytest.mark.parametrize("case", list(CASES))
def test_a_run_in_blocks_is_the_run_in_one(case: str) -> None:
    name, overrides = CASES[case]
    whole, whole_metrics = run_in_blocks(name, overrides, 100_000)
    blocks, block_metrics = run_in_blocks(name, overrides, BLOCK)
    _assert_same(case, whole, blocks)
    assert whole_metrics == block_metrics
    assert np.max(np.abs(whole.q_des[-1] - whole.q_des[0])) > 1e-3  # the reference moves across the seams


@pytest.mark.parametrize("block", [1, 2, 3])
def test_the_smallest_blocks_too(block: int) -> None:
    """Blocks of one tick: every log block is one row (each a copy of its own), none is empty."""
    whole, _ = run_in_blocks("ur5_quintic_pd", {"sim.duration": 0.02}, 100_000)
    blocks, _ = run_in_blocks("ur5_quintic_pd", {"sim.duration": 0.02}, block)
    _assert_same(f"blocks of {block}", whole, blocks)


def _assert_same(case: str, whole: Log, blocks: Log) -> None:
    assert whole.rows == blocks.rows
    for f in fields(Log):
        a, b = getattr(whole, f.name), getattr(blocks, f.name)
        if isinstance(a, np.ndarray):
            np.testing.assert_array_equal(a, b, err_msg=f"{case}: {f.name}")


def test_a_long_cartesian_run_converts_its_later_blocks_again_to_the_same_run(monkeypatch) -> None:
    """Past KEPT_BYTES the first pass keeps only where each block starts: the loop converts it again."""
    name, overrides = CASES["ik_joint (converted reference)"]
    whole, _ = run_in_blocks(name, overrides, 100_000)
    monkeypatch.setattr(reference, "KEPT_BYTES", 0)
    converted = []
    convert = reference._CartesianReference._convert
    monkeypatch.setattr(
        reference._CartesianReference, "_convert", lambda self, k: converted.append(k) or convert(self, k)
    )
    blocks, _ = run_in_blocks(name, overrides, BLOCK)
    count = -(-whole.rows // BLOCK)
    assert converted == [*range(count), *range(count)]  # the first pass, then each block once in the run
    np.testing.assert_array_equal(whole.q, blocks.q)
    np.testing.assert_array_equal(whole.q_des, blocks.q_des)


def test_a_cartesian_path_converted_block_by_block_is_the_whole_conversion() -> None:
    scenario = load_scenario("ur5_circle_ik_joint", {**FAST, "sim.duration": 0.5})
    whole = build_simulation(scenario).reference
    blocks = build_simulation(scenario, block_ticks=BLOCK).reference
    assert whole.blocks == 1 and blocks.blocks == -(-500 // BLOCK)
    a, b = whole.rows(0, 500), blocks.rows(0, 500)
    for key in ("times", "q", "dq", "ddq", "x", "quat", "dx", "ddx"):
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key), err_msg=key)
    assert whole.metrics == blocks.metrics  # the notes on the conversion (ik_*) cover the whole path
    # a block asked for again (after the first pass moved on) is converted again, to the same bits
    again = blocks.table(3)
    np.testing.assert_array_equal(again.q, a.q[3 * BLOCK : 4 * BLOCK])
    assert again.first == 3 * BLOCK


def test_the_reference_keeps_two_blocks_and_the_log_none() -> None:
    scenario = load_scenario("ur5_quintic_pd", {**FAST, "sim.duration": 0.5})
    sim = build_simulation(scenario, block_ticks=BLOCK)
    log = sim.run().log
    assert len(sim.reference._cache) <= 2
    assert log.q_des.base is None or log.q_des.base.shape[0] == log.rows  # a copy, not a block's view


def test_a_range_violation_in_a_later_block_is_found_where_the_whole_reference_has_it() -> None:
    home, out = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785], [0.0, -0.785, 0.0, 0.2, 0.0, 4.0, 0.785]
    raw = {
        "robot": {"model": "panda"},
        "sim": {"duration": 1.0, "joint_range": "ignore"},
        "trajectory": {"type": "quintic", "waypoints": [home, home, out], "times": [0, 0.5, 1.0]},
        "controller": {"type": "pd", "wn": 20, "negative_kv": "allow"},
        "output": {"rerun": False},
    }  # fmt: skip
    scenario = load_scenario(raw)
    sim = build_simulation(scenario, block_ticks=BLOCK)
    model, names = sim.robot.model, sim.robot.joint_names
    found = reference_range_violations(model, names, sim.reference)
    whole = sim.reference.rows(0, sim.n_ticks)
    assert found == range_violations(model, names, whole.times, whole.q)
    assert len(found) == 2 and found[0].time > 0.5  # both joints, past the first blocks


def test_a_law_whose_start_raises_at_a_later_block_ends_the_run_there() -> None:
    """The ticks before the block are kept (and the run says failed, in the controller)."""
    scenario = load_scenario("ur5_quintic_pd", {**FAST, "sim.duration": 0.3})
    sim = build_simulation(scenario, block_ticks=BLOCK)
    start = type(sim.controller).start

    def start_or_fail(self, run):
        if run.reference.first >= 2 * BLOCK:
            raise RuntimeError("no law for this block")
        return start(self, run)

    sim.controller.start = start_or_fail.__get__(sim.controller)  # type: ignore[method-assign]
    outcome = sim.run()
    assert outcome.status == "failed" and "no law for this block" in outcome.failure
    assert outcome.log.rows == 2 * BLOCK
    assert outcome.failed_time == pytest.approx(2 * BLOCK * sim.control_period)


class OwnStart(Controller):
    """A law with its own start written for one call a run (state made there, law(i) by run tick)."""

    name = "own_start"

    def start(self, run):
        self.calls = getattr(self, "calls", 0) + 1
        count, out, rows = [0], run.command, run.reference.rows

        def law(i: int) -> None:
            assert i == count[0] < rows  # the run's tick: one block, from 0
            count[0] += 1
            out[:] = 0.0

        return law


def _with(sim, controller):  # the same run with another controller on its plant
    return Simulation(sim.robot, controller, sim_trajectory(), control_period=sim.control_period,
                      duration=sim.n_ticks * sim.control_period, block_ticks=BLOCK)  # fmt: skip


def sim_trajectory():
    return load_scenario("ur5_quintic_pd").trajectory


def test_a_controller_with_its_own_start_gets_the_whole_run_unless_it_says_blockwise() -> None:
    sim = build_simulation(load_scenario("ur5_quintic_pd", {**FAST, "sim.duration": 0.2}), block_ticks=BLOCK)
    own = OwnStart(None, sim.controller.plant)
    assert not own.blockwise() and sim.controller.blockwise()
    run = _with(sim, own)
    assert run.reference.blocks == 1
    assert run.run().status == "ok" and own.calls == 1

    class SaysSo(OwnStart):
        def blockwise(self) -> bool:
            return True

        def start(self, run):
            self.calls = getattr(self, "calls", 0) + 1
            rows, out = run.reference.rows, run.command

            def law(j: int) -> None:
                assert 0 <= j < rows
                out[:] = 0.0

            return law

    says = SaysSo(None, sim.controller.plant)
    assert _with(sim, says).run().status == "ok" and says.calls == -(-sim.n_ticks // BLOCK) > 1

    class MyPD(type(sim.controller)):  # a built-in's subclass with a start of its own: one block again
        def start(self, run):
            return super().start(run)

    assert not MyPD(sim.controller.params, sim.controller.plant).blockwise()


def test_an_engine_law_on_a_block_is_refused_naming_the_declaration() -> None:
    class Engine(Controller):
        def blockwise(self) -> bool:
            return True  # but forgets runs_in_engine()

        def start(self, run):
            return EngineTable(np.zeros((run.reference.rows, run.model.nu)))

    sim = build_simulation(load_scenario("ur5_quintic_pd", {**FAST, "sim.duration": 0.2}), block_ticks=BLOCK)
    with pytest.raises(ConfigError, match="runs_in_engine"):
        _with(sim, Engine(None, sim.controller.plant)).run()


def test_a_law_that_raises_at_the_first_tick_fails_the_run_with_no_rows() -> None:
    sim = build_simulation(load_scenario("ur5_quintic_pd", {**FAST, "sim.duration": 0.2}))

    class Broken(Controller):
        def update(self, state, ref, out):
            raise RuntimeError("no command")

    outcome = _with(sim, Broken(None, sim.controller.plant)).run()
    assert outcome.status == "failed" and outcome.log.rows == 0 and outcome.log.ee_des is not None


@pytest.mark.parametrize("when", ["before", "after"])
def test_ctrl_c_while_a_block_is_sent_sends_it_once(when: str) -> None:
    """A Ctrl-C that comes while a block goes to the sink (before or after the sink stores it) stops the
    run after the block: every tick once, none lost, none twice."""

    class Interrupting(Collect):
        raised = False

        def add(self, log, first):
            signal_now = first > 0 and not self.raised
            if signal_now and when == "before":
                os.kill(os.getpid(), signal.SIGINT)
            super().add(log, first)
            if signal_now and when == "after":
                os.kill(os.getpid(), signal.SIGINT)
            self.raised = self.raised or signal_now

    sim = build_simulation(load_scenario("ur5_quintic_pd", {**FAST, "sim.duration": 0.3}), block_ticks=BLOCK)
    outcome = sim.run(sink=Interrupting())
    assert outcome.status == "interrupted"
    ticks = np.round(outcome.log.time / sim.control_period).astype(int)
    np.testing.assert_array_equal(ticks, np.arange(len(ticks)))  # every tick once, in order
    assert len(ticks) == outcome.sim_steps // sim.substeps > 2 * BLOCK - 2  # what ran: two blocks and more
