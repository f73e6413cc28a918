"""Scratch folders of the simulated world: a killed process's are removed by the next process
of the host, never those of a live process or another host (fgs_sim.world)."""

from __future__ import annotations

import os
import subprocess
import sys


def test_only_the_folders_of_dead_processes_of_this_host_are_swept(tmp_path):
    from fgs_sim.world import _host_tag, sweep_stale_scratch

    done = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True, check=True)
    dead = int(done.stdout)  # that process has exited
    host = _host_tag()
    names = {
        "dead": f"fgs_sim_{host}_{dead}_abc",
        "me": f"fgs_sim_{host}_{os.getpid()}_abc",
        "parent": f"fgs_sim_{host}_{os.getppid()}_abc",
        "elsewhere": f"fgs_sim_otherhost_{dead}_abc",
        "old_style": "fgs_sim_x1y2z3",
        "unrelated": f"other_{host}_{dead}_abc",
    }
    for n in names.values():
        (tmp_path / n).mkdir()
        (tmp_path / n / "robot_with_suction.urdf").write_text("<robot/>")
    removed = sweep_stale_scratch(str(tmp_path))
    assert removed == [str(tmp_path / names["dead"])]
    assert sorted(os.listdir(tmp_path)) == sorted(v for k, v in names.items() if k != "dead")


def test_a_new_scratch_folder_is_named_by_host_and_process():
    import shutil

    from fgs_sim.world import _SCRATCH, _host_tag, scratch_dir

    d = scratch_dir()
    try:
        m = _SCRATCH.match(os.path.basename(d))
        assert m is not None and m["host"] == _host_tag() and int(m["pid"]) == os.getpid()
    finally:
        shutil.rmtree(d, ignore_errors=True)
