"""``features=sim_detector``: per-pixel features from a frame's instance detections.

Each detection's label is embedded with a text model (as Detic classifies regions with text
embeddings of class names) and written into the pixels of its mask; pixels outside every mask
are zero. Where masks overlap, the more confident detection wins. An optional noise model
(off by default) drops detections, swaps labels and erodes or dilates mask boundaries, for
robustness studies.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from fgs_core.config import component_options
from fgs_core.errors import ObservationError
from fgs_core.types import Detection, FeatureMap, RGBDFrame
from fgs_features.config import SimDetectorConfig
from fgs_features.text import embed_texts, text_dim

__all__ = ["SimDetectorFeatures", "detections_to_features"]


def _frame_name(frame: RGBDFrame) -> str:
    cam = getattr(frame, "camera", None)
    return f"frame of camera {getattr(cam, 'name', '?')!r}"


def detections_to_features(
    frame: RGBDFrame,
    detections: Sequence[Detection],
    encoder: str = "minilm",
    extra_labels: Sequence[str] = (),
    min_confidence: float = 0.0,
) -> FeatureMap:
    """Paint each detection's label embedding into its mask pixels.

    Returns a ``FeatureMap`` with ``features`` (H,W,D) float32 (unit rows or zero),
    ``vocabulary`` the labels seen (first-seen order, then ``extra_labels``) and their
    ``text_embeddings`` (V,D). Raises ``ObservationError`` on a mask of the wrong size or when
    the vocabulary would be empty.
    """
    rgb = np.asarray(frame.rgb)
    if rgb.ndim != 3:
        raise ObservationError(f"{_frame_name(frame)}: rgb must be (H,W,3), got shape {rgb.shape}")
    H, W = rgb.shape[:2]
    kept: list[Detection] = []
    for i, det in enumerate(detections):
        mask = np.asarray(det.mask)
        if mask.shape != (H, W):
            raise ObservationError(
                f"{_frame_name(frame)}: detection {i} ({det.label!r}) has a mask of shape {mask.shape}, "
                f"the image is {(H, W)}"
            )
        if float(det.confidence) >= min_confidence and str(det.label).strip():
            kept.append(det)
    vocabulary: list[str] = []
    for det in kept:
        if det.label not in vocabulary:
            vocabulary.append(det.label)
    for lab in extra_labels:
        if lab not in vocabulary:
            vocabulary.append(lab)
    if not vocabulary:
        raise ObservationError(
            f"{_frame_name(frame)}: no detections (above confidence {min_confidence}) and no extra labels, "
            "so the feature vocabulary is empty; check the detector or set extra_labels"
        )
    emb = embed_texts(vocabulary, encoder)
    index = {lab: i for i, lab in enumerate(vocabulary)}
    # Label index per pixel, -1 = nothing; most confident detection wins where masks overlap.
    label_img = np.full((H, W), -1, dtype=np.int32)
    conf_img = np.full((H, W), -np.inf, dtype=np.float32)
    for det in kept:
        m = np.asarray(det.mask, dtype=bool) & (float(det.confidence) > conf_img)
        label_img[m] = index[det.label]
        conf_img[m] = float(det.confidence)
    D = emb.shape[1]
    features = np.zeros((H, W, D), dtype=np.float32)
    seen = label_img >= 0
    features[seen] = emb[label_img[seen]]
    return FeatureMap(features=features, vocabulary=tuple(vocabulary), text_embeddings=emb)


class SimDetectorFeatures:
    """Feature extractor over the detections an ``RGBDFrame`` carries (the simulator's masks).

    Options: ``text_encoder`` (``"minilm"`` or ``"hash"``), ``min_confidence``,
    ``extra_labels`` (always in the vocabulary), and the noise model ``drop_prob`` (each
    detection is missed with this probability), ``label_swap_prob`` (its label replaced by
    another label of the frame, or ``"object"`` if there is none), ``mask_jitter_px`` (masks
    eroded or dilated by up to this many pixels), seeded by ``seed``.
    """

    needs_detections = True  # paints instance masks: frames without them need a detector first

    def __init__(self, **options: Any) -> None:
        """``options``: the fields of ``fgs_features.config.SimDetectorConfig``, declared there once."""
        opt = self.options = component_options(SimDetectorConfig, options, "features=sim_detector")
        _ = {}
        from fgs_features.text import ENCODERS

        if opt.text_encoder not in ENCODERS:
            raise ValueError(f"features.text_encoder={opt.text_encoder!r} is not known; valid: {', '.join(ENCODERS)}")
        for name, p in (("drop_prob", opt.drop_prob), ("label_swap_prob", opt.label_swap_prob)):
            if not 0.0 <= float(p) <= 1.0:
                raise ValueError(f"features.{name} must be in [0, 1], got {p}")
        if opt.mask_jitter_px < 0:
            raise ValueError(f"features.mask_jitter_px must be >= 0, got {opt.mask_jitter_px}")
        self.extra_labels = tuple(opt.extra_labels)
        self._rng = np.random.default_rng(opt.seed)

    @property
    def dim(self) -> int:
        return text_dim(self.options.text_encoder)

    def _noisy(self, detections: Sequence[Detection]) -> list[Detection]:
        if self.options.drop_prob == 0 and self.options.label_swap_prob == 0 and self.options.mask_jitter_px == 0:
            return list(detections)
        from scipy import ndimage

        labels = sorted({d.label for d in detections})
        out: list[Detection] = []
        for det in detections:
            if self._rng.random() < self.options.drop_prob:
                continue
            label = det.label
            if self._rng.random() < self.options.label_swap_prob:
                others = [lab for lab in labels if lab != det.label] or ["object"]
                label = others[int(self._rng.integers(len(others)))]
            mask = np.asarray(det.mask, dtype=bool)
            if self.options.mask_jitter_px:
                k = int(self._rng.integers(-self.options.mask_jitter_px, self.options.mask_jitter_px + 1))
                if k > 0:
                    mask = ndimage.binary_dilation(mask, iterations=k)
                elif k < 0:
                    mask = ndimage.binary_erosion(mask, iterations=-k)
            out.append(Detection(mask=mask, label=label, confidence=det.confidence))
        return out

    def extract(self, frame: RGBDFrame) -> FeatureMap:
        """Per-pixel label embeddings of ``frame`` (the frame is not modified)."""
        dets = self._noisy(tuple(frame.detections or ()))
        return detections_to_features(frame, dets, self.options.text_encoder, self.extra_labels, self.options.min_confidence)
