"""Registers the feature extractors of fgs_features and its text encoders ("minilm", "hash")."""

from __future__ import annotations

from fgs_core.hookspecs import hookimpl
from fgs_features.config import ClipConfig, Dinov2Config, SimDetectorConfig


@hookimpl
def fgs_register_components(registry) -> None:
    registry.add("features", "sim_detector", SimDetectorConfig)
    registry.add("features", "clip", ClipConfig)
    registry.add("features", "dinov2", Dinov2Config)


class FeaturesTextEncoder:
    """A ``fgs_core.interfaces.TextEncoder`` over ``fgs_features.text`` (which caches the
    embedding of every normalised text). The MiniLM model loads on the first ``embed``; a
    missing ``forecast-gs[text]`` is an ImportError then, naming the extra."""

    def __init__(self, name: str, device: str = "cpu") -> None:
        from fgs_features import text

        self._text = text
        self.name = name
        self.device = device
        self.dim = text.text_dim(name)

    def embed(self, texts):
        return self._text.embed_texts(texts, encoder=self.name, device=self.device)

    def __repr__(self) -> str:
        return f"FeaturesTextEncoder({self.name!r}, device={self.device!r})"


def _minilm(device: str = "cpu") -> FeaturesTextEncoder:
    return FeaturesTextEncoder("minilm", device)


def _hash(device: str = "cpu") -> FeaturesTextEncoder:
    return FeaturesTextEncoder("hash", device)  # no model: the device changes nothing


@hookimpl
def fgs_text_encoders() -> dict:
    return {"minilm": _minilm, "hash": _hash}
