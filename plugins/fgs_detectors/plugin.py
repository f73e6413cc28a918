"""Registers the first-party detectors and labellers of fgs_detectors."""

from __future__ import annotations

from fgs_core.hookspecs import hookimpl
from fgs_detectors.config import ClipLabellerConfig, GeometricDetectorConfig, GroundingDinoSamConfig, Owlv2SamConfig, SamAutoConfig


@hookimpl
def fgs_register_components(registry) -> None:
    registry.add("detector", "geometric", GeometricDetectorConfig)
    registry.add("labeller", "clip", ClipLabellerConfig)
    registry.add("detector", "owlv2_sam", Owlv2SamConfig)
    registry.add("detector", "grounding_dino_sam", GroundingDinoSamConfig)
    registry.add("detector", "sam_auto", SamAutoConfig)
