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
    assert {"sim_detector", "clip", "dinov2"} <= set(names)
    info = system.registry.get("features", "sim_detector")
    cfg = OmegaConf.structured(info.config_class(text_encoder="hash"))
    comp = hydra_utils.instantiate(cfg, _convert_="all")
    assert type(comp).__name__ == "SimDetectorFeatures" and comp.text_encoder == "hash"
    for f in dataclasses.fields(info.config_class):
        assert f.name != "_target_" or isinstance(f.default, str)


def test_config_fields_match_the_constructors():
    import importlib
    import inspect

    from fgs_features import config

    for cls in (config.SimDetectorConfig, config.ClipConfig, config.Dinov2Config):
        target = cls._target_
        mod, name = target.rsplit(".", 1)
        ctor = getattr(importlib.import_module(mod), name)
        params = {p for p in inspect.signature(ctor).parameters if p != "_"}
        fields = {f.name for f in dataclasses.fields(cls)} - {"_target_"}
        assert fields == params, cls.__name__
