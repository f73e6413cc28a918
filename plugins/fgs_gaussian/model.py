"""The Gaussian field: parameters of every primitive, in the world frame.

Storage follows the 3DGS conventions (so the PLY export is a direct write): ``quats`` (N,4)
unit quaternions (w, x, y, z), ``log_scales`` (N,3) natural log of the standard deviations in
metres along the rotated axes, ``opacity_logits`` (N,), ``f_dc`` (N,3) the degree-0 spherical
harmonics coefficient (colour = 0.5 + C0 * f_dc), ``f_rest`` (N,3*(K-1)) the SH
coefficients of degrees 1..d, K = (d+1)^2, channel-major as in the 3DGS files (see
``fgs_gaussian.sh``; None for degree 0, which is what the fit learns). Rendering evaluates every
degree at the view direction (``view_colors``).
``features`` (N,F) are the distilled semantic features in a compact space whose rows of
``feature_basis`` (F,D) span the extractor's D-dimensional embedding space.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from fgs_gaussian.sh import REST_COUNTS, SH_C0  # noqa: F401  (SH_C0 is also imported from here)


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
    extra: dict = field(default_factory=dict)
    file_quats: np.ndarray | None = None
    # what is seen behind the Gaussians (``fgs_gaussian.environment.EnvironmentMap``), or None
    # for the scene's constant background colour; not part of the PLY file
    environment: object | None = None

    def __post_init__(self) -> None:
        n = len(self.means)
        for name in ("quats", "log_scales", "opacity_logits", "f_dc"):
            if len(getattr(self, name)) != n:
                raise ValueError(f"GaussianModel: {name} has {len(getattr(self, name))} rows, means has {n}")
        if self.f_rest is not None:
            shape = np.shape(self.f_rest)
            if len(shape) != 2 or shape[0] != n or shape[1] not in REST_COUNTS.values():
                raise ValueError(f"GaussianModel: f_rest has shape {shape}, expected ({n}, k) with k one of "
                                 f"{sorted(REST_COUNTS.values())} (SH degree 0..3)")
        for name, a in self.extra.items():
            if np.shape(a) != (n,):
                raise ValueError(f"GaussianModel: extra property {name!r} has shape {np.shape(a)}, expected ({n},)")
        if self.file_quats is not None and np.shape(self.file_quats) != (n, 4):
            raise ValueError(f"GaussianModel: file_quats has shape {np.shape(self.file_quats)}, expected ({n}, 4)")

    def __len__(self) -> int:
        return len(self.means)

    @property
    def sh_degree(self) -> int:
        """0..3: the degree of the spherical harmonics in ``f_dc`` and ``f_rest``."""
        return 0 if self.f_rest is None else {k: d for d, k in REST_COUNTS.items()}[np.shape(self.f_rest)[1]]

    @property
    def colors(self) -> np.ndarray:
        """(N,3) RGB in [0,1] of the degree-0 term (the view-independent colour)."""
        return np.clip(0.5 + SH_C0 * np.asarray(self.f_dc), 0.0, 1.0)

    def view_colors(self, camera_center) -> np.ndarray:
        """(N,3) float32 RGB in [0,1] of every Gaussian seen from ``camera_center`` (3,) (world
        frame): the SH of the model's degree evaluated at the unit direction from the camera
        centre to the mean (``fgs_gaussian.sh``), plus 0.5, clamped to [0,1]. Degree 0 is
        ``colors``, whatever the view. The 3DGS renderer clamps at 0 only; the clamp at 1 is
        kept at every degree so that a file renders the same whatever degree it is stored at
        (it differs only where a Gaussian brighter than white is partly transparent)."""
        if self.sh_degree == 0:
            return self.colors.astype(np.float32)
        from fgs_gaussian import sh

        means = np.asarray(self.means, dtype=np.float64)
        dirs = sh.view_directions(means, np.asarray(camera_center, dtype=np.float64).reshape(3))
        rgb = sh.colors(np.asarray(self.f_dc, np.float64), np.asarray(self.f_rest, np.float64), dirs)
        return np.clip(rgb, 0.0, 1.0).astype(np.float32)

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
            features=take(self.features), info=dict(self.info), extra={k: take(v) for k, v in self.extra.items()},
            file_quats=take(self.file_quats),
        )

    def copy(self) -> "GaussianModel":
        return self.subset(slice(None))
