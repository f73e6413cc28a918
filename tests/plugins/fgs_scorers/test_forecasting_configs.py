"""Every sampler, scorer and selector config instantiates through Hydra, and the config
modules import nothing heavy."""

import subprocess
import sys

import pytest
from hydra.utils import instantiate
from omegaconf import OmegaConf

from fgs_core.interfaces import Sampler, Scorer, Selector
from fgs_core.registry import ComponentRegistry
from fgs_samplers import plugin as sampler_plugin
from fgs_scorers import plugin as scorer_plugin
from fgs_selectors import plugin as selector_plugin


def _registered():
    reg = ComponentRegistry()
    for mod in (sampler_plugin, scorer_plugin, selector_plugin):
        mod.fgs_register_components(registry=reg)
    return reg


def test_all_kinds_are_registered():
    reg = _registered()
    assert reg.names("sampler") == ["cem", "free_space", "grid", "sobol", "uniform"]
    assert reg.names("scorer") == ["composite", "constraints", "fcl", "pybullet", "support", "workspace"]
    assert reg.names("selector") == ["auto", "human", "oracle"]


@pytest.mark.parametrize("info", _registered().all(), ids=lambda i: f"{i.kind}/{i.name}")
def test_instantiates_from_its_structured_config(info):
    obj = instantiate(OmegaConf.structured(info.config_class), _convert_="all")
    proto = {"sampler": Sampler, "scorer": Scorer, "selector": Selector}[info.kind]
    assert isinstance(obj, proto)
    if hasattr(obj, "close"):
        obj.close()


def test_cem_scorer_config_is_instantiated_recursively():
    from fgs_samplers.config import CemSamplerConfig

    cfg = OmegaConf.merge(OmegaConf.structured(CemSamplerConfig), {"scorer": {"_target_": "fgs_scorers.workspace.WorkspaceScorer", "max_reach": 0.7}})
    cem = instantiate(cfg, _convert_="all")
    assert cem.scorer.options.max_reach == 0.7


def test_composite_overrides_by_config():
    from fgs_scorers.config import CompositeScorerConfig

    cfg = OmegaConf.merge(
        OmegaConf.structured(CompositeScorerConfig),
        {"scorers": ["constraints", "fcl"], "weights": {"constraints": 1.0, "fcl": 3.0}, "options": {"fcl": {"clearance": 0.02}}},
    )
    comp = instantiate(cfg, _convert_="all")
    assert [n for n, _ in comp.parts] == ["constraints", "fcl"] and comp.parts[1][1].options.clearance == 0.02


def test_config_modules_import_nothing_heavy():
    code = (
        "import sys, fgs_samplers.config, fgs_samplers.plugin, fgs_scorers.config, fgs_scorers.plugin, "
        "fgs_selectors.config, fgs_selectors.plugin\n"
        "heavy = [m for m in ('fcl', 'pybullet', 'torch', 'open3d', 'trimesh', 'scipy.spatial') if m in sys.modules]\n"
        "print(heavy); sys.exit(1 if heavy else 0)"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
