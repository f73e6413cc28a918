"""The collision worlds of the scorers and the planner, built one way (python-fcl).

The meshes (``fgs_core.geometry.meshes.hull_mesh``, ``box_mesh``, ``column_mesh``) are numpy and
scipy; this module turns them and point sets into fcl objects: BVH meshes, convex hulls, axis
-aligned boxes, and ``ObstacleGroup``, static obstacles in one broad-phase manager. python-fcl
is imported on first use, never when this module is imported, and its absence is an
``ImportError`` naming the extra (``pip install forecast-gs[collision]``). World frame, metres.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

__all__ = ["fcl_module", "require_fcl", "transform", "bvh", "convex_from_points", "box_objects", "mesh_object", "ObstacleGroup"]

_FCL_MISSING = "collision checking needs python-fcl: pip install forecast-gs[collision]"


def fcl_module() -> Any:
    """The ``fcl`` module (python-fcl); an ImportError naming the extra when it is missing."""
    try:
        import fcl
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(_FCL_MISSING) from exc
    return fcl


def require_fcl() -> None:
    """Raise the ImportError of ``fcl_module`` when python-fcl is not installed, without
    importing it (a component checks this when it is built and imports fcl when it runs)."""
    import importlib.util

    if importlib.util.find_spec("fcl") is None:
        raise ImportError(_FCL_MISSING)


def transform(T: np.ndarray) -> Any:
    """An fcl.Transform of a 4x4 pose."""
    fcl = fcl_module()
    return fcl.Transform(np.ascontiguousarray(T[:3, :3]), np.ascontiguousarray(T[:3, 3]))


def bvh(v: np.ndarray, f: np.ndarray) -> Any:
    """An fcl BVH model of the triangle mesh (vertices (V,3), triangles (F,3))."""
    fcl = fcl_module()
    m = fcl.BVHModel()
    m.beginModel(len(v), len(f))
    m.addSubModel(np.ascontiguousarray(v, dtype=float), np.ascontiguousarray(f, dtype=np.int64))
    m.endModel()
    return m


def mesh_object(v: np.ndarray, f: np.ndarray) -> Any:
    """An fcl.CollisionObject of the mesh at the identity (set its pose with ``setTransform``)."""
    fcl = fcl_module()
    return fcl.CollisionObject(bvh(v, f), fcl.Transform())


def convex_from_points(points: np.ndarray) -> Any:
    """The convex hull of (N,3) points as an fcl.Convex (a small box for degenerate sets)."""
    import trimesh

    fcl = fcl_module()
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    try:
        if len(p) > 64:  # keep the hull's vertices only (qhull in C), then build the mesh from them
            from scipy.spatial import ConvexHull

            p = p[ConvexHull(p).vertices]
        hull = trimesh.convex.convex_hull(p)
        if len(hull.faces) >= 4 and hull.volume > 1e-9:
            faces = np.hstack([np.full((len(hull.faces), 1), 3), hull.faces]).ravel().astype(np.int64)
            return fcl.Convex(np.asarray(hull.vertices, dtype=float), len(hull.faces), faces)
    except Exception:  # qhull fails on flat or tiny sets
        pass
    ext = np.maximum(p.max(axis=0) - p.min(axis=0), 1e-3)
    return fcl.Box(*ext)


def box_objects(centres: np.ndarray, sizes: np.ndarray) -> list:
    """One axis-aligned fcl box (a CollisionObject) per centre (B,3) and full size (B,3)."""
    fcl = fcl_module()
    out = []
    for c, size in zip(np.asarray(centres, dtype=float), np.asarray(sizes, dtype=float)):
        T = np.array([[1, 0, 0, c[0]], [0, 1, 0, c[1]], [0, 0, 1, c[2]], [0, 0, 0, 1.0]])
        out.append(fcl.CollisionObject(fcl.Box(*size), transform(T)))
    return out


class ObstacleGroup:
    """Static obstacles in one fcl broad-phase manager (a dynamic AABB tree)."""

    def __init__(self, objects: Sequence[Any]) -> None:
        fcl = fcl_module()
        self.objects = list(objects)
        self.manager = fcl.DynamicAABBTreeCollisionManager()
        if self.objects:
            self.manager.registerObjects(self.objects)
            self.manager.setup()

    def hits(self, obj: Any) -> bool:
        """Whether the CollisionObject ``obj`` touches any obstacle."""
        if not self.objects:
            return False
        fcl = fcl_module()
        data = fcl.CollisionData()
        self.manager.collide(obj, data, fcl.defaultCollisionCallback)
        return bool(data.result.is_collision)
