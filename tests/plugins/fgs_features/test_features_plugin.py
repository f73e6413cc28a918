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
    assert type(comp).__name__ == "SimDetectorFeatures" and comp.options.text_encoder == "hash"
    for f in dataclasses.fields(info.config_class):
        assert f.name != "_target_" or isinstance(f.default, str)


def test_the_constructors_take_their_options_from_the_config_only():
    import importlib
    import inspect

    import pytest

    from fgs_core.errors import ConfigError
    from fgs_features import config

    for cls in (config.SimDetectorConfig, config.ClipConfig, config.Dinov2Config):
        mod, name = cls._target_.rsplit(".", 1)
        ctor = getattr(importlib.import_module(mod), name)
        kinds = {p.kind for p in inspect.signature(ctor).parameters.values()}
        assert kinds == {inspect.Parameter.VAR_KEYWORD}, cls.__name__  # declared once: in the dataclass
        with pytest.raises(ConfigError, match="unknown option"):
            ctor(not_an_option=1)
