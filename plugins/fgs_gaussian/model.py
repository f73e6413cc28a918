"""The Gaussian field: parameters of every primitive, in the world frame.

Storage follows the 3DGS conventions (so the PLY export is a direct write): ``quats`` (N,4)
unit quaternions (w, x, y, z), ``log_scales`` (N,3) natural log of the standard deviations in
metres along the rotated axes, ``opacity_logits`` (N,), ``f_dc`` (N,3) the degree-0 spherical
harmonics coefficient (colour = 0.5 + C0 * f_dc), ``f_rest`` (N,3*(K-1)) higher SH
coefficients (kept for files read from other tools; rendering uses degree 0).
``features`` (N,F) are the distilled semantic features in a compact space whose rows of
``feature_basis`` (F,D) span the extractor's D-dimensional embedding space.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

SH_C0 = 0.28209479177387814


def sigmoid(x: np.ndarray) -> np.ndarray:
    return 1.0 / (1.0 + np.exp(-x))


@dataclass
class GaussianModel:
    means: np.ndarray
    quats: np.ndarray
    log_scales: np.ndarray
    opacity_logits: np.ndarray
    f_dc: np.ndarray
    f_rest: np.ndarray | None = None
    features: np.ndarray | None = None
    feature_basis: np.ndarray | None = None
    vocabulary: tuple[str, ...] = ()
    text_embeddings: np.ndarray | None = None
    info: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        n = len(self.means)
        for name in ("quats", "log_scales", "opacity_logits", "f_dc"):
            if len(getattr(self, name)) != n:
                raise ValueError(f"GaussianModel: {name} has {len(getattr(self, name))} rows, means has {n}")

    def __len__(self) -> int:
        return len(self.means)

    @property
    def colors(self) -> np.ndarray:
        """(N,3) RGB in [0,1]."""
        return np.clip(0.5 + SH_C0 * np.asarray(self.f_dc), 0.0, 1.0)

    @property
    def opacities(self) -> np.ndarray:
        return sigmoid(np.asarray(self.opacity_logits, dtype=np.float64)).astype(np.float32)

    @property
    def scales(self) -> np.ndarray:
        return np.exp(np.asarray(self.log_scales))

    def label_scores(self) -> np.ndarray:
        """(N,V) per-Gaussian score of each vocabulary label: feature . text embedding (the
        FeatureMap contract), in the compact space."""
        if self.features is None or self.text_embeddings is None or self.feature_basis is None:
            return np.zeros((len(self), 0), dtype=np.float32)
        t = np.asarray(self.text_embeddings) @ np.asarray(self.feature_basis).T  # (V,F)
        return np.asarray(self.features) @ t.T

    def subset(self, index) -> "GaussianModel":
        def take(a):
            return None if a is None else np.asarray(a)[index].copy()

        return dataclasses.replace(
            self, means=take(self.means), quats=take(self.quats), log_scales=take(self.log_scales),
            opacity_logits=take(self.opacity_logits), f_dc=take(self.f_dc), f_rest=take(self.f_rest),
            features=take(self.features), info=dict(self.info),
        )

    def copy(self) -> "GaussianModel":
        return self.subset(slice(None))
