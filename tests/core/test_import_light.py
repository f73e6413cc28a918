import json
import subprocess
import sys

HEAVY = ["torch", "open3d", "pybullet", "pinocchio", "placo", "ompl", "fcl", "trimesh", "sentence_transformers", "transformers", "rerun", "ray", "submitit"]


def _imported_after(code: str) -> list[str]:
    out = subprocess.run(
        [sys.executable, "-c", code + f"\nimport sys, json; print(json.dumps([m for m in {HEAVY!r} if m in sys.modules]))"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    return json.loads(out.strip().splitlines()[-1])


def test_import_fgs_core_is_light():
    assert _imported_after("import fgs_core, fgs_core.types, fgs_core.interfaces, fgs_core.pipeline, fgs_core.cli") == []


def test_discovering_plugins_and_composing_is_light():
    code = (
        "from fgs_core.registry import get_plugin_system, register_configs\n"
        "s = get_plugin_system(); register_configs(s)\n"
        "from hydra import compose, initialize_config_module\n"
        "with initialize_config_module(config_module='fgs_conf', version_base='1.3'):\n"
        "    cfg = compose('config')\n"
    )
    assert _imported_after(code) == []
