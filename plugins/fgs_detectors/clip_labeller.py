"""``labeller=clip``: names class-agnostic instances by zero-shot CLIP classification of crops.

For each instance (of ``detector=geometric``), the ``max_views`` frames where its mask is
largest (at least ``min_pixels`` pixels) are used: the mask's bounding box, widened by
``crop_margin`` of its size on each side, is cropped with the pixels outside the mask greyed,
resized to the model's image size and embedded by CLIP's image tower. The unit embeddings are
averaged over the views and compared with the prompted text embeddings of the vocabulary; the
softmax (at CLIP's learnt logit scale) gives each label's score. Labels under 0.01 are left
out, the best one is always kept.

torch and transformers are imported on first use only; the model is loaded once per process
from a local directory saved by transformers (``save_pretrained``).
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from fgs_core.config import component_options
from fgs_core.errors import ConfigError, DetectionError
from fgs_core.models import load_cached, read_norm, require_vision, resolve_model_dir
from fgs_core.types import ObjectInstance, Observation
from fgs_detectors.config import ClipLabellerConfig

__all__ = ["ClipLabeller", "crop_instance"]

CLIP_MEAN = (0.48145466, 0.4578275, 0.40821073)
CLIP_STD = (0.26862954, 0.26130258, 0.27577711)
_GREY = 128


def crop_instance(rgb: np.ndarray, mask: np.ndarray, margin: float) -> np.ndarray:
    """The (h,w,3) uint8 crop of ``mask``'s bounding box widened by ``margin`` of its size on
    each side (clipped to the image), pixels outside the mask set to grey."""
    rgb = np.asarray(rgb)
    mask = np.asarray(mask, dtype=bool)
    rows = np.flatnonzero(mask.any(axis=1))
    cols = np.flatnonzero(mask.any(axis=0))
    if not len(rows):
        raise ValueError("empty mask")
    H, W = mask.shape
    y0, y1, x0, x1 = rows[0], rows[-1] + 1, cols[0], cols[-1] + 1
    my, mx = int(round(margin * (y1 - y0))), int(round(margin * (x1 - x0)))
    y0, y1, x0, x1 = max(0, y0 - my), min(H, y1 + my), max(0, x0 - mx), min(W, x1 + mx)
    crop = rgb[y0:y1, x0:x1].copy()
    crop[~mask[y0:y1, x0:x1]] = _GREY
    return crop


class ClipLabeller:
    """Implements ``fgs_core.interfaces.Labeller``; options are the fields of
    ``fgs_detectors.config.ClipLabellerConfig``."""

    def __init__(self, **options: Any) -> None:
        """``options``: the fields of ``fgs_detectors.config.ClipLabellerConfig``, declared there once."""
        opt = self.options = component_options(ClipLabellerConfig, options, "labeller=clip")
        _ = {}
        if "{}" not in opt.prompt:
            raise ConfigError(f"labeller.prompt must contain '{{}}' for the label, got {opt.prompt!r}")
        if opt.max_views < 1:
            raise ConfigError(f"labeller.max_views must be >= 1, got {opt.max_views}")
        if opt.crop_margin < 0:
            raise ConfigError(f"labeller.crop_margin must be >= 0, got {opt.crop_margin}")
        self.model_dir = resolve_model_dir(opt.model_path, "labeller=clip", "labeller.model_path", opt.local_files_only)
        self._model = None
        self._tokenizer = None
        self._text_cache: dict[str, np.ndarray] = {}

    # ------------------------------------------------------------------ model
    def _ensure_model(self):
        if self._model is None:
            require_vision("labeller=clip")

            def load():
                from transformers import AutoTokenizer, CLIPModel

                try:
                    model = CLIPModel.from_pretrained(self.model_dir, local_files_only=self.options.local_files_only).to(self.options.device).eval()
                    tok = AutoTokenizer.from_pretrained(self.model_dir, local_files_only=self.options.local_files_only)
                except (OSError, ValueError) as e:
                    raise DetectionError(
                        f"labeller=clip could not load a CLIP model and tokenizer from {self.model_dir!r}: {e}"
                    ) from e
                return model, tok

            self._model, self._tokenizer = load_cached(("clip_labeller", self.model_dir, self.options.device), load)
            self.mean, self.std = read_norm(self.model_dir, CLIP_MEAN, CLIP_STD)
        return self._model

    def embed_text(self, labels: Sequence[str]) -> np.ndarray:
        """(N, D) unit text embeddings of the prompted ``labels``."""
        import torch

        model = self._ensure_model()
        missing = [lab for lab in dict.fromkeys(labels) if lab not in self._text_cache]
        if missing:
            tok = self._tokenizer([self.options.prompt.format(lab) for lab in missing], padding=True, return_tensors="pt")
            with torch.inference_mode():
                out = model.text_model(input_ids=tok["input_ids"].to(self.options.device), attention_mask=tok["attention_mask"].to(self.options.device))
                emb = torch.nn.functional.normalize(model.text_projection(out.pooler_output), dim=-1)
            for lab, e in zip(missing, emb.cpu().numpy().astype(np.float32)):
                self._text_cache[lab] = e
        return np.stack([self._text_cache[lab] for lab in labels])

    def embed_crops(self, crops: Sequence[np.ndarray]) -> np.ndarray:
        """(N, D) unit image embeddings of (h,w,3) uint8 crops."""
        import torch
        import torch.nn.functional as F

        model = self._ensure_model()
        size = int(model.config.vision_config.image_size)
        xs = []
        for c in crops:
            x = torch.from_numpy(np.ascontiguousarray(c)).permute(2, 0, 1)[None].float() / 255.0
            xs.append(F.interpolate(x, size=(size, size), mode="bilinear", align_corners=False, antialias=True))
        x = torch.cat(xs)
        x = (x - torch.from_numpy(self.mean)[None, :, None, None]) / torch.from_numpy(self.std)[None, :, None, None]
        with torch.inference_mode():
            out = model.vision_model(pixel_values=x.to(self.options.device))
            emb = torch.nn.functional.normalize(model.visual_projection(out.pooler_output), dim=-1)
        return emb.cpu().numpy().astype(np.float32)

    # ------------------------------------------------------------------ labeller contract
    def _views(self, obs: Observation, inst: ObjectInstance) -> list[int]:
        sizes = []
        for fi, m in enumerate(inst.masks):
            if m is None or fi >= len(obs.frames):
                continue
            n = int(np.count_nonzero(m))
            if n >= self.options.min_pixels:
                sizes.append((n, fi))
        sizes.sort(key=lambda t: (-t[0], t[1]))
        return [fi for _, fi in sizes[: self.options.max_views]]

    def label(self, obs: Observation, instances: Sequence[ObjectInstance], vocabulary: Sequence[str]) -> list[dict[str, float]]:
        """One {label: probability} per instance, best first; {} for an instance seen in no view
        with at least ``min_pixels`` pixels."""
        vocab = [str(v) for v in dict.fromkeys(vocabulary) if str(v).strip()]
        if not vocab:
            raise DetectionError(
                "labeller=clip was given an empty vocabulary: there is nothing to name the instances with; "
                "give the run an instruction with object nouns, a task with object names or a label list"
            )
        if not instances:
            return []
        import torch

        text = self.embed_text(vocab)
        scale = float(self._model.logit_scale.exp().item()) if hasattr(self._model, "logit_scale") else 100.0
        out: list[dict[str, float]] = []
        for inst in instances:
            views = self._views(obs, inst)
            if not views:
                out.append({})
                continue
            crops = [crop_instance(obs.frames[fi].rgb, inst.masks[fi], self.options.crop_margin) for fi in views]
            emb = self.embed_crops(crops).mean(axis=0)
            emb = emb / max(float(np.linalg.norm(emb)), 1e-12)
            logits = torch.from_numpy(scale * (text @ emb).astype(np.float64))
            probs = torch.softmax(logits, dim=0).numpy()
            order = np.argsort(-probs, kind="stable")
            scores = {vocab[i]: float(np.clip(probs[i], 0.0, 1.0)) for i in order if probs[i] >= self.options.min_score or i == order[0]}
            out.append(scores)
        return out
