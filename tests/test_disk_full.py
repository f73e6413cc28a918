"""bench/disk_full.py: its checks find torn files, and a small run of it (two fill points of
`fgs run` on a tmpfs in a user namespace, or under a file-size limit where none can be made)
finds every file left whole and each run ending in one line."""

import json
import os
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "bench"))

import disk_full  # noqa: E402


def test_the_checks_find_what_a_full_disk_could_leave(tmp_path):
    (tmp_path / "episode.json").write_text('{"task": "t", "seed": 0, "succ')
    (tmp_path / "trajectory.csv").write_text("time,segment\n0.0,a\n0.1")
    (tmp_path / "results.jsonl").write_text(json.dumps({"seed": 0}) + "\n" + '{"seed": 1')
    (tmp_path / "before.png").write_bytes(b"\x89PNG\r\n\x1a\n" + b"\0" * 20)
    (tmp_path / ".summary.json.abcd1234.tmp").write_text("{}")
    (tmp_path / ".fgs.lock").write_text("{}")
    (tmp_path / "table.md").write_text("| a |")
    found = {p.split(":")[0] for p in disk_full.check_tree(str(tmp_path))}
    assert found == {"episode.json", "trajectory.csv", "results.jsonl", "before.png", ".summary.json.abcd1234.tmp", ".fgs.lock", "table.md"}
    for p in list(tmp_path.iterdir()):
        p.unlink()
    (tmp_path / "episode.json").write_text(json.dumps({"task": "t", "seed": 0, "success": False}))
    (tmp_path / "trajectory.csv").write_text("time,segment\n0.0,a\n")
    assert disk_full.check_tree(str(tmp_path)) == []


def test_the_checks_of_how_a_command_ends():
    assert disk_full.check_output(2, "", "fgs: error: cannot write X: No space left on device\n") == []
    assert disk_full.check_output(0, "t seed 0: success; wrote X/episode.json\n", "") == []
    assert disk_full.check_output(1, "", "Traceback (most recent call last):\nOSError: [Errno 28]\n")
    assert disk_full.check_output(2, "", "fgs: error: a\nfgs: error: b\n")


@pytest.mark.slow
@pytest.mark.sim
def test_a_small_disk_full_run_leaves_whole_files_and_one_line(tmp_path):
    out = subprocess.run([sys.executable, os.path.join(ROOT, "bench", "disk_full.py"), "--points", "2", "--commands", "run",
                          "--keep", str(tmp_path), "representation=pointcloud", "num_candidates=16"],
                         capture_output=True, text=True, timeout=1800, env={**os.environ, "OMP_NUM_THREADS": "1"})
    assert out.returncode == 0, out.stdout + out.stderr
    assert "0 point(s) with problems" in out.stdout
