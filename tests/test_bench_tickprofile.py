"""trackctl.bench.tickprofile: callgrind's per-function counts summed by where the code lives (the
valgrind run itself is the benchmark's, not the tests')."""

from __future__ import annotations

from trackctl.bench.tickprofile import PARTS, per_tick, split_by_part

SITE = "/venv/lib/python3.11/site-packages"
ANNOTATED = "\n".join([
    "Ir                   file:function",
    "71,690,230 ( 9.24%)  Python/ceval.c:_PyEval_EvalFrameDefault'2 [/root/lib/libpython3.11.so.1.0]",
    f"5,000,000 ( 1.00%)  ???:mj_rne [{SITE}/mujoco/libmujoco.so.4.1.0]",
    f"2,000,000 ( 0.50%)  ???:pybind11::argument_loader [{SITE}/mujoco/_functions.cpython-311-x86_64.so]",
    f"3,000,000 ( 0.60%)  ???:DOUBLE_subtract [{SITE}/numpy/_core/_multiarray_umath.cpython-311.so]",
    f"1,000,000 ( 0.20%)  ???:dgemv_n_HASWELL [{SITE}/numpy.libs/libscipy_openblas64_-ff651d7f.so]",
    "700 ( 0.00%)  ???:memcpy [/usr/lib/x86_64-linux-gnu/libc.so.6]",
    "776,231,280 (100.0%)  PROGRAM TOTALS",
])  # fmt: skip


def test_counts_are_summed_by_where_the_code_lives() -> None:
    parts = split_by_part(ANNOTATED)
    assert parts == {"MuJoCo C": 5_000_000, "bindings": 2_000_000, "NumPy": 4_000_000,
                     "Python": 71_690_230, "other": 700}  # fmt: skip
    assert set(parts) == set(PARTS)  # the program total is no function: not counted


def test_a_tick_is_the_difference_of_two_run_lengths_per_tick() -> None:
    short = dict.fromkeys(PARTS, 1000)
    long = {**short, "NumPy": 1000 + 2000 * 3, "Python": 1000 + 2000 * 5}
    assert per_tick(short, long, 2000) == {"MuJoCo C": 0.0, "bindings": 0.0, "NumPy": 3.0, "Python": 5.0,
                                           "other": 0.0}  # fmt: skip
