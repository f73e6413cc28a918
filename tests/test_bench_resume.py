"""fgs bench: interrupted and rerun in the same directory, no trial is repeated or lost."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest

pytestmark = [pytest.mark.sim, pytest.mark.slow]


def _bench_cmd(out_dir, trials, first_seed=0):
    return [sys.executable, "-m", "fgs_core.app.cli", "bench", f"trials={trials}", f"first_seed={first_seed}", f"hydra.run.dir={out_dir}",
            "save_images=false", "save_scene=false", "num_candidates=32", "representation=pointcloud"]


def test_interrupted_bench_resumes_without_repeating_or_losing_trials_and_pools_with_more(tmp_path):
    results = tmp_path / "results.jsonl"
    proc = subprocess.Popen(_bench_cmd(tmp_path, 3), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.time() + 600
    while time.time() < deadline and not (results.exists() and results.read_text().count("\n") >= 1):
        time.sleep(0.5)
    os.killpg(proc.pid, signal.SIGKILL)  # no chance to clean up, as with a crash or a lost node
    proc.wait()
    first = [json.loads(l)["seed"] for l in results.read_text().splitlines() if l.strip()]
    assert 1 <= len(first) < 3
    out = subprocess.run(_bench_cmd(tmp_path, 3), capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr[-3000:]
    seeds = [json.loads(l)["seed"] for l in results.read_text().splitlines() if l.strip()]
    assert sorted(seeds) == [0, 1, 2] and seeds[: len(first)] == first
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["trials"] == 3 and summary["seeds"] == [0, 1, 2]
    assert (tmp_path / "table.md").exists()

    # a later run of more seeds in its own directory pools with this one (fgs merge)
    out = subprocess.run(_bench_cmd(tmp_path / "more", 1, first_seed=3), capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr[-3000:]
    out = subprocess.run([sys.executable, "-m", "fgs_core.app.cli", "merge", str(tmp_path), "--out", str(tmp_path / "pooled")],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    (pooled,) = [p for p in (tmp_path / "pooled").iterdir() if p.is_dir()]
    merged = json.loads((pooled / "summary.json").read_text())
    assert merged["seeds"] == [0, 1, 2, 3] and merged["config_digest"] == summary["config_digest"]
    assert merged["successes"] == summary["successes"] + json.loads((tmp_path / "more" / "summary.json").read_text())["successes"]


def test_a_bench_directory_refuses_a_different_configuration(tmp_path):
    (tmp_path / "results.jsonl").write_text(json.dumps({"seed": 0, "success": True, "config_digest": "0000"}) + "\n")
    out = subprocess.run(_bench_cmd(tmp_path, 1), capture_output=True, text=True, timeout=600)
    assert out.returncode != 0 and "different configuration" in out.stderr


def test_the_kill_and_resume_script_finds_nothing_lost_or_doubled(tmp_path):
    """bench/kill_resume.py, small: three SIGKILLs at random moments, then the resume."""
    from pathlib import Path

    script = Path(__file__).resolve().parents[1] / "bench" / "kill_resume.py"
    out = subprocess.run([sys.executable, str(script), "--kills", "3", "--trials", "2", "--max-wait", "8", "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    assert "OK: 3 kills, 2 records, summary equal to the clean run's" in out.stdout
