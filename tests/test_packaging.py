"""A plain (non-editable) install carries the configs and every plugin's entry point."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_a_built_wheel_runs_without_the_source_tree(tmp_path):
    wheel_dir, target = tmp_path / "wheel", tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation", str(ROOT), "-w", str(wheel_dir)], check=True)
    (wheel,) = wheel_dir.glob("forecast_gs-*.whl")
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(target), str(wheel)], check=True)
    env = {**os.environ, "PYTHONPATH": str(target)}
    where = subprocess.run([sys.executable, "-c", "import fgs_conf, fgs_sim, fgs_core; print(fgs_conf.__file__, fgs_sim.__file__)"],
                           capture_output=True, text=True, env=env, cwd=tmp_path, check=True).stdout
    assert str(target) in where and str(ROOT) not in where
    out = subprocess.run([sys.executable, "-m", "fgs_core.app.cli", "run", "--cfg", "job"], capture_output=True, text=True, env=env, cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "apple_to_bowl" in out.stdout and "fgs_sim.env.SimEnv" in out.stdout
    assert (target / "fgs_gaussian" / "rasterize.cpp").exists()
    # the Ray launcher, in Hydra's plugin namespace that the other launchers share (no __init__.py there)
    assert (target / "hydra_plugins" / "fgs_ray_launcher" / "ray_launcher.py").exists()
    assert not (target / "hydra_plugins" / "__init__.py").exists()
    out = subprocess.run([sys.executable, "-m", "fgs_core.app.cli", "bench", "hydra/launcher=fgs_ray", "--cfg", "hydra", "-p", "hydra.launcher"],
                         capture_output=True, text=True, env=env, cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "_target_: hydra_plugins.fgs_ray_launcher.ray_launcher.RayLauncher" in out.stdout
