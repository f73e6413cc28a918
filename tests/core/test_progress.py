"""What `fgs run` shows while it works: stage lines on a terminal, nothing in a pipe or log."""

import io
import os
import subprocess
import sys
import threading

import pytest

from fgs_core.app import progress


def test_progress_is_off_when_stderr_is_not_a_terminal(monkeypatch):
    monkeypatch.setattr(sys, "stderr", io.StringIO())
    assert not progress.enabled()
    items = [1, 2, 3]
    assert progress.bar(items, "x") is items


def test_fgs_progress_0_turns_it_off_on_a_terminal(monkeypatch):
    class Tty(io.StringIO):
        def isatty(self):
            return True

    monkeypatch.setattr(sys, "stderr", Tty())
    assert progress.enabled()
    assert list(progress.bar(range(3), "fit")) == [0, 1, 2]
    assert "fit:" in sys.stderr.getvalue()  # the bar was drawn
    monkeypatch.setenv("FGS_PROGRESS", "0")
    assert not progress.enabled()


def _run_on_a_terminal(args, timeout=600):
    """``fgs ARGS`` with stderr on a pseudo-terminal: (return code, stdout, what the terminal got)."""
    import fcntl
    import struct
    import termios

    master, slave = os.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))  # a terminal's size: bars need a width
    proc = subprocess.Popen([sys.executable, "-m", "fgs_core.app.cli", *args], stdout=subprocess.PIPE, stderr=slave, text=True)
    os.close(slave)
    chunks: list[bytes] = []

    def drain():
        while True:
            try:
                data = os.read(master, 4096)
            except OSError:
                return
            if not data:
                return
            chunks.append(data)

    reader = threading.Thread(target=drain, daemon=True)
    reader.start()
    out, _ = proc.communicate(timeout=timeout)
    reader.join(5)
    os.close(master)
    return proc.returncode, out, b"".join(chunks).decode(errors="replace")


@pytest.mark.sim
@pytest.mark.slow
def test_fgs_run_on_a_terminal_shows_each_stage_and_no_start_up_noise(tmp_path):
    code, out, tty = _run_on_a_terminal(["run", "representation=pointcloud", "save_scene=false", "save_images=false", f"hydra.run.dir={tmp_path}"])
    assert code == 0, tty[-3000:]
    for stage in ("observe", "representation", "grounding", "scoring", "planning", "execution"):
        assert f"[fgs] {stage} ..." in tty, stage
    assert "[fgs] representation " in tty.replace("[fgs] representation ...", "")  # its time, when it ended
    for noise in ("pybullet build time", "Loading weights", "Loading SentenceTransformer"):
        assert noise not in tty and noise not in out, noise
