"""`filter` on large pose sets in bounded memory and near-linear time (issue 12), in a limited subprocess.

Every pair of 3,000 poses is 4.5 million motions (MemoryError before); the bounded pair set
(:func:`handeye_cli.core.filter.pairs.motion_pairs`) keeps about 10 per pose.
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
MEMORY_LIMIT_BYTES = 1536 * 1024 * 1024  # RLIMIT_AS: address space, imports included


def _run(n: int, cpu_limit_s: int) -> dict:
    def limits() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT_BYTES, MEMORY_LIMIT_BYTES))
        resource.setrlimit(resource.RLIMIT_CPU, (cpu_limit_s, cpu_limit_s))

    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    proc = subprocess.run(
        [sys.executable, "-m", "tests.core.filter_scale_run", str(n), "15"],
        cwd=ROOT, env=env, preexec_fn=limits, capture_output=True, text=True, timeout=20 * cpu_limit_s,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _check(out: dict, n: int) -> None:
    assert out["outliers"] == out["injected"]  # each injected 3 deg / 8 mm board error found, nothing else
    assert out["kept"] == 15  # --max-poses 15
    assert out["pairs"] <= 10 * n


def test_filter_1000_poses_in_bounded_memory():
    """Measured: 5.5 s of CPU, 102 MB peak, 9,941 pairs (all pairs: 499,500)."""
    _check(_run(1000, cpu_limit_s=60), 1000)


@pytest.mark.slow
def test_filter_3000_poses_in_bounded_memory_and_linear_time():
    """Measured: 15.8 s of CPU (3 x the 1,000-pose run: linear), 222 MB peak, 29,954 pairs."""
    out = _run(3000, cpu_limit_s=120)
    _check(out, 3000)
    assert out["peak_rss_mb"] < 800
