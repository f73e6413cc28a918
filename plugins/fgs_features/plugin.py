"""Registers the feature extractors of fgs_features."""

from __future__ import annotations

from fgs_core.hookspecs import hookimpl

from fgs_features.config import ClipConfig, Dinov2Config, SimDetectorConfig


@hookimpl
def fgs_register_components(registry) -> None:
    registry.add("features", "sim_detector", SimDetectorConfig)
    registry.add("features", "clip", ClipConfig)
    registry.add("features", "dinov2", Dinov2Config)
