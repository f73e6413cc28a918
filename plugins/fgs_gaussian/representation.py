"""``representation=gaussian``: builds a ``GaussianScene`` from an observation."""

from __future__ import annotations

import dataclasses
from typing import Sequence

from fgs_core.errors import ConfigError
from fgs_core.types import FeatureMap, Observation
from fgs_gaussian.config import GaussianConfig

BACKENDS = ("cpu", "gsplat")


class GaussianRepresentation:
    """Fits semantic 3D Gaussians to the frames of an observation (see ``GaussianConfig`` for
    the options) and extracts object-level subsets. Takes the config fields as keyword args."""

    def __init__(self, **kwargs) -> None:
        names = {f.name for f in dataclasses.fields(GaussianConfig)} - {"_target_"}
        unknown = sorted(set(kwargs) - names)
        if unknown:
            raise ConfigError(f"representation=gaussian: unknown option(s) {unknown}; valid: {sorted(names)}")
        self.cfg = GaussianConfig(**kwargs)
        if self.cfg.backend not in BACKENDS:
            raise ConfigError(f"representation.backend={self.cfg.backend!r} is not valid; choose one of {', '.join(BACKENDS)}")
        if self.cfg.sh_degree != 0:
            raise ConfigError(f"representation.sh_degree={self.cfg.sh_degree}: the fit learns only 0 (view-independent colour); "
                              "PLY files of degree 1 to 3 are read and rendered by fgs_gaussian.ply.load")
        if self.cfg.iterations < 0 or self.cfg.max_gaussians <= 0 or self.cfg.feature_dim <= 0:
            raise ConfigError("representation: iterations must be >= 0, max_gaussians and feature_dim > 0")
        if self.cfg.fit_pixels < 0:
            raise ConfigError(f"representation.fit_pixels must be >= 0 (0: fit at full resolution), got {self.cfg.fit_pixels}")
        self.last_model = None

    def build(self, obs: Observation, features: Sequence[FeatureMap] | None = None):
        from fgs_gaussian.fit import fit
        from fgs_gaussian.scene import GaussianScene

        model = fit(obs, features, self.cfg)
        self.last_model = model
        background = model.info.get("background", [0.0, 0.0, 0.0])
        return GaussianScene.from_model(
            model, obs.workspace, obs.table_height, label_threshold=self.cfg.label_threshold,
            cluster_radius=self.cfg.cluster_radius, min_cluster_size=self.cfg.min_cluster_size, frames=obs.frames,
            backend=self.cfg.backend, text_encoder=self.cfg.text_encoder, background_color=background,
            ply_normals=self.cfg.ply_normals, forecast_rim_m=self.cfg.forecast_rim_m, forecast_fill=self.cfg.forecast_fill,
        )

    def refit(self, scene, obs: Observation, iterations: int):
        """``scene`` (a ``GaussianScene`` updated after a step) fitted ``iterations`` more steps to
        the re-observed views ``obs`` (``fgs_gaussian.fit.refit``): the same Gaussians, objects
        and indices, their points where the refit put their Gaussians. ``scene`` is not modified."""
        import numpy as np

        from fgs_core.types import SceneObject
        from fgs_gaussian.fit import refit
        from fgs_gaussian.scene import GaussianScene

        model = refit(scene.model, obs, self.cfg, iterations)
        means = np.asarray(model.means, float)

        def moved(o: SceneObject | None) -> SceneObject | None:
            return None if o is None else dataclasses.replace(o, points=means[np.asarray(o.indices, dtype=np.int64)])

        return GaussianScene(model, [moved(o) for o in scene.objects], moved(scene.background), scene.workspace, scene.table_height,
                             scene.backend, scene.text_encoder, scene.background_color, scene.ply_normals, scene.forecast_rim_m,
                             scene.forecast_fill)
