"""bench/bench_startup.py: its probe plugin sees the first stage of a real `fgs run`, and by then
nothing heavy but the simulator's world is imported (the figure itself is not asserted: it
depends on the machine)."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = [pytest.mark.sim, pytest.mark.slow]

ROOT = Path(__file__).resolve().parents[1]


def test_bench_startup_times_fgs_run_to_its_first_stage(tmp_path):
    out = tmp_path / "startup.json"
    r = subprocess.run(
        [sys.executable, str(ROOT / "bench" / "bench_startup.py"), "--runs", "1", "--first-stage-only", "--json", str(out)],
        capture_output=True, text=True, timeout=600,
    )
    assert r.returncode == 0, r.stderr[-2000:]
    (rec,) = json.loads(out.read_text())
    assert 0 < rec["startup_cpu_s"] and 0 < rec["startup_s"] < rec["process_s"] + 1
    assert set(rec["heavy_loaded_before_first_stage"]) <= {"pybullet", "trimesh", "fcl"}, rec
    assert "start-up (process start to the first stage)" in r.stdout
