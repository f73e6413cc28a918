"""``features=dinov2``: dense DINOv2 features from a local transformers model.

The patch tokens of the last layer (after the model's final layer norm) are bilinearly
upsampled to the image and normalised per pixel. DINOv2 has no text tower, so its
"vocabulary" comes from the frame's detections: each label is embedded as the normalised mean
feature inside that label's masks (a visual prototype in the same space), so that
``features @ text_embeddings.T`` still gives per-pixel label scores.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from fgs_core.config import component_options
from fgs_core.errors import ObservationError
from fgs_core.types import FeatureMap, RGBDFrame
from fgs_features.config import Dinov2Config
from fgs_features.hf import load_cached, patch_grid_to_pixels, preprocess, read_norm, require_vision, resolve_model_dir

__all__ = ["Dinov2Features"]

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)


def _load(model_dir: str, device: str, local_files_only: bool):
    require_vision("features=dinov2")
    from transformers import AutoModel

    return AutoModel.from_pretrained(model_dir, local_files_only=local_files_only).to(device).eval()


class Dinov2Features:
    """Per-pixel DINOv2 features of a frame with per-label visual prototypes.

    ``model_path``: a directory with a DINOv2 model saved by transformers; ``input_size``:
    the short side (pixels) the image is resized to (a multiple of the patch size is used;
    default 224); ``min_confidence``: detections below it make no prototype.
    """

    needs_detections = True  # paints instance masks: frames without them need a detector first

    def __init__(self, **options: Any) -> None:
        """``options``: the fields of ``fgs_features.config.Dinov2Config``, declared there once."""
        opt = self.options = component_options(Dinov2Config, options, "features=dinov2")
        _ = {}
        self.model_dir = resolve_model_dir(opt.model_path, "features=dinov2", "features.model_path", opt.local_files_only)
        self.model = load_cached(("dinov2", self.model_dir, opt.device), lambda: _load(self.model_dir, opt.device, opt.local_files_only))
        cfg = self.model.config
        if getattr(cfg, "model_type", "") not in ("dinov2", "dinov2_with_registers"):
            raise ValueError(f"features.model_path={self.model_dir!r} holds a {cfg.model_type!r} model, not DINOv2")
        self.patch = int(cfg.patch_size)
        self.num_registers = int(getattr(cfg, "num_register_tokens", 0) or 0)
        self.mean, self.std = read_norm(self.model_dir, IMAGENET_MEAN, IMAGENET_STD)

    @property
    def dim(self) -> int:
        return int(self.model.config.hidden_size)

    def pixel_features(self, rgb: np.ndarray) -> np.ndarray:
        """(H, W, D) unit DINOv2 features of an (H, W, 3) uint8 image."""
        import torch

        x, grid = preprocess(np.asarray(rgb), self.options.input_size, self.patch, self.mean, self.std)
        with torch.inference_mode():
            out = self.model(pixel_values=x.to(self.options.device))
            tokens = out.last_hidden_state[0, 1 + self.num_registers :].cpu()
        if tokens.shape[0] != grid[0] * grid[1]:
            raise RuntimeError(f"DINOv2 returned {tokens.shape[0]} patch tokens for a {grid} grid")
        return patch_grid_to_pixels(tokens, grid, rgb.shape[:2])

    def extract(self, frame: RGBDFrame) -> FeatureMap:
        """Dense DINOv2 features of ``frame`` and visual prototypes of its detections' labels."""
        name = frame.camera.name
        rgb = np.asarray(frame.rgb)
        if rgb.ndim != 3 or rgb.shape[2] != 3:
            raise ObservationError(f"frame of camera {name!r}: rgb must be (H,W,3), got {rgb.shape}")
        dets: Sequence = [d for d in (frame.detections or ()) if float(d.confidence) >= self.options.min_confidence]
        masks: dict[str, np.ndarray] = {}
        for i, d in enumerate(dets):
            m = np.asarray(d.mask, dtype=bool)
            if m.shape != rgb.shape[:2]:
                raise ObservationError(f"frame of camera {name!r}: detection {i} ({d.label!r}) has a mask of shape {m.shape}, the image is {rgb.shape[:2]}")
            masks[d.label] = masks.get(d.label, np.zeros_like(m)) | m
        masks = {k: m for k, m in masks.items() if m.any()}
        if not masks:
            raise ObservationError(
                f"frame of camera {name!r}: dinov2 has no text encoder and takes its vocabulary from the frame's "
                "detections, but this frame has none, so the vocabulary is empty"
            )
        F = self.pixel_features(rgb)
        vocab = tuple(masks)
        protos = np.stack([F[masks[k]].mean(axis=0) for k in vocab]).astype(np.float32)
        protos /= np.maximum(np.linalg.norm(protos, axis=1, keepdims=True), 1e-12)
        return FeatureMap(features=F, vocabulary=vocab, text_embeddings=protos)
