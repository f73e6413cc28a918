"""The detectors and labellers plugin registers each of its components, with its config
dataclass, through the same hook a third-party plugin uses."""

from __future__ import annotations


def test_every_detector_is_registered_with_its_config():
    from fgs_detectors import plugin
    from fgs_detectors.config import GroundingDinoSamConfig, Owlv2SamConfig, SamAutoConfig

    items = []

    class Reg:
        def add(self, kind, name, cfg):
            items.append((kind, name, cfg))

    plugin.fgs_register_components(Reg())
    for name, cfg in (("owlv2_sam", Owlv2SamConfig), ("grounding_dino_sam", GroundingDinoSamConfig), ("sam_auto", SamAutoConfig)):
        assert ("detector", name, cfg) in items
