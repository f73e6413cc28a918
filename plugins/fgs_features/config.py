"""Configs of the feature extractors (dataclasses only; no heavy imports)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import List, Optional


@dataclass
class SimDetectorConfig:
    """``features=sim_detector``: the frame's detections painted with their label embeddings.

    ``text_encoder``: ``minilm`` (the packaged all-MiniLM-L6-v2, 384-d) or ``hash`` (hashed
    character n-grams, no model). The noise model (``drop_prob``, ``label_swap_prob``,
    ``mask_jitter_px``, seeded by ``seed``) is off by default.
    """

    _target_: str = "fgs_features.sim_detector.SimDetectorFeatures"
    text_encoder: str = "minilm"
    min_confidence: float = 0.0
    extra_labels: List[str] = field(default_factory=list)
    drop_prob: float = 0.0
    label_swap_prob: float = 0.0
    mask_jitter_px: int = 0
    seed: int = 0
