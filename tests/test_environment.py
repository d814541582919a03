"""trackctl.environment: the defaults every trackctl process runs with; the user's own settings win."""

from __future__ import annotations

import os
import subprocess
import sys

from trackctl.environment import PROCESS_ENV, apply_defaults


def test_defaults_fill_only_what_the_user_left_unset(monkeypatch):
    for var in PROCESS_ENV:
        monkeypatch.delenv(var, raising=False)
    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "4")
    added = apply_defaults()
    assert "OPENBLAS_NUM_THREADS" not in added and os.environ["OPENBLAS_NUM_THREADS"] == "4"
    assert set(added) == set(PROCESS_ENV) - {"OPENBLAS_NUM_THREADS"}
    assert all(os.environ[v] == PROCESS_ENV[v] for v in added)


def test_the_command_runs_with_one_blas_thread_before_numpy_is_imported():
    """The trackctl command sets them first: NumPy's OpenBLAS then starts no thread pool."""
    code = (
        "import sys; from trackctl.cli.main import main; sys.argv = ['trackctl', 'list']; main(); "
        "import os, numpy; print(os.environ['OPENBLAS_NUM_THREADS'], os.environ['MUJOCO_GL'])"
    )
    env = {k: v for k, v in os.environ.items() if k not in PROCESS_ENV}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    assert out.stdout.splitlines()[-1] == "1 disable"
