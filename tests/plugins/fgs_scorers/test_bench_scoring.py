"""The scoring benchmark runs and prints its figures (a small instance)."""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]


@pytest.mark.slow
@pytest.mark.sim
def test_bench_scoring_prints_time_and_ratio():
    r = subprocess.run(
        [sys.executable, str(ROOT / "bench" / "bench_scoring.py"), "--n", "60", "--repeats", "1", "--points", "800", "--pybullet", "5"],
        capture_output=True, text=True, timeout=300,
    )
    assert r.returncode == 0, r.stderr
    assert "batched:" in r.stdout and "ratio naive / batched:" in r.stdout and "pybullet scorer:" in r.stdout
