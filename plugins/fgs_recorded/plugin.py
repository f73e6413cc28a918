"""Registers ``env=recorded``, the observation loaders of fgs_recorded and the ``fgs capture`` command."""

from __future__ import annotations

from typing import Any

from fgs_core.hookspecs import hookimpl
from fgs_recorded.config import RecordedEnvConfig


@hookimpl
def fgs_register_components(registry):
    registry.add("env", "recorded", RecordedEnvConfig)


@hookimpl
def fgs_load_observation(path: str, config: Any):
    """A capture folder (``capture.json``) or a nerfstudio ``transforms.json``; None otherwise."""
    from fgs_recorded.loaders import load_builtin

    options = dict(config) if isinstance(config, dict) else {}
    return load_builtin(path, options)


@hookimpl
def fgs_add_commands():
    from fgs_recorded.command import CAPTURE

    return [CAPTURE]
