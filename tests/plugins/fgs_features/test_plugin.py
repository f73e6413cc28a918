"""The plugin registers its components and they instantiate from their configs."""

from __future__ import annotations

import dataclasses

import pytest

from fgs_core.registry import build_plugin_system


def test_registered_and_instantiable():
    hydra_utils = pytest.importorskip("hydra.utils")
    from omegaconf import OmegaConf

    system = build_plugin_system(extra_modules=["fgs_features.plugin"], autoload=False)
    names = system.registry.names("features")
    assert "sim_detector" in names
    info = system.registry.get("features", "sim_detector")
    cfg = OmegaConf.structured(info.config_class(text_encoder="hash"))
    comp = hydra_utils.instantiate(cfg, _convert_="all")
    assert type(comp).__name__ == "SimDetectorFeatures" and comp.text_encoder == "hash"
    for f in dataclasses.fields(info.config_class):
        assert f.name != "_target_" or isinstance(f.default, str)
