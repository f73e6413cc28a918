"""Keypoint proposal, constraint compilation and subgoal optimisation of the ReKep-style baseline.

Frames: world (z up, metres). The decision variable is the moved object's pose change: its
centroid goes to ``(x, y, z)`` and it turns by ``yaw`` about the vertical axis through its
centroid; with a rigid grasp this is the end effector's subgoal too.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from fgs_core.config import component_options
from fgs_core.types import Candidate, Scene, SceneObject, Score, TaskSpec
from fgs_rekep.config import ReKepSubgoalConfig

KEYPOINT_SEED = 0  # keypoints are a function of the scene alone, so scorer and sampler agree


def propose_keypoints(obj: SceneObject, k: int, feature_weight: float) -> np.ndarray:
    """``k`` keypoints (k,3) on ``obj``: k-means over position and colour, each centre snapped to
    its nearest observed point (as ReKep snaps cluster centres to pixels inside the mask)."""
    from scipy.cluster.vq import kmeans2

    pts = np.asarray(obj.points, dtype=float)
    if len(pts) <= k:
        return pts.copy()
    data = np.concatenate([pts, feature_weight * np.asarray(obj.colors, dtype=float)], axis=1)
    centres, _ = kmeans2(data, k, seed=np.random.default_rng(KEYPOINT_SEED), minit="++")
    idx = np.argmin(((data[None, :, :] - centres[:, None, :]) ** 2).sum(-1), axis=1)
    return pts[np.unique(idx)]


@dataclass(frozen=True)
class KeypointConstraint:
    """One compiled constraint: a named cost over the moved object's keypoints (data, not code).

    ``kind`` is one of ``xy_within`` (object keypoint mean within ``radius`` of ``anchor``),
    ``z_at`` (lowest object keypoint at height ``height``), ``xy_band`` (horizontal distance to
    ``anchor`` in [lo, hi]), ``direction`` (offset from ``anchor`` along ``axis`` at least
    ``margin``), ``xy_outside`` (at least ``radius`` from ``anchor``).
    """

    kind: str
    params: dict = field(default_factory=dict)
    weight: float = 1.0


def _direction_axis(kind: str) -> np.ndarray:
    # robot base frame: x forward (away from the base), y left; "in front of" is nearer the base.
    return {"left_of": np.array([0.0, 1.0]), "right_of": np.array([0.0, -1.0]), "in_front_of": np.array([-1.0, 0.0]), "behind": np.array([1.0, 0.0])}[kind]


def compile_constraints(task: TaskSpec, scene: Scene, obj_kp: np.ndarray, ref_kps: dict[str, np.ndarray]) -> list[KeypointConstraint]:
    """Compile the grounded relations into keypoint costs."""
    out: list[KeypointConstraint] = []
    lift = float(obj_kp[:, 2].min() - scene.table_height)  # keypoint height above the table now
    for rel in task.relations:
        kp = ref_kps.get(rel.reference) if rel.reference else None
        w = float(rel.weight)
        if kp is None:
            continue
        anchor = kp[:, :2].mean(axis=0)
        spread = float(np.linalg.norm(kp[:, :2] - anchor, axis=1).max()) if len(kp) > 1 else 0.05
        if rel.kind == "inside":
            out.append(KeypointConstraint("xy_within", {"anchor": anchor, "radius": 0.5 * spread}, w))
            out.append(KeypointConstraint("z_at", {"height": float(kp[:, 2].min()) + lift}, w))
        elif rel.kind == "on":
            out.append(KeypointConstraint("xy_within", {"anchor": anchor, "radius": 0.6 * spread}, w))
            out.append(KeypointConstraint("z_at", {"height": float(kp[:, 2].max()) + lift}, w))
        elif rel.kind in ("near", "next_to"):
            out.append(KeypointConstraint("xy_band", {"anchor": anchor, "lo": spread + 0.03, "hi": spread + 0.12}, w))
        elif rel.kind in ("left_of", "right_of", "in_front_of", "behind"):
            out.append(KeypointConstraint("direction", {"anchor": anchor, "axis": _direction_axis(rel.kind), "margin": spread + 0.06}, w))
            out.append(KeypointConstraint("xy_band", {"anchor": anchor, "lo": 0.0, "hi": spread + 0.25}, w))
        elif rel.kind == "away_from":
            out.append(KeypointConstraint("xy_outside", {"anchor": anchor, "radius": spread + 0.2}, w))
        # upright / aligned_with: not expressible with position keypoints of a yaw-only subgoal.
    return out


def _constraint_cost(c: KeypointConstraint, kp: np.ndarray) -> float:
    p = c.params
    mean = kp[:, :2].mean(axis=0)
    if c.kind == "xy_within":
        return max(0.0, float(np.linalg.norm(mean - p["anchor"])) - p["radius"])
    if c.kind == "z_at":
        return abs(float(kp[:, 2].min()) - p["height"])
    if c.kind == "xy_band":
        d = float(np.linalg.norm(mean - p["anchor"]))
        return max(0.0, p["lo"] - d) + max(0.0, d - p["hi"])
    if c.kind == "direction":
        return max(0.0, p["margin"] - float((mean - p["anchor"]) @ p["axis"]))
    if c.kind == "xy_outside":
        return max(0.0, p["radius"] - float(np.linalg.norm(mean - p["anchor"])))
    raise ValueError(f"unknown keypoint constraint {c.kind!r}")


def _pose(obj_centroid: np.ndarray, v: np.ndarray) -> np.ndarray:
    x, y, z, yaw = v
    c, s = np.cos(yaw), np.sin(yaw)
    T = np.eye(4)
    T[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    T[:3, 3] = np.array([x, y, z]) - T[:3, :3] @ obj_centroid
    return T


class _Problem:
    """The subgoal problem of one (scene, task): keypoints, compiled costs, collision tree."""

    def __init__(self, scene: Scene, task: TaskSpec, cfg: ReKepSubgoalConfig) -> None:
        from scipy.spatial import cKDTree

        self.obj = scene.object(task.object_id)
        self.centroid = self.obj.centroid
        self.obj_kp = propose_keypoints(self.obj, cfg.object_keypoints, cfg.feature_weight)
        ref_kps = {r: propose_keypoints(scene.object(r), cfg.reference_keypoints, cfg.feature_weight) for r in task.reference_ids}
        self.constraints = compile_constraints(task, scene, self.obj_kp, ref_kps)
        others = [o.points for o in scene.objects if o.id != task.object_id]
        self.tree = cKDTree(np.concatenate(others)) if others else None
        step = max(1, len(self.obj.points) // 64)
        self.body = np.asarray(self.obj.points, dtype=float)[::step]
        self.cfg = cfg
        self.table = scene.table_height
        self.anchor = np.mean([k[:, :2].mean(axis=0) for k in ref_kps.values()], axis=0) if ref_kps else self.centroid[:2]

    def cost(self, v: np.ndarray) -> float:
        T = _pose(self.centroid, v)
        kp = self.obj_kp @ T[:3, :3].T + T[:3, 3]
        total = sum(c.weight * _constraint_cost(c, kp) for c in self.constraints)
        if self.tree is not None and self.cfg.collision_weight:
            body = self.body @ T[:3, :3].T + T[:3, 3]
            d, _ = self.tree.query(body, distance_upper_bound=self.cfg.clearance)
            total += self.cfg.collision_weight * float(np.sum(np.clip(self.cfg.clearance - d[np.isfinite(d)], 0, None)))
        r = float(np.linalg.norm(np.asarray(v[:2]) - np.asarray(self.cfg.base_xy)))
        total += self.cfg.reach_weight * (max(0.0, r - self.cfg.reach_radius) + max(0.0, 0.25 - r))
        total += self.cfg.collision_weight * max(0.0, self.table - float(kp[:, 2].min()))
        return float(total)

    def bounds(self) -> list[tuple[float, float]]:
        r = self.cfg.search_radius
        ax, ay = self.anchor
        z0 = self.centroid[2]
        return [(ax - r, ax + r), (ay - r, ay + r), (z0 - 0.05, z0 + 0.25), (-np.pi, np.pi)]


class ReKepSubgoalSampler:
    """Solves the keypoint subgoal ``n`` times from different global-stage seeds (``n = 1`` is
    the baseline: one subgoal, no candidate set)."""

    def __init__(self, **options: Any) -> None:
        """``options``: the fields of ``fgs_rekep.config.ReKepSubgoalConfig``, declared there once."""
        opt = self.options = component_options(ReKepSubgoalConfig, options, "sampler=rekep")
        self.local_method = str(opt.local_method)

    def sample(self, scene: Scene, task: TaskSpec, n: int, rng: np.random.Generator) -> list[Candidate]:
        from scipy.optimize import dual_annealing, minimize

        problem = _Problem(scene, task, self.options)
        bounds = problem.bounds()
        out = []
        for k in range(n):
            seed = int(rng.integers(0, 2**31 - 1))
            g = dual_annealing(problem.cost, bounds=bounds, maxiter=self.options.global_iterations, seed=seed, no_local_search=True)
            loc = minimize(problem.cost, g.x, method=self.local_method, bounds=bounds)
            best = loc.x if loc.fun <= g.fun else g.x
            cost = problem.cost(best)
            out.append(Candidate(task.object_id, _pose(problem.centroid, best), {"sampler": "rekep", "restart": k, "keypoint_cost": cost,
                                                                              "constraints": [c.kind for c in problem.constraints]}))
        return out


class ReKepCostScorer:
    """The keypoint cost of each candidate as its score; every candidate stays feasible."""

    def __init__(self, **solver_options: Any) -> None:
        self.solver = ReKepSubgoalSampler(**solver_options)

    def score(self, scene: Scene, task: TaskSpec, candidates: Sequence[Candidate]) -> list[Score]:
        if not candidates:
            return []
        problem = _Problem(scene, task, self.solver.options)
        out = []
        for cand in candidates:
            T = np.asarray(cand.T)
            c_new = T[:3, :3] @ problem.centroid + T[:3, 3]
            yaw = float(np.arctan2(T[1, 0], T[0, 0]))
            cost = problem.cost(np.array([*c_new, yaw]))
            out.append(Score(total=cost, terms={"E_rekep_keypoints": cost}, feasible=True))
        return out
