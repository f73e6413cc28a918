"""Shared test configuration: headless, offline, deterministic."""

import importlib.util
import os

import pytest

os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("TRANSFORMERS_OFFLINE", "1")
os.environ.setdefault("MPLBACKEND", "Agg")


@pytest.fixture
def bench_script():
    """Load a script of ``bench/`` by name as a module: ``bench_script("calibration_error")``."""

    def load(name: str):
        path = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "bench", f"{name}.py")
        spec = importlib.util.spec_from_file_location(name, path)
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        return mod

    return load


@pytest.fixture(scope="session")
def composed_episode():
    """Run one episode of the root config composed with overrides, as ``fgs run`` takes them:
    ``composed_episode(run_dir, ["representation=pointcloud"], system=None, seed=0)`` returns
    its ``EpisodeResult``; ``system`` is a plugin system (default: the installed plugins)."""

    def run(run_dir, overrides=(), system=None, seed: int = 0):
        from hydra import compose, initialize_config_module
        from hydra.core.global_hydra import GlobalHydra

        from fgs_core.app.pipeline import build_components, run_episode
        from fgs_core.registry import build_plugin_system, register_configs

        system = build_plugin_system() if system is None else system
        register_configs(system)
        GlobalHydra.instance().clear()
        with initialize_config_module(config_module="fgs_conf", version_base="1.3"):
            cfg = compose("config", overrides=list(overrides))
        GlobalHydra.instance().clear()
        comps = build_components(cfg)
        try:
            return run_episode(cfg, comps, seed, str(run_dir), system=system)
        finally:
            comps.close()

    return run
