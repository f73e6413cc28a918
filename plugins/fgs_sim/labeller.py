"""``labeller=sim``: names instances from the simulator's truth, with confusion noise.

A stand-in, like ``features=sim_detector``: it stands for a vision-language model (CLIP on
crops, a prompted detector) naming what ``detector=geometric`` segmented, so that benchmark
runs on ``env=sim_nomask`` measure the system's own segmentation and not the names. It reads
the env's true masks (``SimEnv.true_instance_masks``), so it refuses any other env.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from fgs_core.config import component_options
from fgs_core.errors import ConfigError
from fgs_core.types import ObjectInstance, Observation
from fgs_sim.config import SimLabellerConfig

__all__ = ["SimLabeller"]


class SimLabeller:
    """See ``fgs_sim.config.SimLabellerConfig`` for the options."""

    def __init__(self, **options: Any) -> None:
        """``options``: the fields of ``fgs_sim.config.SimLabellerConfig``, declared there once."""
        opt = self.options = component_options(SimLabellerConfig, options, "labeller=sim")
        if not 0.0 < opt.min_share <= 1.0:
            raise ConfigError(f"labeller.min_share must be in (0, 1], got {opt.min_share}")
        if not 0.0 <= opt.wrong_label_prob <= 1.0:
            raise ConfigError(f"labeller.wrong_label_prob must be in [0, 1], got {opt.wrong_label_prob}")
        lo, hi = float(opt.confidence_range[0]), float(opt.confidence_range[-1])
        if not 0.0 <= lo <= hi <= 1.0:
            raise ConfigError(f"labeller.confidence_range must be [lo, hi] within [0, 1], got {list(opt.confidence_range)}")
        self.confidence_range = (lo, hi)
        self._env: Any = None

    def bind_env(self, env: Any) -> None:
        """Keep the env whose true masks name the instances (``fgs_core.interfaces.EnvBound``)."""
        if not callable(getattr(env, "true_instance_masks", None)):
            raise ConfigError(
                f"labeller=sim names instances from the simulator's true masks, but env {type(env).__name__} has none; "
                "use it with env=sim (or env=sim_nomask), or choose another labeller (labeller=clip, labeller=null)"
            )
        self._env = env

    def label(self, obs: Observation, instances: Sequence[ObjectInstance], vocabulary: Sequence[str]) -> list[dict[str, float]]:
        """One {label: score} per instance (empty: no object covers ``min_share`` of it)."""
        if self._env is None:
            raise ConfigError("labeller=sim was not bound to an env; the pipeline binds it when the components are built")
        truth = self._env.true_instance_masks(obs)
        label_of = {name: lab for frame in truth for name, (lab, _) in frame.items()}
        labels = sorted(set(label_of.values()))
        trial = int((obs.metadata or {}).get("seed") or 0)
        rng = np.random.default_rng([self.options.seed, trial, 11])
        out: list[dict[str, float]] = []
        for inst in instances:
            counts: dict[str, int] = {}
            total = 0
            for fi, mask in enumerate(inst.masks):
                if mask is None or fi >= len(truth):
                    continue
                m = np.asarray(mask, dtype=bool)
                total += int(m.sum())
                for name, (_, tm) in truth[fi].items():
                    k = int(np.count_nonzero(m & tm))
                    if k:
                        counts[name] = counts.get(name, 0) + k
            # draw the noise for every instance, named or not, so one instance's fate does not
            # shift the draws of the next
            wrong, pick, conf = rng.random(), rng.random(), rng.uniform(*self.confidence_range)
            if not counts or total == 0:
                out.append({})
                continue
            name = max(counts, key=counts.get)
            share = counts[name] / total
            if share < self.options.min_share:
                out.append({})
                continue
            label = label_of[name]
            others = [lab for lab in labels if lab != label]
            if others and wrong < self.options.wrong_label_prob:
                label = others[int(pick * len(others))]
            out.append({label: float(share * conf)})
        return out
