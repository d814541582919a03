"""trackctl.environment: the defaults every trackctl process runs with; the user's own settings win."""

from __future__ import annotations

import os
import subprocess
import sys

from trackctl.environment import PROCESS_ENV, THREAD_VARS, apply_defaults


def test_defaults_fill_only_what_the_user_left_unset(monkeypatch):
    for var in (*PROCESS_ENV, *THREAD_VARS):
        monkeypatch.delenv(var, raising=False)
    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "4")
    added = apply_defaults()
    assert os.environ["OPENBLAS_NUM_THREADS"] == "4"
    assert added == ["MUJOCO_GL"] and os.environ["MUJOCO_GL"] == "disable"
    for var in THREAD_VARS:  # a thread count of the user's: none of the others is set beside it
        assert var == "OPENBLAS_NUM_THREADS" or var not in os.environ


def test_with_no_setting_of_the_users_every_default_is_set(monkeypatch):
    for var in (*PROCESS_ENV, *THREAD_VARS):
        monkeypatch.delenv(var, raising=False)
    assert set(apply_defaults()) == set(PROCESS_ENV)
    assert all(os.environ[v] == PROCESS_ENV[v] for v in PROCESS_ENV)


def test_the_command_runs_with_one_blas_thread_before_numpy_is_imported():
    """The trackctl command sets them first: NumPy's OpenBLAS then starts no thread pool."""
    code = (
        "import sys; from trackctl.cli.main import main; sys.argv = ['trackctl', 'list']; main(); "
        "assert 'numpy' not in sys.modules; "
        "import os, numpy; print(os.environ['OPENBLAS_NUM_THREADS'], os.environ['MUJOCO_GL'])"
    )
    env = {k: v for k, v in os.environ.items() if k not in PROCESS_ENV and k not in THREAD_VARS}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    assert out.stdout.splitlines()[-1] == "1 disable"
