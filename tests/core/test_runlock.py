"""Run and bench directories are locked: a second writer is refused, a dead writer's lock is
taken over; a torn last line of results.jsonl is cut off; a shared file's duplicate seeds
count once."""

import json
import os
import socket
import subprocess
import sys

import pytest
from omegaconf import OmegaConf

from fgs_core.app.bench import RESULTS, config_digest, read_results, repair_results, run_bench
from fgs_core.app.runlock import LOCK_NAME, RunDirLocked, locked


def test_a_second_writer_is_refused_naming_the_first(tmp_path):
    with locked(str(tmp_path)):
        with pytest.raises(RunDirLocked, match=rf"is being written by pid {os.getpid()} on {socket.gethostname()}"):
            with locked(str(tmp_path)):
                pass
    assert not (tmp_path / LOCK_NAME).exists()  # released
    with locked(str(tmp_path)) as lock:  # and free again
        assert lock.note is None


def test_the_lock_of_a_process_that_is_gone_is_taken_over_with_a_note(tmp_path):
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True).stdout.strip()
    (tmp_path / LOCK_NAME).write_text(json.dumps({"pid": int(dead), "host": socket.gethostname(), "started": "earlier"}))
    with locked(str(tmp_path)) as lock:
        assert f"from pid {dead}" in lock.note and "which is gone" in lock.note
        assert json.loads((tmp_path / LOCK_NAME).read_text())["pid"] == os.getpid()


def test_a_lock_from_another_host_is_never_taken_over(tmp_path):
    (tmp_path / LOCK_NAME).write_text(json.dumps({"pid": 1, "host": "elsewhere.example", "started": "t", "command": "fgs bench"}))
    with pytest.raises(RunDirLocked, match=f"pid 1 on elsewhere.example.*remove {LOCK_NAME}|remove .*{LOCK_NAME}"):
        with locked(str(tmp_path)):
            pass


def _cfg(trials):
    return OmegaConf.create({"task": {"name": "t"}, "variant": "v", "trials": trials, "first_seed": 0})


def _record(seed, digest, success=True):
    return {"task": "t", "seed": seed, "variant": "v", "success": success, "config_digest": digest, "timings_s": {"total": 1.0}}


def test_a_bench_directory_being_written_is_refused(tmp_path):
    with locked(str(tmp_path), "bench directory"):
        with pytest.raises(RunDirLocked, match="bench directory"):
            run_bench(_cfg(1), str(tmp_path), None, [], progress=False)


def test_a_torn_last_line_is_cut_off_so_every_line_is_a_record(tmp_path):
    path = tmp_path / RESULTS
    good = [json.dumps({"seed": 0}), json.dumps({"seed": 1})]
    path.write_text("\n".join(good) + "\n" + '{"seed": 2, "succ')
    assert repair_results(str(path)) == len('{"seed": 2, "succ')
    assert path.read_text() == "\n".join(good) + "\n"
    path.write_text("\n".join(good) + "\n" + '{"seed": 2, "su\n')  # torn exactly after a newline byte of the record
    repair_results(str(path))
    assert [json.loads(line) for line in path.read_text().splitlines()] == [{"seed": 0}, {"seed": 1}]
    assert repair_results(str(path)) == 0


def test_a_resume_counts_each_seed_once_and_leaves_only_valid_lines(tmp_path):
    cfg = _cfg(2)
    digest = config_digest(OmegaConf.to_container(cfg, resolve=True))
    lines = [_record(0, digest), _record(0, digest, False), _record(1, digest), _record(1, digest)]
    (tmp_path / RESULTS).write_text("\n".join(json.dumps(r) for r in lines) + "\n" + '{"seed": 2, "tor')
    summary = run_bench(cfg, str(tmp_path), None, [], progress=False)  # every seed done: nothing runs
    assert summary["trials"] == 2 and summary["seeds"] == [0, 1] and summary["successes"] == 2
    for line in (tmp_path / RESULTS).read_text().splitlines():
        json.loads(line)
    assert len(read_results(str(tmp_path / RESULTS))) == 4


def test_a_negative_first_seed_is_refused(tmp_path):
    from fgs_core.errors import ConfigError

    cfg = OmegaConf.create({"task": {"name": "t"}, "variant": "v", "trials": 2, "first_seed": -2})
    with pytest.raises(ConfigError, match="first_seed=-2"):
        run_bench(cfg, str(tmp_path), None, [], progress=False)


def test_a_second_fgs_run_into_a_directory_being_written_is_one_line_and_touches_nothing(tmp_path):
    with locked(str(tmp_path)):
        out = subprocess.run([sys.executable, "-m", "fgs_core.app.cli", "run", f"hydra.run.dir={tmp_path}"],
                             capture_output=True, text=True, timeout=300)
    assert out.returncode == 2
    assert f"run directory {tmp_path} is being written by pid {os.getpid()}" in out.stderr
    assert not (tmp_path / "episode.json").exists()
