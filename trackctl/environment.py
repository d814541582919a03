"""The environment a trackctl process runs in: for each variable the user has not set, its default.

* One BLAS/OpenMP thread (``OMP_NUM_THREADS``, ``OPENBLAS_NUM_THREADS``, ``MKL_NUM_THREADS``).
  trackctl's matrices are at most a few dozen entries (a 7-joint arm's), far below where BLAS
  splits work, and a sweep runs one worker process per core already. A BLAS thread pool only costs:
  NumPy's OpenBLAS starts its threads at import and they spin for a while (~0.3 s), during which a
  small ``ndarray.dot`` takes twice as long on a 2-vCPU machine (0.85 µs against 0.42 µs measured),
  and again whenever a call wakes them.
* No MuJoCo OpenGL context (``MUJOCO_GL=disable``): trackctl never renders with MuJoCo (the viewers
  are rerun's), and importing mujoco then skips GLFW (~50 ms). A plug-in controller that renders
  offscreen needs ``MUJOCO_GL=egl`` (or ``glfw``) set by the user.

The ``trackctl`` command applies them before anything imports NumPy or MuJoCo
(:func:`trackctl.cli.main.main`); a sweep's pool workers are started with them
(:mod:`trackctl.sweep.backends`). A Python caller's own process is left as it is.
"""

from __future__ import annotations

import os

__all__ = ["PROCESS_ENV", "THREAD_VARS", "apply_defaults", "missing_defaults"]

#: Each variable's value, where the user has not set it (module docstring).
PROCESS_ENV = {
    "OMP_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "MUJOCO_GL": "disable",
}
#: The thread counts, one setting: a user who sets any of them (OpenBLAS reads OPENBLAS_NUM_THREADS
#: first, then GOTO_NUM_THREADS, then OMP_NUM_THREADS) gets none of the defaults.
THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "GOTO_NUM_THREADS")


def missing_defaults() -> dict[str, str]:
    """The variables of :data:`PROCESS_ENV` to set in this environment: the thread counts unless the
    user set one of :data:`THREAD_VARS`, ``MUJOCO_GL`` unless set."""
    threads_set = any(var in os.environ for var in THREAD_VARS)
    return {
        var: value
        for var, value in PROCESS_ENV.items()
        if var not in os.environ and not (threads_set and var in THREAD_VARS)
    }


def apply_defaults() -> list[str]:
    """Set :func:`missing_defaults` in the environment; return the names set."""
    added = missing_defaults()
    os.environ.update(added)
    return list(added)
