"""Configs of the feature extractors (dataclasses only; no heavy imports)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import List, Optional

from fgs_core.options import in_range, non_negative, positive


@dataclass
class SimDetectorConfig:
    """``features=sim_detector``: the frame's detections painted with their label embeddings.

    ``text_encoder``: ``minilm`` (the packaged all-MiniLM-L6-v2, 384-d) or ``hash`` (hashed
    character n-grams, no model). The noise model (``drop_prob``, ``label_swap_prob``,
    ``mask_jitter_px``, seeded by ``seed``) is off by default.
    """

    _target_: str = "fgs_features.sim_detector.SimDetectorFeatures"
    text_encoder: str = "minilm"
    min_confidence: float = in_range(0.0, 0.0, 1.0)
    extra_labels: List[str] = field(default_factory=list)
    drop_prob: float = in_range(0.0, 0.0, 1.0)
    label_swap_prob: float = in_range(0.0, 0.0, 1.0)
    mask_jitter_px: int = non_negative(0)
    seed: int = non_negative(0)


@dataclass
class ClipConfig:
    """``features=clip``: dense CLIP features; the vocabulary is embedded by CLIP's text tower.

    ``model_path``: a local directory with a CLIP model and tokenizer saved by transformers
    (required; nothing is downloaded unless ``local_files_only=false``).
    """

    _target_: str = "fgs_features.clip.ClipFeatures"
    model_path: Optional[str] = None
    labels: List[str] = field(default_factory=list)
    use_detection_labels: bool = True
    prompt: str = "a photo of a {}."
    input_size: Optional[int] = positive(None)  # short side in pixels; default: the model's image size
    device: str = "cpu"
    local_files_only: bool = True


@dataclass
class Dinov2Config:
    """``features=dinov2``: dense DINOv2 features; labels are visual prototypes from the
    frame's detections (DINOv2 has no text tower).

    ``model_path``: a local directory with a DINOv2 model saved by transformers (required).
    """

    _target_: str = "fgs_features.dinov2.Dinov2Features"
    model_path: Optional[str] = None
    input_size: int = positive(224)
    min_confidence: float = in_range(0.0, 0.0, 1.0)
    device: str = "cpu"
    local_files_only: bool = True
