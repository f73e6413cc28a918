"""``scorer=composite``: the paper's E + lambda * Phi over a list of sub-scorers."""

from __future__ import annotations

import importlib
from typing import Any, Mapping, Sequence

import numpy as np

from fgs_core.config import component_options
from fgs_core.errors import ConfigError
from fgs_core.types import Candidate, Scene, Score, TaskSpec
from fgs_scorers.base import BatchScorer
from fgs_scorers.common import TermTable
from fgs_scorers.config import CompositeScorerConfig

__all__ = ["CompositeScorer", "build_scorer", "LOCAL_SCORERS"]

# Scorers of this package by name (import path of the class); other names are looked up in
# the plugin registry, so a third-party scorer can be a sub-scorer too.
LOCAL_SCORERS = {
    "constraints": "fgs_scorers.constraints.ConstraintsScorer",
    "workspace": "fgs_scorers.workspace.WorkspaceScorer",
    "support": "fgs_scorers.support.SupportScorer",
    "fcl": "fgs_scorers.collision.FclScorer",
    "pybullet": "fgs_scorers.physics.PyBulletScorer",
}


def _import(path: str):
    module, _, attr = path.rpartition(".")
    return getattr(importlib.import_module(module), attr)


def _is_scorer_name(name: str) -> bool:
    if name in LOCAL_SCORERS:
        return True
    try:
        from fgs_core.registry import get_plugin_system

        return ("scorer", name) in get_plugin_system().registry
    except Exception:  # pragma: no cover - plugin discovery failed: be strict
        return False


def build_scorer(spec: Any, options: Mapping[str, Any] | None = None):
    """A scorer from a name (``"fcl"``), a config mapping with ``_target_``, or an object that
    already has ``score``. ``options`` are keyword arguments for a named scorer."""
    if hasattr(spec, "score"):
        return spec
    opts = dict(options or {})
    if isinstance(spec, Mapping):
        cfg = dict(spec)
        target = cfg.pop("_target_", None)
        if not target:
            raise ConfigError(f"scorer.scorers: a sub-scorer config needs _target_, got keys {sorted(cfg)}")
        cfg.update(opts)
        return _import(str(target))(**cfg)
    if not isinstance(spec, str):
        raise ConfigError(f"scorer.scorers: entries are scorer names or configs, got {spec!r}")
    if spec == "composite":
        raise ConfigError("scorer.scorers: a composite cannot contain 'composite'")
    if spec in LOCAL_SCORERS:
        return _import(LOCAL_SCORERS[spec])(**opts)
    from fgs_core.registry import get_plugin_system

    info = get_plugin_system().registry.get("scorer", spec)  # ConfigError listing the names
    import dataclasses

    fields = {f.name: getattr(info.config_class(), f.name) for f in dataclasses.fields(info.config_class) if f.name != "_target_"}
    fields.update(opts)
    return _import(info.target)(**fields)


class CompositeScorer(BatchScorer):
    """total = sum_j weight_j * total_j over the sub-scorers, where the constraints scorer's
    total is E and every other one's is a Phi term, so with ``weights`` = {constraints: 1,
    others: w_j} the total is E + lam * sum_j w_j Phi_j.

    ``scorers``: names (``constraints``, ``workspace``, ``fcl``, ``support``, ``pybullet`` or
    any registered scorer) or configs with ``_target_``; ``options``: name -> keyword arguments
    for a named sub-scorer; ``weights``: name -> w_j (default 1); ``lam``: lambda, the weight of
    every sub-scorer but ``constraints``; ``reject``: term name -> threshold, candidates whose
    term exceeds it are infeasible (on top of each sub-scorer's own ``reject_above``).

    Terms: every sub-scorer's terms, ``E`` and ``Phi`` (the lambda-weighted feasibility sum).
    Rejected candidates keep their total and the reasons of every filter that fired.
    """

    name = "composite"

    def __init__(self, **options: Any) -> None:
        """``options``: the fields of ``fgs_scorers.config.CompositeScorerConfig``, declared there once."""
        opt = self.options = component_options(CompositeScorerConfig, options, "scorer=composite")
        scorers, weights, lam, reject, options = opt.scorers, opt.weights, opt.lam, opt.reject, opt.options
        if not scorers:
            raise ConfigError("scorer.scorers: the composite needs at least one sub-scorer")
        options = {str(k): dict(v or {}) for k, v in dict(options or {}).items()}
        self.parts: list[tuple[str, Any]] = []
        for spec in scorers:
            sub = build_scorer(spec, options.get(spec) if isinstance(spec, str) else None)
            name = spec if isinstance(spec, str) else getattr(sub, "name", type(sub).__name__)
            self.parts.append((name, sub))
        names = [n for n, _ in self.parts]
        self.weights = {str(k): float(v) for k, v in dict(weights or {}).items()}
        # A weight or options for a known scorer that is not in the list is ignored (so
        # `scorer.scorers=[constraints,fcl]` keeps working with the default weights); a name
        # that is no scorer at all is a typo.
        for field_name, keys in (("weights", self.weights), ("options", options)):
            unknown = [k for k in keys if k not in names and not _is_scorer_name(k)]
            if unknown:
                raise ConfigError(f"scorer.{field_name}: {unknown} name no scorer; sub-scorers are {names}")
        self.lam = float(lam)
        self.reject = {str(k): float(v) for k, v in dict(reject or {}).items()}

    def weight(self, name: str) -> float:
        w = self.weights.get(name, 1.0)
        return w if name == "constraints" else self.lam * w

    def score_table(self, scene: Scene, task: TaskSpec, candidates: Sequence[Candidate]) -> TermTable:
        k = len(candidates)
        out = TermTable.empty(k)
        e_total = np.zeros(k)
        phi_total = np.zeros(k)
        for name, sub in self.parts:
            t = sub.score_table(scene, task, candidates) if hasattr(sub, "score_table") else _table_of(sub.score(scene, task, candidates), k, name)
            w = self.weight(name)
            if name == "constraints":
                e_total = e_total + w * t.total
            else:
                phi_total = phi_total + w * t.total
            for n, v in t.terms.items():
                out.terms[n] = v
            bad = ~np.asarray(t.feasible, dtype=bool)
            out.reject(bad, lambda i, t=t, name=name: t.reasons[i] or f"rejected by {name}")
        out.terms["E"] = e_total
        out.terms["Phi"] = phi_total
        out.total = e_total + phi_total
        for term, thr in self.reject.items():
            if term not in out.terms:
                raise ConfigError(f"scorer.reject: no term {term!r}; terms are {sorted(out.terms)}")
            v = out.terms[term]
            out.reject(v > thr, lambda i, v=v, term=term, thr=thr: f"{term}={v[i]:.3g} > {thr:g}")
        return out


def _table_of(scores: list[Score], k: int, name: str) -> TermTable:
    if len(scores) != k:
        raise RuntimeError(f"sub-scorer {name!r} returned {len(scores)} scores for {k} candidates")
    names = sorted({n for s in scores for n in s.terms})
    return TermTable(
        total=np.array([s.total for s in scores], dtype=float),
        terms={n: np.array([s.terms.get(n, 0.0) for s in scores], dtype=float) for n in names},
        feasible=np.array([s.feasible for s in scores], dtype=bool),
        reasons=[s.reason for s in scores],
    )
