"""``scorer=workspace``: Phi_workspace, how far (m) a candidate leaves the robot's workspace."""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from fgs_core.config import component_options
from fgs_core.types import Candidate, Scene, TaskSpec
from fgs_scorers.base import BatchScorer
from fgs_scorers.common import TermTable, moved_geometry
from fgs_scorers.config import WorkspaceScorerConfig

__all__ = ["WorkspaceScorer"]


class WorkspaceScorer(BatchScorer):
    """Phi_workspace (m) = the largest distance a footprint point lies outside the scene's
    workspace box in x,y, plus how far the object's top rises above the box and its bottom
    sinks below it, plus the reach violation: the horizontal distance r of the centroid from
    the robot base ``base_xyz`` beyond [min_reach, max_reach].

    Terms: ``Phi_workspace`` (the total), ``workspace_outside_m``, ``workspace_reach_m``.
    Candidates with Phi_workspace > ``reject_above`` (m) are infeasible (None: never).
    """

    name = "workspace"

    def __init__(self, **options: Any) -> None:
        """``options``: the fields of ``fgs_scorers.config.WorkspaceScorerConfig``, declared there once."""
        o = self.options = component_options(WorkspaceScorerConfig, options, "scorer=workspace")
        self.base = np.asarray(o.base_xyz, dtype=float).reshape(3)
        if not 0 <= self.options.min_reach < self.options.max_reach:
            raise ValueError(f"scorer workspace: need 0 <= min_reach < max_reach, got {o.min_reach}, {o.max_reach}")

    def score_table(self, scene: Scene, task: TaskSpec, candidates: Sequence[Candidate]) -> TermTable:
        g = moved_geometry(scene, task, candidates)
        lo = np.asarray(scene.workspace.lower, dtype=float) + self.options.margin
        hi = np.asarray(scene.workspace.upper, dtype=float) - self.options.margin
        xy = g.footprint[..., :2]
        out_xy = np.maximum(lo[:2] - xy, 0.0) + np.maximum(xy - hi[:2], 0.0)  # (K,F,2)
        outside = np.linalg.norm(out_xy, axis=2).max(axis=1)
        outside = outside + np.maximum(g.top - hi[2], 0.0) + np.maximum(lo[2] - g.bottom, 0.0)
        r = np.linalg.norm(g.centroid[:, :2] - self.base[:2], axis=1)
        reach = np.maximum(r - self.options.max_reach, 0.0) + np.maximum(self.options.min_reach - r, 0.0)
        total = outside + reach
        table = TermTable.of(total, {"Phi_workspace": total, "workspace_outside_m": outside, "workspace_reach_m": reach})
        table.reject_above(
            total, self.options.reject_above,
            lambda i: f"outside the workspace by {total[i] * 100:.1f} cm"
            + (f" (reach {r[i]:.2f} m not in [{self.options.min_reach:g}, {self.options.max_reach:g}])" if reach[i] > 0 else ""),
        )
        return table
