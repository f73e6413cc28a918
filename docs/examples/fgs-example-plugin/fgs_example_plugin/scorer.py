"""The implementation (this is where heavy imports would go)."""

from __future__ import annotations

import numpy as np

from fgs_core.types import Score


class CenteredScorer:
    """A scorer: one Score per candidate, in order, with the term ``E_example_center``."""

    def __init__(self, weight: float = 1.0, max_distance: float = 0.5) -> None:
        self.weight = float(weight)
        self.max_distance = float(max_distance)

    def score(self, scene, task, candidates):
        if not candidates:
            return []
        obj = scene.object(task.object_id)
        ref = scene.object(task.reference_id) if task.reference_id else obj
        c = obj.centroid
        T = np.stack([cand.T for cand in candidates])  # (K,4,4)
        moved = T[:, :3, :3] @ c + T[:, :3, 3]  # (K,3) world-frame centroids after the move
        d = np.linalg.norm(moved[:, :2] - ref.centroid[:2], axis=1)
        out = []
        for dk in d:
            ok = bool(dk <= self.max_distance)
            out.append(Score(total=self.weight * float(dk), terms={"E_example_center": float(dk)}, feasible=ok, reason="" if ok else f"{dk:.2f} m from the reference"))
        return out
