"""``scorer=pybullet``: a physics check of each candidate in a copy of the reconstructed scene.

A private PyBullet (DIRECT) world is built once per scene from the *reconstructed* points
only, never from a simulator's ground truth (and never in the simulator's own physics client): the table as a box whose top is
``scene.table_height``, every other object as a static body (the convex hull of its points,
or for objects that offer a container support boxes hugging their points, one per vertical
run of occupied ``voxel`` cells), and the moved object as a dynamic convex hull of its points of mass ``mass``.
For each candidate the moved object is created afresh at the candidate pose at rest (so no
contact cache carries over and the result does not depend on the candidates before it), the world steps for
``settle_s`` seconds (or until it is at rest, checked every 8 steps after 50 ms, or until it
has moved twice ``reject_above`` + 1 cm, when it is rejected anyway and the term is a lower
bound), and the term is how far it moved (``rolling_friction``, also used as
spinning friction, stops a round object's hull from rolling off its facets forever):

    Phi_physics = |dxy| + [|dz| - 0.01]+ + r * angle(dR)     (metres)

with dxy, dz the centroid's displacement, dR its rotation and r its horizontal radius (a
small vertical settle of up to 1 cm, the release height, is free). Terms: ``Phi_physics``,
``physics_shift_m``, ``physics_turn_rad``. Candidates that move more than ``reject_above``
(m) are infeasible.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from fgs_core.config import component_options
from fgs_core.geometry.meshes import hull_mesh
from fgs_core.geometry.placement import object_geometry
from fgs_core.geometry.points import column_boxes
from fgs_core.types import Candidate, Scene, TaskSpec
from fgs_scorers.base import BatchScorer
from fgs_scorers.common import TermTable, moved_geometry
from fgs_scorers.config import PyBulletScorerConfig

__all__ = ["PyBulletScorer"]

_MAX_COMPOUND = 16  # children a PyBullet compound shape keeps


def _pybullet():
    from fgs_core.extras import import_quietly

    return import_quietly("pybullet", "scorer=pybullet needs pybullet: pip install forecast-gs[sim]")


class PyBulletScorer(BatchScorer):
    """Displacement while settling at the candidate pose, in a private PyBullet world."""

    name = "pybullet"

    def __init__(self, **options: Any) -> None:
        """``options``: the fields of ``fgs_scorers.config.PyBulletScorerConfig``, declared there once."""
        self.options = component_options(PyBulletScorerConfig, options, "scorer=pybullet")
        # settle_s > 0 and timestep > 0: the options' domains (fgs_scorers.config)
        self._cid: int | None = None
        self._key = None
        self._body: int | None = None
        self._scene_ref = None

    def close(self) -> None:
        """Disconnect the private physics world."""
        if self._cid is not None:
            try:
                _pybullet().disconnect(physicsClientId=self._cid)
            except Exception:  # pragma: no cover - already gone at interpreter exit
                pass
            self._cid = None

    def __del__(self) -> None:  # pragma: no cover - best effort
        self.close()

    def _build(self, scene: Scene, task: TaskSpec) -> None:
        key = (id(scene), task.object_id)
        if self._cid is not None and self._key == key and self._scene_ref is scene:
            return
        p = _pybullet()
        self.close()
        cid = p.connect(p.DIRECT)
        self._cid, self._key, self._scene_ref = cid, key, scene
        p.setGravity(0, 0, -9.81, physicsClientId=cid)
        p.setTimeStep(self.options.timestep, physicsClientId=cid)
        p.setPhysicsEngineParameter(
            numSolverIterations=self.options.solver_iterations, deterministicOverlappingPairs=1, physicsClientId=cid
        )
        table = p.createCollisionShape(p.GEOM_BOX, halfExtents=[2.0, 2.0, 0.05], physicsClientId=cid)
        tb = p.createMultiBody(0, table, basePosition=[0, 0, scene.table_height - 0.05], physicsClientId=cid)
        p.changeDynamics(tb, -1, lateralFriction=self.options.friction, physicsClientId=cid)
        for o in scene.objects:
            if o.id == task.object_id or len(o.points) < 4:
                continue
            pts = np.asarray(o.points, dtype=float)
            if any(s.kind == "container" for s in o.supports):
                centers, halves = column_boxes(pts, self.options.voxel)  # sorted by cell: chunks stay local
                shapes = []
                for j in range(0, len(centers), _MAX_COMPOUND):  # PyBullet caps a compound at 16
                    sl = slice(j, j + _MAX_COMPOUND)
                    shapes.append(
                        p.createCollisionShapeArray(
                            [p.GEOM_BOX] * len(centers[sl]), halfExtents=halves[sl].tolist(),
                            collisionFramePositions=centers[sl].tolist(), physicsClientId=cid,
                        )
                    )
            else:
                v, _ = hull_mesh(pts)
                shapes = [p.createCollisionShape(p.GEOM_MESH, vertices=v.tolist(), physicsClientId=cid)]
            for shape in shapes:
                b = p.createMultiBody(0, shape, physicsClientId=cid)
                p.changeDynamics(b, -1, lateralFriction=self.options.friction, physicsClientId=cid)
        g = object_geometry(scene.object(task.object_id), scene.table_height)
        v, _ = hull_mesh(object_geometry(scene.object(task.object_id), scene.table_height, max_vertices=32).hull)
        shape = p.createCollisionShape(p.GEOM_MESH, vertices=(v - g.centroid).tolist(), physicsClientId=cid)
        self._shape = shape
        self._body = None

    def _spawn(self, pos, quat) -> int:
        """A fresh dynamic body for the moved object at ``pos``/``quat`` (x, y, z, w): a new body
        each time, so no contact cache or solver warm start carries over between candidates."""
        p = _pybullet()
        cid = self._cid
        if self._body is not None:
            p.removeBody(self._body, physicsClientId=cid)
        body = p.createMultiBody(self.options.mass, self._shape, basePosition=list(pos), baseOrientation=list(quat), physicsClientId=cid)
        p.changeDynamics(
            body, -1, lateralFriction=self.options.friction, rollingFriction=self.options.rolling_friction,
            spinningFriction=self.options.rolling_friction, physicsClientId=cid,
        )
        self._body = body
        return body

    def score_table(self, scene: Scene, task: TaskSpec, candidates: Sequence[Candidate]) -> TermTable:
        from scipy.spatial.transform import Rotation

        p = _pybullet()
        self._build(scene, task)
        cid = self._cid
        g = moved_geometry(scene, task, candidates)
        steps = max(1, int(round(self.options.settle_s / self.options.timestep)))
        k = len(candidates)
        shift = np.zeros(k)
        turn = np.zeros(k)
        dz = np.zeros(k)
        # PyBullet's base frame of a mesh body is where its vertices were given: the centroid.
        abort = None if self.options.reject_above is None else 2.0 * self.options.reject_above + 0.01
        quats = Rotation.from_matrix(g.T[:, :3, :3]).as_quat()  # x, y, z, w (PyBullet's order)
        for i in range(k):
            pos0 = g.centroid[i]
            body = self._spawn(pos0.tolist(), quats[i].tolist())
            for j in range(steps):
                p.stepSimulation(physicsClientId=cid)
                if j % 8 == 7:
                    lin, ang = p.getBaseVelocity(body, physicsClientId=cid)
                    if (j + 1) * self.options.timestep >= 0.05 and max(map(abs, lin)) < 2e-3 and max(map(abs, ang)) < 2e-2:
                        break  # at rest
                    if abort is not None:
                        pos, _ = p.getBasePositionAndOrientation(body, physicsClientId=cid)
                        if np.linalg.norm(np.asarray(pos) - pos0) > abort:
                            break  # already rejected: its displacement so far is the term
            pos1, q1 = p.getBasePositionAndOrientation(body, physicsClientId=cid)
            d = np.asarray(pos1) - pos0
            shift[i] = float(np.hypot(d[0], d[1]))
            dz[i] = abs(float(d[2]))
            dq = Rotation.from_quat(q1) * Rotation.from_quat(quats[i]).inv()
            turn[i] = float(np.linalg.norm(dq.as_rotvec()))
        total = shift + np.maximum(dz - 0.01, 0.0) + g.obj.radius * turn
        table = TermTable.of(total, {"Phi_physics": total, "physics_shift_m": shift, "physics_turn_rad": turn})
        table.reject_above(
            total, self.options.reject_above,
            lambda i: f"unstable in physics: moved {shift[i] * 100:.1f} cm, turned {np.degrees(turn[i]):.0f} deg while settling",
        )
        return table
