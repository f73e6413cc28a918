"""``scorer=fcl``: collision and clearance of the moved object against the reconstructed
scene, with python-fcl.

Geometry comes from the representation's points only:

* the moved object: the convex hull of its points (with the unseen underside closed down to
  the table when it rests there), as an fcl BVH mesh; a *core* copy shrunk by ``tolerance``
  on every axis is what must not collide, so resting contact and reconstruction noise of a
  few millimetres are not collisions;
* every other object: the convex hull of its points, except objects that offer a container
  support (bowls, boxes), which are boxes hugging their points, one per vertical run of
  occupied ``voxel`` cells (``fgs_core.geometry.meshes.column_mesh``), so their inside stays free;
* the table: the half-space below ``scene.table_height``, and the surface the object is
  placed on (its support: a container's floor, a flat top such as a closed box's), both
  checked analytically; that container's collision geometry is its points more than
  ``floor_band`` (1.2 cm) above the floor, in cells of at least two points (its walls, without
  the depth noise of its floor), and a flat top's owner is the hull of its points more than
  ``floor_band`` below the top (its body: the forecast rests on the top, and the hull of the
  top's noisy points would stand above it).

Obstacles are built once per scene and the moved object once; each candidate only sets the
moved object's transform (one fcl transform per candidate, one fcl result for every call).
With ``broad_phase`` (the default), candidates whose bounding box (grown by ``clearance``)
overlaps no obstacle's box never reach fcl; without, fcl is asked for every candidate and
obstacle. A shape turned about z can reach up to (sqrt(2) - 1) * clearance beyond that grown
box, so in principle the two can differ in ``Phi_clearance``; on the paper tasks' scenes they
agree (``tests/plugins/fgs_scorers/test_broad_phase.py``). A finer broad phase (the moved
shapes' exact boxes against each box of a container) was measured and left out: it skipped a
fifth of the fcl calls, those fcl itself settles at its first bounding-volume test, and cost
more in numpy than it saved (``bench/bench_scoring.py``).

Terms (m): ``Phi_collision``, an estimate of the penetration depth (0 when the core is free;
else ``tolerance`` plus the largest further shrink of the object that still collides, tried
at 25/50/75 % of its size); ``Phi_clearance``, the missing free space around the object,
measured with the hull grown by clearance/2 and by clearance (collision tests are about six
times cheaper than fcl distance queries here): 0 when the hull grown by ``clearance`` is free,
clearance/2 when only the one grown by clearance/2 is, ``clearance`` otherwise; the floor of
the support it rests on is excluded. ``Phi_fcl`` = Phi_collision + w_clearance *
Phi_clearance, the total.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np

from fgs_core.config import component_options
from fgs_core.geometry.collision import bvh as _bvh
from fgs_core.geometry.collision import fcl_module, require_fcl
from fgs_core.geometry.meshes import column_mesh, hull_mesh
from fgs_core.geometry.placement import object_geometry, polygon_signed_distance
from fgs_core.types import Candidate, Scene, SupportSurface, TaskSpec
from fgs_scorers.base import BatchScorer
from fgs_scorers.common import TermTable, moved_geometry, target_support
from fgs_scorers.config import FclScorerConfig

if TYPE_CHECKING:  # python-fcl loads inside the functions that use it
    import fcl

__all__ = ["FclScorer"]


@dataclass
class _Obstacle:
    id: str
    obj: "fcl.CollisionObject"
    lo: np.ndarray
    hi: np.ndarray
    clearance_obj: "fcl.CollisionObject | None"  # None: excluded from clearance


@dataclass
class _World:
    key: tuple
    scene: Scene
    obstacles: list[_Obstacle]
    centroid: np.ndarray
    shells: list["fcl.CollisionObject"]  # core, then cores shrunk by 25/50/75 % of the size
    grown: list["fcl.CollisionObject"]  # hulls grown by clearance/2 and clearance
    shrink: list[float]  # how much smaller (m) each shell is than the object
    floor: SupportSurface | None  # the container floor the object rests on (analytic)
    floor_owner: str | None


class FclScorer(BatchScorer):
    """Collision (core penetration) and clearance of the moved object, python-fcl."""

    name = "fcl"

    def __init__(self, **options: Any) -> None:
        """``options``: the fields of ``fgs_scorers.config.FclScorerConfig``, declared there once."""
        o = self.options = component_options(FclScorerConfig, options, "scorer=fcl")
        require_fcl()  # scorer=fcl needs python-fcl (imported when it scores): an ImportError naming the extra
        if o.container_geometry not in ("voxels", "hull"):
            raise ValueError(f"scorer fcl: container_geometry must be voxels or hull, got {o.container_geometry!r}")
        self.last_stats: dict[str, int] = {}  # of the last call: candidates, fcl_calls
        self._world: _World | None = None

    # -- building (once per scene and moved object)
    def _build(self, scene: Scene, task: TaskSpec) -> _World:
        surf, owner = target_support(scene, task)
        key = (id(scene), task.object_id, owner, round(float(surf.height), 6))
        w = self._world
        if w is not None and w.key == key and w.scene is scene:
            return w
        fcl = fcl_module()
        obstacles: list[_Obstacle] = []
        for o in scene.objects:
            if o.id == task.object_id or len(o.points) == 0:
                continue
            pts = np.asarray(o.points, dtype=float)
            is_container = any(s.kind == "container" for s in o.supports)
            clear_obj = None
            if is_container and self.options.container_geometry == "voxels":
                if o.id == owner:  # its walls; the floor it rests on is checked analytically
                    v, f, _ = column_mesh(pts, self.options.voxel, min_z=surf.height + self.options.floor_band, min_points=2)
                    if len(v) == 0:
                        continue
                else:
                    v, f, _ = column_mesh(pts, self.options.voxel)
                geom = _bvh(v, f)
                clear_obj = fcl.CollisionObject(geom, fcl.Transform())
                lo, hi = v.min(axis=0), v.max(axis=0)
            else:
                if o.id == owner and surf.kind == "flat":  # its body below the top; the top it rests on is checked analytically
                    pts = pts[pts[:, 2] < surf.height - self.options.floor_band]
                    if len(pts) < 4:
                        continue
                v, f = hull_mesh(pts)
                geom = _bvh(v, f)
                if o.id != owner:
                    clear_obj = fcl.CollisionObject(_bvh(v, f), fcl.Transform())
                lo, hi = v.min(axis=0), v.max(axis=0)
            obstacles.append(_Obstacle(o.id, fcl.CollisionObject(geom, fcl.Transform()), lo, hi, clear_obj))
        mg = object_geometry(scene.object(task.object_id), scene.table_height)
        v, f = hull_mesh(mg.hull)  # at most 64 hull points: a light mesh
        c = mg.centroid
        half = np.maximum(np.abs(v - c).max(axis=0), 1e-4)
        size = float(half.max())
        shells, shrink = [], []
        for extra in (0.0, 0.25, 0.5, 0.75):
            d = self.options.tolerance + extra * size
            scale = np.maximum(half - d, 0.1 * half) / half
            shells.append(fcl.CollisionObject(_bvh(c + (v - c) * scale, f), fcl.Transform()))
            shrink.append(d)
        grown = []
        for g in (0.5 * self.options.clearance, self.options.clearance):
            scale = (half + g) / half
            grown.append(fcl.CollisionObject(_bvh(c + (v - c) * scale, f), fcl.Transform()))
        # the surface the object rests on, checked analytically: a container's floor (voxel walls
        # above it) or a flat top (the body below it): a hull of noisy top points would stand
        # above the surface and reject every placement resting on it
        analytic = owner is not None and (surf.kind == "flat" or self.options.container_geometry == "voxels")
        w = _World(key, scene, obstacles, c, shells, grown, shrink, surf if analytic else None, owner)
        self._world = w
        return w

    # -- scoring
    def score_table(self, scene: Scene, task: TaskSpec, candidates: Sequence[Candidate]) -> TermTable:
        k = len(candidates)
        world = self._build(scene, task)
        fcl = fcl_module()
        g = moved_geometry(scene, task, candidates)
        lo = g.hull.min(axis=1)  # (K,3) boxes of the moved full hull
        hi = g.hull.max(axis=1)
        depth = np.zeros(k)
        hit_id: list[str] = [""] * k
        # the table: analytic, the core's bottom below the table top
        table_pen = np.maximum(scene.table_height - (g.bottom + self.options.tolerance), 0.0)
        depth = np.maximum(depth, table_pen)
        for i in np.flatnonzero(table_pen > 0):
            hit_id[i] = "table"
        if world.floor is not None:  # the floor of the container it rests on, analytic too
            over = polygon_signed_distance(world.floor.polygon, g.centroid[:, :2]) <= 0
            floor_pen = np.where(over, np.maximum(world.floor.height - (g.bottom + self.options.tolerance), 0.0), 0.0)
            for i in np.flatnonzero(floor_pen > depth):
                hit_id[i] = f"{world.floor_owner} (floor)"
            depth = np.maximum(depth, floor_pen)
        clear_pen = np.zeros(k)
        creq = fcl.CollisionRequest()
        res = fcl.CollisionResult()  # one result for every call: only the number of contacts is read
        calls = 0

        def touches(a, b) -> bool:
            nonlocal calls
            calls += 1
            n = fcl.collide(a, b, creq, res)
            if res.contacts:
                res.contacts.clear()
            return n > 0

        m = self.options.clearance
        core = world.shells[0]
        tfs: dict[int, Any] = {}  # candidate -> its fcl transform, made once
        for ob in world.obstacles:
            near = np.all(lo <= ob.hi + m, axis=1) & np.all(hi >= ob.lo - m, axis=1) if self.options.broad_phase else np.ones(k, bool)
            for i in np.flatnonzero(near).tolist():
                tf = tfs.get(i)
                if tf is None:
                    T = g.T[i]
                    tf = tfs[i] = fcl.Transform(T[:3, :3], T[:3, 3])
                core.setTransform(tf)
                if touches(core, ob.obj):
                    d = world.shrink[0]
                    for shell, s in zip(world.shells[1:], world.shrink[1:]):
                        shell.setTransform(tf)
                        if touches(shell, ob.obj):
                            d = s
                        else:
                            break
                    if d > depth[i]:
                        depth[i] = d
                        hit_id[i] = ob.id
                    clear_pen[i] = m
                    continue
                if ob.clearance_obj is not None and m > 0 and clear_pen[i] < m:
                    big = world.grown[1]
                    big.setTransform(tf)
                    if touches(big, ob.clearance_obj):
                        small = world.grown[0]
                        small.setTransform(tf)
                        hit = touches(small, ob.clearance_obj)
                        clear_pen[i] = max(clear_pen[i], m if hit else 0.5 * m)
        clear_pen = np.where(depth > 0, m, clear_pen)
        self.last_stats = {"candidates": k, "fcl_calls": calls}
        total = depth + self.options.w_clearance * clear_pen
        table = TermTable.of(total, {"Phi_fcl": total, "Phi_collision": depth, "Phi_clearance": clear_pen})
        table.reject_above(depth, self.options.reject_above, lambda i: f"collision with {hit_id[i]} (~{depth[i] * 100:.1f} cm deep)")
        return table
