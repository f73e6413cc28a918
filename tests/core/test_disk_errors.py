"""A full disk or a folder that cannot be written ends in one line and leaves no half-written
file: no truncated scene.ply, no empty episode.json.tmp."""

import errno
import os
import subprocess
import sys

import pytest

from fgs_core.errors import FgsError
from fgs_core.types import EpisodeResult


def _disk_full(*args, **kwargs):
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


def test_a_full_disk_while_writing_the_record_is_one_error_and_leaves_no_tmp(tmp_path, monkeypatch):
    from fgs_core.app import pipeline

    monkeypatch.setattr(pipeline.os, "fsync", _disk_full)
    with pytest.raises(FgsError, match="cannot write .*episode.json: No space left on device; free space"):
        pipeline.write_episode(EpisodeResult(task="t", seed=0, instruction="x"), str(tmp_path))
    assert sorted(os.listdir(tmp_path)) == []


def test_a_full_disk_while_writing_the_scene_leaves_no_truncated_scene_ply(tmp_path):
    from fgs_core.app import recorder

    class HalfWritten:
        def export(self, path):
            with open(path, "w") as f:
                f.write("ply\nformat binary_little_endian 1.0\n")  # then the disk is full
            _disk_full()

    context = {"run_dir": str(tmp_path), "files": {}, "config": {"save_scene": True}}
    with pytest.raises(FgsError, match="cannot write .*scene.ply: No space left on device.*save_scene=false"):
        recorder.fgs_after_stage(stage="representation", result=HalfWritten(), context=context, elapsed_s=0.0)
    assert os.listdir(tmp_path) == [] and context["files"] == {}


@pytest.mark.parametrize("sub", ["", "inner"])
def test_a_run_directory_that_is_a_file_is_one_line(tmp_path, sub):
    target = tmp_path / "a_file"
    target.write_text("x")
    run_dir = target / sub if sub else target
    out = subprocess.run([sys.executable, "-m", "fgs_core.app.cli", "run", f"hydra.run.dir={run_dir}"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert out.stderr.strip().splitlines()[-1] == f"fgs: error: hydra.run.dir={run_dir}: {target} is a file, not a folder; choose another folder"
