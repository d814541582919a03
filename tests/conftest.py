"""Shared test helpers."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: The sweeps' tests' base scenario: single_joint_step with explicit gains, short (a case runs in ~20 ms).
SWEEP_BASE = {
    "name": "sj",
    "robot": {"model": "single_joint"},
    "sim": {"duration": 0.2},
    "trajectory": {"type": "step", "from": [0.0], "to": [1.0], "at": 0.02},
    "controller": {"type": "pd", "kp": 10.0, "kv": 0.5},
    "output": {"rerun": False},
}


#: A run that diverges within its first second: a single joint under P control with k_p = 10⁶ and the
#: explicit Euler integrator (the loop's divergence check, exit code 3, partial outputs).
BLOWUP = {
    "name": "blowup",
    "robot": {"model": "single_joint"},
    "sim": {"duration": 2.0, "integrator": "euler", "timestep": 0.001, "control_period": 0.002},
    "trajectory": {"type": "step", "from": 0.0, "to": 1.0},
    "controller": {"type": "pd", "kp": 1.0e6, "kv": 0.0},
}


def run_cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    """Run ``python -m trackctl ARGS`` and capture its output."""
    return subprocess.run(
        [sys.executable, "-m", "trackctl", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=600,
        check=False,
    )


@pytest.fixture
def cli():
    return run_cli
