"""``sampler=cem``: cross-entropy refinement of candidates around the best ones.

Round 0 draws ``n`` candidates over the target region (``init``: sobol or uniform). Each
following round fits a Gaussian to the elite set (the ``elite_fraction`` best candidates so
far: feasible before infeasible, then by total score) in (x, y, yaw), with its position and
yaw standard deviations kept above ``min_std_m`` and ``min_std_yaw_deg``, draws ``n`` new
candidates from it, projects them back into the region and scores them. The result is the
``n`` best of all rounds, best first, each with its round and score in ``provenance``.

The scorer that ranks the rounds is ``scorer``: a scorer object, a config with ``_target_``
(Hydra instantiates it before it gets here) or a registered scorer's name (``fcl``,
``composite``...). By default (null) it is the pipeline's configured scorer, bound when the
components are built (``bind_scorer``); on its own, a ``composite`` with its config's
defaults. The pipeline scores the returned candidates again with its own scorer, so every
candidate is scored ``rounds`` + 1 times in all.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from fgs_core.errors import ConfigError
from fgs_core.types import Candidate, Scene, TaskSpec
from fgs_samplers.config import CemSamplerConfig
from fgs_samplers.samplers import RegionSampler, make_candidates

__all__ = ["CemSampler"]


def _build_scorer(spec: Any) -> Any:
    """A scorer from an object with ``score``, a registered scorer's name, or a config with
    ``_target_`` (through the component registry and Hydra, like any component)."""
    if hasattr(spec, "score"):
        return spec
    if isinstance(spec, str):
        from fgs_core.registry import get_plugin_system

        return get_plugin_system().registry.build("scorer", spec)
    if isinstance(spec, Mapping) and spec.get("_target_"):
        from hydra.utils import instantiate

        return instantiate(dict(spec), _convert_="all")
    raise ConfigError(f"sampler.scorer: a scorer name, a config with _target_ or null, got {spec!r}")


class CemSampler(RegionSampler):
    """Cross-entropy method over (x, y, yaw) in the target region."""

    name = "cem"

    config_class = CemSamplerConfig

    def __init__(self, **options: Any) -> None:
        super().__init__(**options)
        o = self.options  # rounds >= 1 and elite_fraction in (0, 1] are their options' domains (fgs_samplers.config)
        if o.init not in ("sobol", "uniform"):
            raise ValueError(f"sampler.init must be sobol or uniform, got {o.init!r}")
        self._scorer_spec = o.scorer
        self._scorer = None
        self.last_history: list[dict] = []

    def bind_scorer(self, scorer: Any) -> None:
        """The pipeline's configured scorer (``fgs_core.interfaces.NeedsScorer``): it ranks the
        rounds unless ``sampler.scorer`` names another."""
        if self._scorer_spec is None:
            self._scorer = scorer

    @property
    def scorer(self):
        if self._scorer is None:
            self._scorer = _build_scorer("composite" if self._scorer_spec is None else self._scorer_spec)
        return self._scorer

    def _rank_keys(self, scores) -> np.ndarray:
        return np.array([s.total + (0.0 if s.feasible else 1e6) for s in scores])

    def sample(self, scene: Scene, task: TaskSpec, n: int, rng: np.random.Generator) -> list[Candidate]:
        if n <= 0:
            return []
        region, obj = self.region(scene, task)
        if self.options.init == "sobol":
            from fgs_samplers.samplers import SobolSampler

            u = SobolSampler.unit_samples(self, n, rng)
        else:
            u = rng.random((n, 3))
        xy = region.map_unit(u[:, :2])
        yaw = self.yaw_of(u[:, 2])
        full_turn = abs((self.yaw_hi - self.yaw_lo) - 2 * math.pi) < 1e-9
        all_xy, all_yaw, all_key, all_round = [], [], [], []
        self.last_history = []
        n_elite = max(2, int(math.ceil(self.options.elite_fraction * n)))
        for r in range(self.options.rounds):
            cands = make_candidates(task, obj, region, xy, yaw, self.name, release=self.options.clearance)
            keys = self._rank_keys(self.scorer.score(scene, task, cands))
            all_xy.append(xy)
            all_yaw.append(yaw)
            all_key.append(keys)
            all_round.append(np.full(len(xy), r))
            P_xy, P_yaw, P_key = np.concatenate(all_xy), np.concatenate(all_yaw), np.concatenate(all_key)
            elite = np.argsort(P_key, kind="stable")[:n_elite]
            self.last_history.append({"round": r, "best": float(P_key[elite[0]]), "elite_mean": float(P_key[elite].mean())})
            if r == self.options.rounds - 1:
                break
            mu = P_xy[elite].mean(axis=0)
            std = np.maximum(P_xy[elite].std(axis=0), self.options.min_std_m)
            yaw_mu = math.atan2(np.sin(P_yaw[elite]).mean(), np.cos(P_yaw[elite]).mean())
            dev = (P_yaw[elite] - yaw_mu + math.pi) % (2 * math.pi) - math.pi
            yaw_std = max(float(dev.std()), math.radians(self.options.min_std_yaw_deg))
            xy = region.project(mu + std * rng.standard_normal((n, 2)))
            yaw = yaw_mu + yaw_std * rng.standard_normal(n)
            if full_turn:
                yaw = (yaw - self.yaw_lo) % (2 * math.pi) + self.yaw_lo
            else:
                yaw = np.clip(yaw, self.yaw_lo, self.yaw_hi)
        P_xy, P_yaw, P_key, P_round = (np.concatenate(a) for a in (all_xy, all_yaw, all_key, all_round))
        best = np.argsort(P_key, kind="stable")[:n]
        return make_candidates(
            task, obj, region, P_xy[best], P_yaw[best], self.name,
            extra={"round": P_round[best].tolist(), "cem_score": P_key[best].tolist()}, release=self.options.clearance,
        )
