"""The plugin registers representation=pointcloud, and its config instantiates the builder."""

from __future__ import annotations

import dataclasses
import inspect
import sys

import pytest

from fgs_core.registry import build_plugin_system


def test_registered_and_instantiable():
    from hydra.utils import instantiate
    from omegaconf import OmegaConf

    system = build_plugin_system(extra_modules=["fgs_pointcloud.plugin"], autoload=False)
    info = system.registry.get("representation", "pointcloud")
    rep = instantiate(OmegaConf.structured(info.config_class(voxel_size=0.005, text_encoder="hash")), _convert_="all")
    assert type(rep).__name__ == "PointCloudRepresentation" and rep.options.voxel_size == 0.005


def test_the_constructor_takes_its_options_from_the_config_only():
    from fgs_core.errors import ConfigError
    from fgs_pointcloud.builder import PointCloudRepresentation
    from fgs_pointcloud.config import PointCloudConfig

    kinds = {p.kind for p in inspect.signature(PointCloudRepresentation).parameters.values()}
    assert kinds == {inspect.Parameter.VAR_KEYWORD}  # declared once: in PointCloudConfig
    assert PointCloudRepresentation(voxel_size="0.01").options.voxel_size == 0.01  # typed by the dataclass
    with pytest.raises(ConfigError, match="valid options: " + ", ".join(f.name for f in dataclasses.fields(PointCloudConfig) if f.name != "_target_")):
        PointCloudRepresentation(voxel_sise=0.01)


def test_config_module_is_light():
    import subprocess

    code = "import sys, fgs_pointcloud.plugin, fgs_features.plugin; print(sorted(m for m in ('torch','scipy','open3d','transformers') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "[]"
