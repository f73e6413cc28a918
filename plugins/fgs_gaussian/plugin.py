"""Registers the Gaussian representation."""

from __future__ import annotations

from fgs_core.hookspecs import hookimpl
from fgs_gaussian.config import GaussianConfig


@hookimpl
def fgs_register_components(registry) -> None:
    registry.add("representation", "gaussian", GaussianConfig)
