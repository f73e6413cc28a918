"""Registers the point-cloud representation."""

from __future__ import annotations

from fgs_core.hookspecs import hookimpl
from fgs_pointcloud.config import PointCloudConfig


@hookimpl
def fgs_register_components(registry) -> None:
    registry.add("representation", "pointcloud", PointCloudConfig)
