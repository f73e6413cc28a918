"""Registers the feature extractors of fgs_features."""

from __future__ import annotations

from fgs_core.hookspecs import hookimpl

from fgs_features.config import SimDetectorConfig


@hookimpl
def fgs_register_components(registry) -> None:
    registry.add("features", "sim_detector", SimDetectorConfig)
