"""Fixtures of the viewer's tests: a real headless Chromium (Debian's ``chromium``, driven by
Playwright; Playwright's own browser downloads are never used)."""

from __future__ import annotations

import os
import shutil

import pytest

CHROMIUM = os.environ.get("FGS_CHROMIUM") or shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.fixture(scope="module")
def browser():
    """A launched headless Chromium; skips the test without the binary or Playwright."""
    if not CHROMIUM:
        pytest.skip("no chromium binary (apt-get install chromium)")
    sync_api = pytest.importorskip("playwright.sync_api")
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(
            executable_path=CHROMIUM,
            args=["--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--use-gl=swiftshader"],
        )
        yield b
        b.close()


@pytest.fixture
def free_port():
    """A function giving a TCP port of 127.0.0.1 that is free now."""

    def pick() -> int:
        import socket

        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            return s.getsockname()[1]

    return pick


@pytest.fixture(scope="session")
def real_run(tmp_path_factory):
    """A real cheap episode of ``fgs run log=rerun`` (env=sim, the point cloud, 12 candidates)
    in one run directory, and the same observation written by the project's own writers as a
    capture folder (``fgs_recorded.capture.write_capture``, what ``fgs capture`` calls) and as a
    nerfstudio dataset (``write_nerfstudio``: images/, depth/, transforms.json). Returns a dict
    with ``run_dir``, ``capture``, ``nerfstudio`` and the ``observation``."""
    for module in ("pybullet", "open3d", "placo", "rerun"):
        pytest.importorskip(module)
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra

    from fgs_core.app.pipeline import build_components, run_episode
    from fgs_core.registry import get_plugin_system, register_configs
    from fgs_recorded.capture import write_capture
    from fgs_recorded.nerfstudio import write_nerfstudio

    system = get_plugin_system()
    register_configs(system)
    root = tmp_path_factory.mktemp("real_run")
    GlobalHydra.instance().clear()
    with initialize_config_module(config_module="fgs_conf", version_base="1.3"):
        cfg = compose("config", overrides=["log=rerun", "representation=pointcloud", "num_candidates=12", "seed=0"])
    GlobalHydra.instance().clear()
    comps = build_components(cfg)
    try:
        result = run_episode(cfg, comps, 0, str(root / "run"), system=system)
        obs = comps.env.reset(0)
    finally:
        comps.close()
    write_capture(obs, str(root / "capture"), instruction=result.instruction, task="apple_to_bowl", seed=0, depth_format="npy")
    write_nerfstudio(obs, str(root / "nerfstudio"), instruction=result.instruction)
    return {"run_dir": str(root / "run"), "capture": str(root / "capture"), "nerfstudio": str(root / "nerfstudio"),
            "observation": obs, "result": result}
