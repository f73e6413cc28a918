import json
import subprocess
import sys

HEAVY = ["torch", "open3d", "pybullet", "pinocchio", "placo", "ompl", "fcl", "trimesh", "sentence_transformers", "transformers", "viser",
         "rerun", "ray", "submitit"]
# what env=sim imports when it is built: it builds its PyBullet world (meshes with trimesh, which
# brings fcl) for the first stage, observe
SIM_ENV = ["pybullet", "trimesh", "fcl"]


def _imported_after(code: str) -> list[str]:
    out = subprocess.run(
        [sys.executable, "-c", code + f"\nimport sys, json; print(json.dumps([m for m in {HEAVY!r} if m in sys.modules]))"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    return json.loads(out.strip().splitlines()[-1])


def test_import_fgs_core_is_light():
    assert _imported_after("import fgs_core, fgs_core.types, fgs_core.interfaces, fgs_core.app.pipeline, fgs_core.app.cli") == []


def test_discovering_plugins_and_composing_is_light():
    code = (
        "from fgs_core.registry import get_plugin_system, register_configs\n"
        "s = get_plugin_system(); register_configs(s)\n"
        "from hydra import compose, initialize_config_module\n"
        "with initialize_config_module(config_module='fgs_conf', version_base='1.3'):\n"
        "    cfg = compose('config')\n"
    )
    assert _imported_after(code) == []


_COMPOSE_DEFAULT = (
    "from fgs_core.app.commands import plugin_system\n"
    "plugin_system()\n"
    "from hydra import compose, initialize_config_module\n"
    "with initialize_config_module(config_module='fgs_conf', version_base='1.3'):\n"
    "    cfg = compose('config')\n"
)


def test_building_the_default_components_but_the_env_is_light():
    """Every component of `fgs run`'s default config but the env is built before the first
    stage; each imports its heavy modules when its stage runs (the text model, torch, placo,
    ompl, fcl), not when it is built."""
    code = _COMPOSE_DEFAULT + (
        "from omegaconf import OmegaConf\n"
        "from fgs_core.app.pipeline import instantiate_component\n"
        "robot = OmegaConf.to_container(cfg.robot, resolve=True)\n"
        "built = [instantiate_component(cfg, k, **({'robot': robot} if k == 'planner' else {}))\n"
        "         for k in ('labeller', 'detector', 'features', 'representation', 'grounder', 'sampler', 'scorer', 'selector', 'planner')]\n"
        "assert sum(b is not None for b in built) >= 8, built\n"
    )
    assert _imported_after(code) == []


def test_building_the_default_components_imports_only_the_env_s_modules():
    """What `fgs run` has imported when its first stage starts: the simulator's world only."""
    code = _COMPOSE_DEFAULT + (
        "from fgs_core.app.pipeline import build_components\n"
        "components = build_components(cfg)\n"
        "components.close()\n"
    )
    assert set(_imported_after(code)) <= set(SIM_ENV)
