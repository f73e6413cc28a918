"""A shipped preset as its component sees it, for plugin authors' tests.

A preset may extend a schema (``conf/robot/ur5e.yaml`` lists ``defaults: [schema, _self_]``
and sets only what differs from ``fgs_core.config.RobotConfig``), so its YAML read as it is
is not the config: ``preset("robot", "ur5e")`` composes the root config with that choice, as
``fgs run robot=ur5e`` does, and returns the group's node as plain Python.
"""

from __future__ import annotations

from typing import Any

__all__ = ["preset"]


def preset(group: str, name: str, overrides: list[str] | None = None) -> dict[str, Any]:
    """The composed ``group`` node of the root config with ``group=name`` (and ``overrides``),
    resolved, as a dict: what a component of that group is built from in ``fgs run``. Needs
    Hydra (installed with the project)."""
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra
    from omegaconf import OmegaConf

    from fgs_core.registry import get_plugin_system, register_configs

    register_configs(get_plugin_system())
    was = GlobalHydra.instance().is_initialized()
    if was:  # a test inside an initialized Hydra: compose there
        cfg = compose("config", overrides=[f"{group}={name}", *(overrides or [])])
    else:
        with initialize_config_module(config_module="fgs_conf", version_base="1.3"):
            cfg = compose("config", overrides=[f"{group}={name}", *(overrides or [])])
    node = OmegaConf.select(cfg, group)
    return OmegaConf.to_container(node, resolve=True)
