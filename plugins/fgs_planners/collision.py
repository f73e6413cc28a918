"""Collision checking of the arm against the reconstructed scene (python-fcl).

Robot: the URDF's collision geometry (through pinocchio; meshes as their convex hulls), plus the
suction tool as a cylinder from the tool frame to the TCP. Scene: the table as a box whose top
is ``scene.table_height``, every object's reconstructed points as voxel boxes tight to the points
(so a bowl stays hollow), padded by ``margin``. While carried, the grasped object is its points'
convex hull fixed to the TCP.

Modes say which contacts are expected (metres, world frame):

* ``free``: everything against everything (the object to move is an obstacle).
* ``approach_object``: as ``free`` but the tool may touch the object to move (the descent).
* ``lift_object``: the object is attached; it may touch what it rested on while the TCP is less
  than ``contact_tolerance`` above the grasp pose.
* ``carry``: the object is attached; nothing may touch anything.
* ``lower_object``: attached; the object may touch the scene within ``contact_tolerance`` of the
  place pose.
* ``release_object``: the object stays at the place, the tool may touch it.

In every mode the arm is also checked against itself (parts two or more joints apart that do
not touch at home) and, while carrying, the object against the links three or more joints
before the tool.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

try:
    import fcl
except ImportError as exc:  # pragma: no cover - only without the extra
    raise ImportError("collision checking needs python-fcl: pip install forecast-gs[collision]") from exc
try:
    import pinocchio as pin
except ImportError as exc:  # pragma: no cover
    raise ImportError("fgs_planners needs pinocchio: pip install forecast-gs[planning]") from exc

from fgs_core.geometry.collision import ObstacleGroup as _Group
from fgs_core.geometry.collision import box_objects, convex_from_points
from fgs_core.geometry.collision import transform as _tf
from fgs_core.geometry.points import beneath_surface
from fgs_core.geometry.points import voxel_boxes as _voxel_boxes
from fgs_core.geometry.supports import above_flat_tops
from fgs_core.types import Scene, TaskSpec
from fgs_planners.robot_model import RobotModel

MODES = ("free", "approach_object", "lift_object", "carry", "lower_object", "release_object")


def voxel_boxes(points: np.ndarray, voxel: float, margin: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """(centre, full size) of boxes covering the points of each occupied voxel, each box tight
    to its points and padded by ``margin`` on every side (``fgs_core.geometry.points.voxel_boxes``)."""
    centres, halves = _voxel_boxes(points, voxel, margin)
    return [(c, np.maximum(2 * h, 1e-4)) for c, h in zip(centres, halves)]


def carried_points(points: np.ndarray, others: np.ndarray | None, radius: float, rise: float = 0.003) -> np.ndarray:
    """Mask of the object's points that make up its carried hull: those with no point of
    another object within ``radius`` (xy) that stands more than ``rise`` above them (m; the
    depth noise's scale: a box of the object beside a neighbour's padded box stays in it until
    it has risen past the neighbour's top, however little higher that is). A point
    under another object's points is its base mis-assigned to the object or the object's edge
    against a touching neighbour; kept, it widens the convex hull under the neighbour and a
    straight lift then collides. If every point would go, all are kept."""
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    if others is None or len(others) == 0 or len(p) == 0:
        return np.ones(len(p), dtype=bool)
    from scipy.spatial import cKDTree

    o = np.asarray(others, dtype=float).reshape(-1, 3)
    # only neighbours' points within reach of the object's footprint matter
    lo, hi = p[:, :2].min(axis=0) - radius, p[:, :2].max(axis=0) + radius
    o = o[np.all((o[:, :2] >= lo) & (o[:, :2] <= hi), axis=1)]
    if len(o) == 0:
        return np.ones(len(p), dtype=bool)
    keep = np.ones(len(p), dtype=bool)
    for i, nb in enumerate(cKDTree(o[:, :2]).query_ball_point(p[:, :2], radius)):
        if nb and o[nb, 2].max() > p[i, 2] + rise:
            keep[i] = False
    return keep if keep.sum() >= 4 else np.ones(len(p), dtype=bool)


def _geometry_to_fcl(geom: Any, mesh_path: str, scale: np.ndarray) -> tuple[Any, np.ndarray, float]:
    """An fcl shape for a pinocchio collision geometry, with a bounding sphere (local centre, radius)."""
    name = type(geom).__name__
    zero = np.zeros(3)
    if name == "Sphere":
        return fcl.Sphere(float(geom.radius)), zero, float(geom.radius)
    if name == "Box":
        size = 2 * np.asarray(geom.halfSide, dtype=float)
        return fcl.Box(*size), zero, float(np.linalg.norm(size) / 2)
    if name in ("Cylinder", "Capsule"):
        r, h = float(geom.radius), 2 * float(geom.halfLength)
        shape = fcl.Cylinder(r, h) if name == "Cylinder" else fcl.Capsule(r, h)
        return shape, zero, float(np.hypot(r, h / 2) + (r if name == "Capsule" else 0.0))
    if mesh_path:
        import trimesh

        mesh = trimesh.load(mesh_path, force="mesh", process=False)
        v = np.asarray(mesh.vertices) * np.asarray(scale)
        c = (v.min(axis=0) + v.max(axis=0)) / 2
        return convex_from_points(v), c, float(np.max(np.linalg.norm(v - c, axis=1)))
    raise ValueError(f"unsupported collision geometry {name}")


def _subtree_links(urdf_text: str, root: str) -> set[str]:
    """Names of ``root`` and every link below it in a URDF."""
    import xml.etree.ElementTree as ET

    children: dict[str, list[str]] = {}
    for j in ET.fromstring(urdf_text).findall("joint"):
        parent, child = j.find("parent"), j.find("child")
        if parent is not None and child is not None:
            children.setdefault(parent.get("link"), []).append(child.get("link"))
    out, stack = set(), [root]
    while stack:
        link = stack.pop()
        if link not in out:
            out.add(link)
            stack.extend(children.get(link, []))
    return out


class RobotGeometry:
    """The arm's collision geometry (built once per robot model, moved by ``set_q``).

    Parts are the URDF's collision geometries (pinocchio, meshes as convex hulls) and the tool
    cylinder ending at the TCP. Parts that touch the table at home are the mounting (base) and
    are never checked against the table.
    """

    def __init__(self, model: RobotModel, tool_radius: float = 0.02, tool_length: float = 0.10, gripper: str = "suction") -> None:
        self.model = model
        self.gripper = gripper
        self.pin_model = pin.buildModelFromXML(model.urdf_text)
        self.pin_data = self.pin_model.createData()
        self.geom_model = pin.buildGeomFromUrdfString(self.pin_model, model.urdf_text, pin.GeometryType.COLLISION)
        self.geom_data = pin.GeometryData(self.geom_model)
        self._q = pin.neutral(self.pin_model)
        if gripper == "parallel":  # the hand's own joints (fingers) open, as they approach the object
            for j in model.passive_joints:
                jid = self.pin_model.getJointId(j)
                if jid < self.pin_model.njoints:
                    iq = self.pin_model.joints[jid].idx_q
                    self._q[iq] = self.pin_model.upperPositionLimit[iq]
        self._base_is_identity = bool(np.allclose(model.T_world_base, np.eye(4)))
        self._q_index = np.array([self.pin_model.joints[self.pin_model.getJointId(j)].idx_q for j in model.joint_names])
        self.link_names: list[str] = []
        self.link_objs: list[fcl.CollisionObject] = []
        self._geom_index: list[int] = []
        self.spheres: list[tuple[np.ndarray, float]] = []  # bounding sphere of each part, in its frame
        for gi, g in enumerate(self.geom_model.geometryObjects):
            try:
                shape, centre, radius = _geometry_to_fcl(g.geometry, g.meshPath, g.meshScale)
            except Exception:
                continue
            self.spheres.append((centre, radius))
            self.link_names.append(g.name)
            self.link_objs.append(fcl.CollisionObject(shape, fcl.Transform()))
            self._geom_index.append(gi)
        self._tcp_fid = self.pin_model.getFrameId("fgs_tcp")
        tool_len = max(float(tool_length), 1e-3)
        self.tool_obj = fcl.CollisionObject(fcl.Cylinder(float(tool_radius), tool_len), fcl.Transform())
        self._T_tcp_toolgeom = np.eye(4)
        self._T_tcp_toolgeom[2, 3] = -tool_len / 2  # the cylinder ends at the TCP, along -z of the TCP
        self._tool_sphere = (np.zeros(3), float(np.hypot(tool_radius, tool_len / 2)))
        self._local_centres = np.array([c for c, _ in self.spheres] + [np.zeros(3)])
        self._radii = np.array([r for _, r in self.spheres] + [self._tool_sphere[1]])
        self._centres = np.zeros((len(self.link_objs) + 1, 3))
        self._rotations = np.zeros((len(self.link_objs), 3, 3))
        # mounting parts: touching the table top (z = base height) in the home configuration
        table = fcl.CollisionObject(fcl.Box(6.0, 6.0, 0.4), _tf(np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, model.T_world_base[2, 3] - 0.2 + 0.005], [0, 0, 0, 1.0]])))
        self.set_q(model.home)
        self.mount = set()
        for i, o in enumerate(self.link_objs):
            res = fcl.CollisionResult()
            if fcl.collide(o, table, fcl.CollisionRequest(), res):
                self.mount.add(i)
        self.moving = fcl.DynamicAABBTreeCollisionManager()
        self.moving.registerObjects([o for i, o in enumerate(self.link_objs) if i not in self.mount] + [self.tool_obj])
        self.moving.setup()
        self.mounted = fcl.DynamicAABBTreeCollisionManager()
        mounted = [o for i, o in enumerate(self.link_objs) if i in self.mount]
        if mounted:
            self.mounted.registerObjects(mounted)
            self.mounted.setup()
        self.has_mounted = bool(mounted)
        # self-collision pairs: parts two or more joints apart that are free at home
        fid = self.pin_model.getFrameId(model.config.tool_frame)
        frame = self.pin_model.frames[fid]
        self.tool_joint = int(frame.parentJoint)
        joints = [int(self.geom_model.geometryObjects[gi].parentJoint) for gi in self._geom_index] + [self.tool_joint]
        parts = self.link_objs + [self.tool_obj]
        self._req = fcl.CollisionRequest()
        self.self_pairs: list[tuple[int, int]] = []
        for a in range(len(parts)):
            for b in range(a + 1, len(parts)):
                if abs(joints[a] - joints[b]) < 2 or (a in self.mount and b in self.mount):
                    continue
                if not fcl.collide(parts[a], parts[b], self._req, fcl.CollisionResult()):
                    self.self_pairs.append((a, b))
        # the carried object may meet links three or more joints before the tool
        self.carry_pairs = [i for i, j in enumerate(joints[:-1]) if j <= self.tool_joint - 3]
        self._pa = np.array([a for a, _ in self.self_pairs], dtype=int)
        self._pb = np.array([b for _, b in self.self_pairs], dtype=int)
        self._pr = self._radii[self._pa] + self._radii[self._pb] if self.self_pairs else np.zeros(0)
        self._parts = parts
        self._names = self.link_names + ["tool"]
        # parts that may touch the object to move while grasping it: the tool, and for a
        # parallel gripper the links below the tool frame in the URDF (the fingers)
        self.contact_parts = {"tool"}
        if gripper == "parallel":
            below = _subtree_links(model.urdf_text, model.config.tool_frame) - {model.config.tool_frame}
            for gi, name in zip(self._geom_index, self.link_names):
                if self.pin_model.frames[self.geom_model.geometryObjects[gi].parentFrame].name in below:
                    self.contact_parts.add(name)

    def self_collision(self, attached: "fcl.CollisionObject | None" = None) -> tuple[str, str] | None:
        """The first colliding pair of the arm with itself (or with the carried object) at the
        current configuration, else None."""
        parts, req = self._parts, self._req
        if len(self._pa):
            C = self._centres
            near = np.einsum("ij,ij->i", C[self._pa] - C[self._pb], C[self._pa] - C[self._pb]) < self._pr**2
            for a, b in zip(self._pa[near], self._pb[near]):
                if fcl.collide(parts[a], parts[b], req, fcl.CollisionResult()):
                    return self._names[a], self._names[b]
        if attached is not None:
            for a in self.carry_pairs:
                if fcl.collide(parts[a], attached, req, fcl.CollisionResult()):
                    return self._names[a], "carried object"
        return None

    def part_spheres(self) -> list[tuple["fcl.CollisionObject", np.ndarray, float]]:
        """Every part (links and tool) at the current configuration with its world bounding sphere."""
        out = []
        for o, (c, r) in zip(self.link_objs + [self.tool_obj], self.spheres + [self._tool_sphere]):
            R, t = o.getRotation(), o.getTranslation()
            out.append((o, R @ c + t, r))
        return out

    def set_q(self, q: np.ndarray) -> np.ndarray:
        """Move every part to configuration ``q`` (arm joints); returns the TCP world pose."""
        self._q[self._q_index] = q
        pin.forwardKinematics(self.pin_model, self.pin_data, self._q)
        pin.updateGeometryPlacements(self.pin_model, self.pin_data, self.geom_model, self.geom_data)
        Tb = self.model.T_world_base
        identity = self._base_is_identity
        C, Rs = self._centres, self._rotations
        oMg = self.geom_data.oMg
        for k, (o, gi) in enumerate(zip(self.link_objs, self._geom_index)):
            M = oMg[gi]
            if identity:
                R, t = M.rotation, M.translation
            else:
                T = Tb @ M.homogeneous
                R, t = T[:3, :3], T[:3, 3]
            o.setRotation(R)
            o.setTranslation(t)
            Rs[k] = R
            C[k] = t
        n = len(self.link_objs)
        C[:n] += np.einsum("kij,kj->ki", Rs, self._local_centres[:n])
        pin.updateFramePlacement(self.pin_model, self.pin_data, self._tcp_fid)
        T_tcp = self.pin_data.oMf[self._tcp_fid].homogeneous
        if not identity:
            T_tcp = Tb @ T_tcp
        Tg = T_tcp @ self._T_tcp_toolgeom
        self.tool_obj.setRotation(Tg[:3, :3])
        self.tool_obj.setTranslation(Tg[:3, 3])
        C[-1] = Tg[:3, 3]
        if hasattr(self, "moving"):
            self.moving.update()
        return T_tcp


def _collide_managers(a: "fcl.DynamicAABBTreeCollisionManager", b: _Group) -> bool:
    if not b.objects:
        return False
    data = fcl.CollisionData()
    a.collide(b.manager, data, fcl.defaultCollisionCallback)
    return bool(data.result.is_collision)


class SceneCollisionChecker:
    """Checks arm configurations and joint paths against one reconstructed scene."""

    def __init__(
        self,
        robot: RobotGeometry,
        scene: Scene,
        task: TaskSpec,
        *,
        margin: float = 0.005,
        voxel_size: float = 0.01,
        contact_tolerance: float = 0.02,
        start_q: np.ndarray | None = None,
        self_filter: float = 0.02,
        self_collision: bool = True,
        carried_trim: float = 0.0,
    ) -> None:
        self.robot = robot
        self.self_check = bool(self_collision)
        self.model = robot.model
        self.margin = float(margin)
        self.contact_tolerance = float(contact_tolerance)
        self.object_id = task.object_id
        top = float(scene.table_height)
        self.table = fcl.CollisionObject(fcl.Box(6.0, 6.0, 0.4), _tf(np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, top - 0.2 + self.margin], [0, 0, 0, 1.0]])))
        self.table_group = _Group([self.table])
        self.object_groups: dict[str, _Group] = {}
        obstacles = []
        # the cameras see the arm too: drop scene boxes within ``self_filter`` of the arm at its
        # start configuration (the robot self-filter), except those of the object to move
        parts = None
        if start_q is not None and self_filter >= 0:
            robot.set_q(np.asarray(start_q, dtype=float))
            parts = robot.part_spheres()
        self.self_filtered: dict[str, int] = {}
        try:
            own = np.asarray(scene.object(task.object_id).points, dtype=float).reshape(-1, 3)
        except KeyError:
            own = np.zeros((0, 3))
        own = own[np.all(np.isfinite(own), axis=1)]
        self.neighbour_points_given = 0  # other objects' points that are not theirs (beneath_surface, above_flat_tops)
        for o in scene.objects:
            pts = np.asarray(o.points, dtype=float).reshape(-1, 3)
            pts = pts[np.all(np.isfinite(pts), axis=1)]
            if o.id != self.object_id:
                # what is not the neighbour's: the object's own surface at its mask's edge, and
                # what stands over its flat top (the sides of an object that stood there)
                stray = above_flat_tops(pts, o.supports)
                if len(own):
                    stray |= beneath_surface(pts, own, float(voxel_size))
                if stray.any():
                    self.neighbour_points_given += int(stray.sum())
                    pts = pts[~stray]
            vb = voxel_boxes(pts, voxel_size, self.margin)
            if parts is not None and o.id != self.object_id and vb:
                vb = self._self_filter(vb, parts, float(self_filter), o.id)
            boxes = box_objects(np.array([c for c, _ in vb]).reshape(-1, 3), np.array([size for _, size in vb]).reshape(-1, 3))
            self.object_groups[o.id] = _Group(boxes)
            if o.id != self.object_id:
                obstacles.extend(boxes)
        self.others = _Group(obstacles)
        self.target = self.object_groups.get(self.object_id, _Group([]))
        try:
            self._object_points = np.asarray(scene.object(self.object_id).points, dtype=float).reshape(-1, 3)
        except KeyError:
            self._object_points = np.zeros((0, 3))
        self.carried_trimmed = 0
        # with a trim the carried object meets the scene as voxel boxes of its kept points (a
        # convex hull would fill the notch the trim leaves against a neighbour again)
        self.carried_boxes = carried_trim > 0
        self.voxel_size = float(voxel_size)
        self._carried_local: list[np.ndarray] = []
        self._carried_objs: list = []
        self._carried_manager = None
        if carried_trim > 0 and len(self._object_points):
            others = [np.asarray(o.points, dtype=float).reshape(-1, 3) for o in scene.objects if o.id != self.object_id and len(o.points)]
            keep = carried_points(self._object_points, np.vstack(others) if others else None, float(carried_trim))
            self.carried_trimmed = int(len(keep) - keep.sum())
            self._object_points = self._object_points[keep]
        self.attached_obj: fcl.CollisionObject | None = None
        self.grasp_pose: np.ndarray | None = None
        self.place_pose: np.ndarray | None = None
        # the mounting never moves: check it against the objects once
        self._mount_hits: list[str] = []
        if robot.has_mounted:
            if _collide_managers(robot.mounted, self.others):
                self._mount_hits.append("scene objects")
            if _collide_managers(robot.mounted, self.target):
                self._mount_hits.append(self.object_id)
        self.checks = 0

    def _self_filter(self, boxes, parts, padding: float, object_id: str):
        centres = np.array([c for c, _ in boxes])
        half_diag = np.array([np.linalg.norm(size) / 2 for _, size in boxes])
        drop = np.zeros(len(boxes), dtype=bool)
        req = fcl.DistanceRequest()
        for part, centre, radius in parts:
            near = np.linalg.norm(centres - centre, axis=1) < radius + half_diag + padding
            for k in np.nonzero(near & ~drop)[0]:
                c, size = boxes[k]
                (box,) = box_objects(c[None], np.asarray(size)[None])
                if fcl.distance(part, box, req, fcl.DistanceResult()) < padding:
                    drop[k] = True
        if drop.any():
            self.self_filtered[object_id] = int(drop.sum())
        return [b for b, d in zip(boxes, drop) if not d]

    # ------------------------------------------------------------------ state
    def set_grasp(self, T_world_tcp_grasp: np.ndarray) -> None:
        """Attach the object to move: its points keep their pose relative to the TCP at the grasp."""
        self.grasp_pose = np.asarray(T_world_tcp_grasp, dtype=float)
        if len(self._object_points):
            T_tcp_world = np.linalg.inv(self.grasp_pose)
            local = self._object_points @ T_tcp_world[:3, :3].T + T_tcp_world[:3, 3]
            self.attached_obj = fcl.CollisionObject(convex_from_points(local), fcl.Transform())
            if self.carried_boxes:
                centres, sizes = [], []
                for c, size in voxel_boxes(self._object_points, self.voxel_size, 0.0):
                    centres.append(c)
                    sizes.append(size)
                self._carried_objs = box_objects(np.array(centres).reshape(-1, 3), np.array(sizes).reshape(-1, 3))
                self._carried_local = []
                for c in centres:
                    T = np.eye(4)
                    T[:3, 3] = c
                    self._carried_local.append(T_tcp_world @ T)
                self._carried_manager = fcl.DynamicAABBTreeCollisionManager()
                self._carried_manager.registerObjects(self._carried_objs)
                self._carried_manager.setup()

    def set_place(self, T_world_tcp_place: np.ndarray) -> None:
        self.place_pose = np.asarray(T_world_tcp_place, dtype=float)

    # ------------------------------------------------------------------ queries
    def collisions(self, q: Sequence[float], mode: str = "free", first_only: bool = True) -> list[tuple[str, str]]:
        """(robot part, obstacle) pairs in collision at ``q`` under ``mode``; empty when valid."""
        if mode not in MODES:
            raise ValueError(f"unknown collision mode {mode!r}; modes: {MODES}")
        self.checks += 1
        T_tcp = self.robot.set_q(np.asarray(q, dtype=float))
        attached = mode in ("lift_object", "carry", "lower_object") and self.attached_obj is not None
        target_static = mode in ("free", "approach_object")
        out: list[tuple[str, str]] = [("mounting", n) for n in self._mount_hits if n != self.object_id or target_static]
        if out and first_only:
            return out
        arm = self.robot.moving
        for group, name in ((self.table_group, "table"), (self.others, "scene objects")) + (((self.target, self.object_id),) if target_static else ()):
            if _collide_managers(arm, group):
                parts = [(n, o) for i, (n, o) in enumerate(zip(self.robot.link_names, self.robot.link_objs)) if i not in self.robot.mount]
                hit = [n for n, o in parts + [("tool", self.robot.tool_obj)] if group.hits(o)]
                if hit and set(hit) <= self.robot.contact_parts and group is self.target and mode != "free":
                    continue  # the tool may touch the object to move while it approaches it
                out.append((hit[0] if hit else "arm", name))
                if first_only:
                    return out
        if attached:
            self.attached_obj.setTransform(_tf(T_tcp))  # the hull is stored in the grasp's TCP frame
            near = False
            if mode == "lift_object" and self.grasp_pose is not None:
                near = T_tcp[2, 3] - self.grasp_pose[2, 3] < self.contact_tolerance
            if mode == "lower_object" and self.place_pose is not None:
                near = T_tcp[2, 3] - self.place_pose[2, 3] < self.contact_tolerance
            if not near and self._carried_manager is not None:
                for o, T_local in zip(self._carried_objs, self._carried_local):
                    o.setTransform(_tf(T_tcp @ T_local))
                self._carried_manager.update()
                for group, name in ((self.table_group, "table"), (self.others, "scene objects")):
                    if _collide_managers(self._carried_manager, group):
                        out.append((self.object_id, name))
                        if first_only:
                            return out
            elif not near:
                for group, name in ((self.table_group, "table"), (self.others, "scene objects")):
                    if group.hits(self.attached_obj):
                        out.append((self.object_id, name))
                        if first_only:
                            return out
        if self.self_check:
            pair = self.robot.self_collision(self.attached_obj if attached else None)
            if pair is not None:
                out.append(pair)
        return out

    def valid(self, q: Sequence[float], mode: str = "free") -> bool:
        return not self.collisions(q, mode)

    def first_invalid(self, path: np.ndarray, mode: str, resolution: float = 0.01) -> dict | None:
        """Check a piecewise-linear joint path densely (max joint step ``resolution`` rad);
        None when it is collision-free, else where and what collides."""
        P = np.atleast_2d(np.asarray(path, dtype=float))
        for k in range(len(P)):
            if k == 0:
                qs = P[:1]
            else:
                d = P[k] - P[k - 1]
                n = max(1, int(np.ceil(np.max(np.abs(d)) / resolution)))
                qs = P[k - 1] + d * (np.arange(1, n + 1) / n)[:, None]
            for q in qs:
                c = self.collisions(q, mode)
                if c:
                    return {"collision_q": q, "collision_pair": list(c[0]), "collision_mode": mode}
        return None
