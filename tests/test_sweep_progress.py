"""``fgs run -m hydra/launcher=submitit_local``: jobs done / total on a terminal while the jobs
run (``fgs_core.app.sweep_progress``), nothing more when stderr is not a terminal."""

from __future__ import annotations

import os
import pty
import select
import subprocess
import sys
import time
from pathlib import Path

import pytest
from omegaconf import OmegaConf

ROOT = Path(__file__).resolve().parents[1]
FAST = ["save_images=false", "save_scene=false", "num_candidates=32", "representation=pointcloud"]


def test_the_sweep_size_and_the_job_files(tmp_path):
    from fgs_core.app.sweep_progress import count_jobs, submitit_root, sweep_size

    cfg = OmegaConf.create({"hydra": {"sweeper": {"_target_": "hydra._internal.core_plugins.basic_sweeper.BasicSweeper"},
                                      "overrides": {"task": ["seed=0,1,2", "task=a,b", "trials=3"]},
                                      "launcher": {"_target_": "hydra_plugins.hydra_submitit_launcher.submitit_launcher.LocalLauncher",
                                                   "submitit_folder": str(tmp_path / ".submitit" / "%j")}}})
    assert sweep_size(cfg) == 6
    assert submitit_root(cfg) == str(tmp_path / ".submitit")
    cfg.hydra.launcher._target_ = "hydra._internal.core_plugins.basic_launcher.BasicLauncher"
    assert submitit_root(cfg) is None  # joblib, the basic launcher, Ray: their jobs print themselves
    for j in ("11", "12", "13"):
        (tmp_path / ".submitit" / j).mkdir(parents=True)
        (tmp_path / ".submitit" / j / f"{j}_submitted.pkl").write_bytes(b"")
    (tmp_path / ".submitit" / "11" / "11_0_result.pkl").write_bytes(b"")
    assert count_jobs(str(tmp_path / ".submitit"), time.time() - 60) == (3, 1)
    assert count_jobs(str(tmp_path / ".submitit"), time.time() + 60) == (0, 0)  # a resumed sweep's old files


def _sweep(sweep_dir: Path, tty: bool) -> str:
    cmd = [sys.executable, "-m", "fgs_core.app.cli", "run", "-m", "hydra/launcher=submitit_local", "hydra.launcher.timeout_min=20",
           f"hydra.sweep.dir={sweep_dir}", "seed=0,1", *FAST]
    env = {**os.environ, "COLUMNS": "100"}
    env.pop("FGS_PROGRESS", None)
    if not tty:
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=900, cwd=ROOT, env=env)
        assert out.returncode == 0, out.stderr[-3000:]
        return out.stdout + out.stderr
    master, slave = pty.openpty()
    proc = subprocess.Popen(cmd, stdin=slave, stdout=slave, stderr=slave, cwd=ROOT, env=env, close_fds=True)
    os.close(slave)
    chunks = []
    deadline = time.monotonic() + 900
    try:
        while time.monotonic() < deadline:
            r, _, _ = select.select([master], [], [], 1.0)
            if r:
                try:
                    data = os.read(master, 4096)
                except OSError:
                    break
                if not data:
                    break
                chunks.append(data.decode(errors="replace"))
            elif proc.poll() is not None:
                break
        proc.wait(60)
    finally:
        os.close(master)
    assert proc.returncode == 0, "".join(chunks)[-3000:]
    return "".join(chunks)


@pytest.mark.sim
@pytest.mark.slow
def test_a_submitit_sweep_shows_its_jobs_on_a_terminal_and_nothing_in_a_pipe(tmp_path):
    pytest.importorskip("hydra_plugins.hydra_submitit_launcher")
    text = _sweep(tmp_path / "tty", tty=True)
    assert "[fgs] sweep jobs done" in text and "2/2" in text, text[-2000:]
    assert "0/2" in text  # drawn while the jobs ran, before the first ended
    piped = _sweep(tmp_path / "pipe", tty=False)
    assert "sweep jobs done" not in piped


def test_the_callback_goes_into_a_submitit_job_pickled_even_while_it_watches(tmp_path, monkeypatch):
    """submitit pickles the launcher with Hydra's context, callbacks included, into each job."""
    import pickle

    from fgs_core.app import progress
    from fgs_core.app.sweep_progress import SweepProgress

    monkeypatch.setattr(progress, "enabled", lambda: True)
    cfg = OmegaConf.create({"hydra": {"sweeper": {"_target_": "BasicSweeper"}, "overrides": {"task": ["seed=0,1"]},
                                      "launcher": {"_target_": "submitit_launcher.LocalLauncher",
                                                   "submitit_folder": str(tmp_path / ".submitit" / "%j")}}})
    cb = SweepProgress(interval_s=0.05)
    cb.on_multirun_start(cfg)
    try:
        assert cb._thread is not None and cb._thread.is_alive()
        copy = pickle.loads(pickle.dumps(cb))
        assert copy.interval_s == 0.05 and copy._thread is None
    finally:
        cb.on_multirun_end(cfg)
    assert cb._thread is None
