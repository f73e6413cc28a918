"""``features=clip``: dense CLIP features from a local transformers CLIP model.

The vision tower's patch tokens go through its final layer norm and the visual projection
into the joint image-text space (the dense reading of CLIP used by MaskCLIP-style methods),
then are bilinearly upsampled to the image and normalised per pixel. The vocabulary (the
configured ``labels`` plus, optionally, the labels of the frame's detections) is embedded by
the text tower with a prompt template, in the same space.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from fgs_core.config import component_options
from fgs_core.errors import ObservationError
from fgs_core.types import FeatureMap, RGBDFrame
from fgs_features.config import ClipConfig
from fgs_features.hf import load_cached, patch_grid_to_pixels, preprocess, read_norm, require_vision, resolve_model_dir

__all__ = ["ClipFeatures"]

CLIP_MEAN = (0.48145466, 0.4578275, 0.40821073)
CLIP_STD = (0.26862954, 0.26130258, 0.27577711)


def _load(model_dir: str, device: str, local_files_only: bool):
    require_vision("features=clip")
    from transformers import AutoTokenizer, CLIPModel

    model = CLIPModel.from_pretrained(model_dir, local_files_only=local_files_only).to(device).eval()
    tokenizer = AutoTokenizer.from_pretrained(model_dir, local_files_only=local_files_only)
    return model, tokenizer


class ClipFeatures:
    """Per-pixel CLIP features of a frame and CLIP text embeddings of its vocabulary.

    ``model_path``: a directory with a CLIP model and tokenizer saved by transformers.
    ``labels``: vocabulary always embedded; ``use_detection_labels``: add the labels of the
    frame's detections; ``prompt``: template with ``{}`` for the label; ``input_size``: the
    short side (pixels) the image is resized to (default: the model's image size).
    """

    def __init__(self, **options: Any) -> None:
        """``options``: the fields of ``fgs_features.config.ClipConfig``, declared there once."""
        opt = self.options = component_options(ClipConfig, options, "features=clip")
        _ = {}
        self.model_dir = resolve_model_dir(opt.model_path, "features=clip", "features.model_path", opt.local_files_only)
        if "{}" not in opt.prompt:
            raise ValueError(f"features.prompt must contain '{{}}' for the label, got {opt.prompt!r}")
        self.labels = tuple(opt.labels)
        self.model, self.tokenizer = load_cached(
            ("clip", self.model_dir, opt.device), lambda: _load(self.model_dir, opt.device, opt.local_files_only)
        )
        vc = self.model.config.vision_config
        self.patch = int(vc.patch_size)
        self.input_size = int(opt.input_size or vc.image_size)
        self.mean, self.std = read_norm(self.model_dir, CLIP_MEAN, CLIP_STD)
        self._text_cache: dict[str, np.ndarray] = {}

    @property
    def dim(self) -> int:
        return int(self.model.config.projection_dim)

    def embed_text(self, labels: Sequence[str]) -> np.ndarray:
        """(N, D) unit CLIP text embeddings of ``labels`` (prompted)."""
        import torch

        missing = [lab for lab in dict.fromkeys(labels) if lab not in self._text_cache]
        if missing:
            tok = self.tokenizer([self.options.prompt.format(lab) for lab in missing], padding=True, return_tensors="pt")
            with torch.inference_mode():
                out = self.model.text_model(input_ids=tok["input_ids"].to(self.options.device), attention_mask=tok["attention_mask"].to(self.options.device))
                emb = self.model.text_projection(out.pooler_output)
                emb = torch.nn.functional.normalize(emb, dim=-1).cpu().numpy().astype(np.float32)
            for lab, e in zip(missing, emb):
                self._text_cache[lab] = e
        if not labels:
            return np.zeros((0, self.dim), dtype=np.float32)
        return np.stack([self._text_cache[lab] for lab in labels])

    def pixel_features(self, rgb: np.ndarray) -> np.ndarray:
        """(H, W, D) unit CLIP features of an (H, W, 3) uint8 image."""
        import torch

        x, grid = preprocess(np.asarray(rgb), self.input_size, self.patch, self.mean, self.std)
        with torch.inference_mode():
            vm = self.model.vision_model
            out = vm(pixel_values=x.to(self.options.device), interpolate_pos_encoding=True)
            tokens = out.last_hidden_state[0, 1:]  # drop the class token
            tokens = self.model.visual_projection(vm.post_layernorm(tokens)).cpu()
        if tokens.shape[0] != grid[0] * grid[1]:
            raise RuntimeError(f"CLIP returned {tokens.shape[0]} patch tokens for a {grid} grid")
        return patch_grid_to_pixels(tokens, grid, rgb.shape[:2])

    def extract(self, frame: RGBDFrame) -> FeatureMap:
        """Dense CLIP features of ``frame`` and the text embeddings of its vocabulary."""
        vocab = list(self.labels)
        if self.options.use_detection_labels:
            for d in frame.detections or ():
                if d.label not in vocab:
                    vocab.append(d.label)
        if not vocab:
            raise ObservationError(
                f"frame of camera {frame.camera.name!r}: the clip vocabulary is empty (no features.labels and no "
                "detections); set features.labels"
            )
        rgb = np.asarray(frame.rgb)
        if rgb.ndim != 3 or rgb.shape[2] != 3:
            raise ObservationError(f"frame of camera {frame.camera.name!r}: rgb must be (H,W,3), got {rgb.shape}")
        return FeatureMap(features=self.pixel_features(rgb), vocabulary=tuple(vocab), text_embeddings=self.embed_text(vocab))
