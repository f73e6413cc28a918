"""``env=sim``, the world: the physics client, the table, the robot (its URDF with the suction
link), the calibration board and the task's objects: one part of ``fgs_sim.env.SimEnv``, a
mixin of its methods that uses the state ``SimEnv.__init__`` sets.
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
import shutil
import socket
import tempfile
import weakref
from typing import Any, Sequence

import numpy as np

try:
    import pybullet as pb
    from pybullet_utils import bullet_client
except ImportError as exc:  # pragma: no cover
    raise ImportError("env=sim needs PyBullet: install it with `pip install forecast-gs[sim]`") from exc

from scipy.spatial.transform import Rotation

from fgs_core.config import resolve_urdf
from fgs_core.errors import ConfigError
from fgs_core.extras import quiet_output
from fgs_sim.robot import SUCTION_LINK, augment_urdf
from fgs_sim.shapes import ShapeGeometry, build_shape, footprint

TABLE_HALF = (0.65, 0.6, 0.025)


TABLE_CENTER = (0.35, 0.0, -0.025)


_SCRATCH = re.compile(r"fgs_sim_(?P<host>[A-Za-z0-9-]+)_(?P<pid>\d+)_")
_swept = False


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


def _host_tag() -> str:
    return re.sub(r"[^A-Za-z0-9-]", "-", socket.gethostname())[:40] or "host"


def sweep_stale_scratch(root: str | None = None) -> list[str]:
    """Remove the scratch folders (``fgs_sim_<host>_<pid>_*`` in the temp folder) of processes of
    this host that are gone: a worker that was killed never ran its clean-up. Folders of live
    processes and of other hosts (a shared temp folder) are kept. Returns the removed paths."""
    root = root or tempfile.gettempdir()
    host, removed = _host_tag(), []
    try:
        names = os.listdir(root)
    except OSError:
        return removed
    for name in names:
        m = _SCRATCH.match(name)
        if m is None or m["host"] != host:
            continue
        pid = int(m["pid"])
        if pid == os.getpid() or _pid_alive(pid):
            continue
        shutil.rmtree(os.path.join(root, name), ignore_errors=True)
        removed.append(os.path.join(root, name))
    return removed


def scratch_dir() -> str:
    """A new scratch folder for one world's generated files (the robot's URDF, textures,
    decomposed shapes), named by host and process so that a later process can tell whether its
    owner is gone; the first call of a process removes the folders left by dead ones."""
    global _swept
    if not _swept:
        _swept = True
        sweep_stale_scratch()
    return tempfile.mkdtemp(prefix=f"fgs_sim_{_host_tag()}_{os.getpid()}_")




def _quat_wxyz(q_xyzw: Sequence[float]) -> list[float]:
    return [float(q_xyzw[3]), float(q_xyzw[0]), float(q_xyzw[1]), float(q_xyzw[2])]


def _pose_matrix(pos, q_xyzw) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.from_quat(q_xyzw).as_matrix()
    T[:3, 3] = pos
    return T


@dataclasses.dataclass
class _Obj:
    name: str
    body: int
    label: str
    geom: ShapeGeometry
    footprint: np.ndarray
    spec: Any


class WorldBuilding:
    """The world: the physics client, the table, the robot (its URDF with the suction link), the
    calibration board and the task's objects (mixed into ``SimEnv``)."""

    def _connect(self) -> None:
        mode = pb.GUI if self.cfg.gui else pb.DIRECT
        with quiet_output():
            self._p = bullet_client.BulletClient(connection_mode=mode)
        self._configure_physics()

    def _configure_physics(self) -> None:
        p = self._p
        p.setGravity(0, 0, -9.81)
        p.setPhysicsEngineParameter(
            fixedTimeStep=self.dt,
            numSolverIterations=int(self.cfg.solver_iterations),
            deterministicOverlappingPairs=1,
        )

    def _build_world(self) -> None:
        p = self._p
        self._textures: dict[str, int] = {}
        if self.cfg.clutter.enabled:
            self._build_room()
        else:
            self._build_table_and_floor()
        self._load_robot()
        self._probe = p.createCollisionShape(pb.GEOM_SPHERE, radius=0.0005)  # for the suction seal test
        self._objects: dict[str, _Obj] = {}
        for spec in self.task.objects:
            self._objects[spec.name] = self._make_object(spec)
        self._body_to_name = {o.body: n for n, o in self._objects.items()}
        self._body_to_name[self.table] = "table"
        self._body_to_name[self.floor] = "floor"
        for b in getattr(self, "_furniture", ()):
            self._body_to_name[b] = "furniture"
        self._board: int | None = self._make_board() if self.cfg.calibration_board.enabled else None

    def _build_table_and_floor(self) -> None:
        p = self._p
        self._furniture: list[int] = []
        # table (top at z = 0) and a floor below it
        self.table = p.createMultiBody(
            0,
            p.createCollisionShape(pb.GEOM_BOX, halfExtents=TABLE_HALF),
            p.createVisualShape(pb.GEOM_BOX, halfExtents=TABLE_HALF, rgbaColor=[0.62, 0.5, 0.38, 1]),
            basePosition=TABLE_CENTER,
        )
        p.changeDynamics(self.table, -1, lateralFriction=0.8)
        self.floor = p.createMultiBody(
            0,
            p.createCollisionShape(pb.GEOM_BOX, halfExtents=[3, 3, 0.01]),
            p.createVisualShape(pb.GEOM_BOX, halfExtents=[3, 3, 0.01], rgbaColor=[0.35, 0.35, 0.38, 1]),
            basePosition=[0, 0, -0.76],
        )

    # ------------------------------------------------------------------ env=sim_clutter's room

    def _texture_id(self, path: str) -> int:
        if path not in self._textures:
            self._textures[path] = self._p.loadTexture(path)
        return self._textures[path]

    def _static_box(self, center, size, rgba, texture: str | None = None, collide: bool = True) -> int:
        """A fixed box (furniture, table legs), plain or showing ``texture`` on every face."""
        from fgs_sim.clutter import uv_box

        p = self._p
        half = [s / 2.0 for s in size]
        col = p.createCollisionShape(pb.GEOM_BOX, halfExtents=half) if collide else -1
        if texture is None:
            vis = p.createVisualShape(pb.GEOM_BOX, halfExtents=half, rgbaColor=list(rgba))
        else:
            m = uv_box(size)
            vis = p.createVisualShape(pb.GEOM_MESH, vertices=m.vertices.tolist(), indices=m.faces.reshape(-1).tolist(),
                                      uvs=m.uvs.tolist(), normals=m.normals.tolist(), rgbaColor=[1, 1, 1, 1])
        body = p.createMultiBody(0, col, vis, basePosition=list(center))
        if texture is not None:
            p.changeVisualShape(body, -1, textureUniqueId=self._texture_id(texture))
        return body

    def _build_room(self) -> None:
        """The finite wooden table (top z = 0, ``clutter.table_x``/``table_y``) on four legs, a
        tiled floor ``clutter.table_height_m`` below, and furniture beside it: a chair and a
        cabinet beyond the table's far corners, a second, lower table behind the robot."""
        from fgs_sim.clutter import tile_texture, uv_tiles, wood_texture, write_texture

        p = self._p
        cc = self.cfg.clutter
        folder = os.path.join(self._scratch(), "textures")
        rng = np.random.default_rng(7)  # the room is the same in every trial
        wood = write_texture(wood_texture(rng), folder)
        tiles = write_texture(tile_texture(rng), folder)
        (x0, x1), (y0, y1) = cc.table_x, cc.table_y
        th, floor_z = 0.03, -float(cc.table_height_m)
        self.table = self._static_box([(x0 + x1) / 2, (y0 + y1) / 2, -th / 2], [x1 - x0, y1 - y0, th], None, texture=wood)
        p.changeDynamics(self.table, -1, lateralFriction=0.8)
        self._furniture = []
        leg = [0.62 * 0.55, 0.5 * 0.55, 0.38 * 0.55, 1]
        for lx in (x0 + 0.05, x1 - 0.05):
            for ly in (y0 + 0.05, y1 - 0.05):
                self._furniture.append(self._static_box([lx, ly, (floor_z - th) / 2], [0.05, 0.05, -floor_z - th], leg))
        m = uv_tiles([-3.0, 3.5], [-3.0, 3.0], 0.0, 0.6)
        vis = p.createVisualShape(pb.GEOM_MESH, vertices=m.vertices.tolist(), indices=m.faces.reshape(-1).tolist(),
                                  uvs=m.uvs.tolist(), normals=m.normals.tolist(), rgbaColor=[1, 1, 1, 1])
        col = p.createCollisionShape(pb.GEOM_BOX, halfExtents=[3.25, 3.0, 0.01], collisionFramePosition=[0.25, 0.0, -0.01])
        self.floor = p.createMultiBody(0, col, vis, basePosition=[0, 0, floor_z])
        p.changeVisualShape(self.floor, -1, textureUniqueId=self._texture_id(tiles))
        # the room's walls, a few metres off (no empty sky behind the furniture)
        wall = [0.78, 0.76, 0.7, 1]
        for c, size in (([-2.6, 0, floor_z + 1.3], [0.05, 6.0, 2.6]), ([3.2, 0, floor_z + 1.3], [0.05, 6.0, 2.6]),
                        ([0.3, -2.9, floor_z + 1.3], [5.8, 0.05, 2.6]), ([0.3, 2.9, floor_z + 1.3], [5.8, 0.05, 2.6])):
            self._furniture.append(self._static_box(c, size, wall, collide=False))
        if not cc.furniture:
            return
        f = self._furniture
        # a chair beside the right edge, its back to the table: the back stands above the top
        cx, cy = x1 - 0.05, y0 - 0.33
        seat = floor_z + 0.45
        dark_wood = [0.33, 0.22, 0.14, 1]
        f.append(self._static_box([cx, cy, seat], [0.4, 0.42, 0.03], dark_wood))
        for lx in (cx - 0.17, cx + 0.17):
            for ly in (cy - 0.18, cy + 0.18):
                f.append(self._static_box([lx, ly, (floor_z + seat) / 2], [0.03, 0.03, seat - floor_z], dark_wood))
        f.append(self._static_box([cx, cy + 0.2, seat + 0.24], [0.4, 0.03, 0.48], dark_wood))
        # a cabinet beside the left edge, higher than any object on the table
        f.append(self._static_box([x1 + 0.05, y1 + 0.33, (floor_z + 0.3) / 2], [0.4, 0.4, 0.3 - floor_z], [0.86, 0.86, 0.82, 1]))
        f.append(self._static_box([x1 + 0.05, y1 + 0.125, 0.15], [0.25, 0.02, 0.02], [0.3, 0.3, 0.32, 1]))  # its handle
        # a low cart beyond the far edge with a carton on it (its top just above the table's)
        kx, ky = x1 + 0.25, 0.32
        f.append(self._static_box([kx, ky, -0.2 - 0.015], [0.3, 0.4, 0.03], [0.2, 0.32, 0.5, 1]))
        for lx in (kx - 0.13, kx + 0.13):
            for ly in (ky - 0.18, ky + 0.18):
                f.append(self._static_box([lx, ly, (floor_z - 0.23) / 2], [0.025, 0.025, -0.23 - floor_z], [0.15, 0.15, 0.15, 1]))
        f.append(self._static_box([kx, ky, -0.2 + 0.125], [0.22, 0.3, 0.25], [0.7, 0.55, 0.38, 1]))
        # a second, lower table behind the robot, with a box on it
        sx = x0 - 0.45
        f.append(self._static_box([sx, 0.1, -0.06 - 0.015], [0.6, 0.7, 0.03], [0.55, 0.57, 0.6, 1]))
        for lx in (sx - 0.26, sx + 0.26):
            for ly in (0.1 - 0.3, 0.1 + 0.3):
                f.append(self._static_box([lx, ly, (floor_z - 0.09) / 2], [0.04, 0.04, -0.09 - floor_z], [0.2, 0.2, 0.2, 1]))
        f.append(self._static_box([sx, 0.2, -0.06 + 0.1], [0.3, 0.25, 0.2], [0.62, 0.48, 0.33, 1]))

    def _add_clutter(self, specs, geoms: dict | None = None) -> None:
        """Bodies for the trial's clutter objects (``fgs_sim.clutter.ClutterSpec``), after the
        task's objects; ``geoms``: name -> (ShapeGeometry, footprint) built already."""
        for spec in specs:
            o = self._make_object(spec, (geoms or {}).get(spec.name))
            self._objects[spec.name] = o
            self._body_to_name[o.body] = spec.name

    def _scratch(self, fresh: bool = False) -> str:
        """This world's scratch folder (made when there is none, or anew with ``fresh``)."""
        if fresh or self._tmpdir is None or not os.path.isdir(self._tmpdir):
            self._tmpdir = scratch_dir()
            weakref.finalize(self, shutil.rmtree, self._tmpdir, True)
        return self._tmpdir

    def _load_robot(self) -> None:
        p = self._p
        rc = self.robot
        urdf = resolve_urdf(rc.urdf)
        if self._urdf_path is None or not os.path.isfile(self._urdf_path):  # (a tmp cleaner may remove it)
            self._scratch(fresh=self._urdf_path is not None)
            self._urdf_path = augment_urdf(
                urdf,
                rc.tool_frame,
                rc.tcp_offset,
                self.cfg.suction_cup_radius_m,
                self._tmpdir,
                visual_from_collision=self.cfg.robot_visual == "collision",
            )
        orn = p.getQuaternionFromEuler(list(rc.base_rpy))
        try:
            with quiet_output():
                self.robot_id = p.loadURDF(self._urdf_path, basePosition=list(rc.base_xyz), baseOrientation=orn, useFixedBase=True)
        except pb.error as exc:
            raise ConfigError(f"robot.urdf={rc.urdf!r} ({urdf}): PyBullet could not load it ({exc})") from None
        self._joint_index: dict[str, int] = {}
        self._link_index: dict[str, int] = {}
        limits = {}
        for j in range(p.getNumJoints(self.robot_id)):
            info = p.getJointInfo(self.robot_id, j)
            jname, lname = info[1].decode(), info[12].decode()
            self._joint_index[jname] = j
            self._link_index[lname] = j
            limits[jname] = (float(info[8]), float(info[9]), float(info[10]), float(info[11]))
        missing = [n for n in rc.arm_joints if n not in self._joint_index]
        if missing:
            raise ConfigError(
                f"robot.arm_joints: {', '.join(missing)} not in {rc.urdf!r}; joints: {', '.join(self._joint_index)}"
            )
        if len(rc.home) != len(rc.arm_joints):
            raise ConfigError(f"robot.home has {len(rc.home)} values for {len(rc.arm_joints)} arm_joints")
        self.arm = [self._joint_index[n] for n in rc.arm_joints]
        self._max_force = [limits[n][2] if limits[n][2] > 0 else 100.0 for n in rc.arm_joints]
        self._max_vel = np.array([limits[n][3] if limits[n][3] > 0 else math.pi for n in rc.arm_joints])
        self.cup_link = self._link_index[SUCTION_LINK]
        self.tool_link = self._link_index[rc.tool_frame]
        self._tcp_offset = np.asarray(rc.tcp_offset, float)
        self._home = np.asarray(rc.home, float)
        self._set_arm(self._home)
        # the links resting on the table (the base) never count as touching it
        self._table_exempt: set[int] = {-1}
        p.setCollisionFilterPair(self.robot_id, self.table, -1, -1, 0)
        for j in range(p.getNumJoints(self.robot_id)):
            lo, _ = p.getAABB(self.robot_id, j)
            if lo[2] < 0.01 and j != self.cup_link:
                p.setCollisionFilterPair(self.robot_id, self.table, j, -1, 0)
                self._table_exempt.add(j)
        p.changeDynamics(self.robot_id, self.cup_link, lateralFriction=1.0)

    def _make_board(self) -> int:
        """The calibration board: a textured grid, drawn only (no collision shape)."""
        from fgs_sim.board import board_mesh, board_size, table_pose, write_texture

        p = self._p
        bc = self.cfg.calibration_board
        if self._board_texture is None or not os.path.isfile(self._board_texture):
            self._board_texture = write_texture(bc, self._tmpdir)
        visual = p.createVisualShape(pb.GEOM_MESH, rgbaColor=[1, 1, 1, 1], **board_mesh(*board_size(bc)))
        T = table_pose(bc.pose)
        body = p.createMultiBody(0, -1, visual, basePosition=T[:3, 3].tolist(), baseOrientation=Rotation.from_matrix(T[:3, :3]).as_quat().tolist())
        p.changeVisualShape(body, -1, textureUniqueId=p.loadTexture(self._board_texture))
        return body

    def calibration_board_pose(self) -> np.ndarray | None:
        """Ground truth: the calibration board's world pose now (4x4, OpenCV's board frame),
        None unless ``env.calibration_board.enabled``. A board on the tool follows the arm."""
        if self._board is None:
            return None
        bc = self.cfg.calibration_board
        if bc.tool_pose is not None:
            from fgs_sim.board import tool_transform

            return self.tcp_pose() @ tool_transform(bc.tool_pose)
        pos, q = self._p.getBasePositionAndOrientation(self._board)
        return _pose_matrix(pos, q)

    def _convex_parts_shape(self, parts) -> int:
        """One compound collision shape of several convex parts (a V-HACD decomposition): PyBullet
        makes a convex hull of each ``o`` block of an OBJ file, so the parts go through one,
        named by its content (PyBullet may cache a file by its name)."""
        import hashlib

        from fgs_sim.decompose import parts_obj_lines

        text = "".join(parts_obj_lines([np.asarray(c.vertices, float) @ Rotation.from_quat(c.quat_xyzw).as_matrix().T + c.pos for c in parts]))
        folder = os.path.join(self._tmpdir, "convex_parts")
        os.makedirs(folder, exist_ok=True)
        path = os.path.join(folder, hashlib.sha1(text.encode()).hexdigest()[:16] + ".obj")
        if not os.path.isfile(path):
            with open(path, "w", encoding="utf-8") as f:
                f.write(text)
        with quiet_output():
            return self._p.createCollisionShape(pb.GEOM_MESH, fileName=path)

    def _make_object(self, spec, prebuilt: tuple | None = None) -> _Obj:
        p = self._p
        geom = prebuilt[0] if prebuilt is not None else build_shape(spec.shape, spec.color)
        if getattr(spec, "texture", None):  # a clutter object's printed or patterned surface
            from fgs_sim.clutter import textured_visuals

            geom.visuals = textured_visuals(spec, geom)
        types, kw = [], {"halfExtents": [], "radii": [], "lengths": [], "collisionFramePositions": [], "collisionFrameOrientations": []}
        mesh_shape = None
        if len(geom.collisions) == 1 and geom.collisions[0].kind == "mesh":
            c = geom.collisions[0]
            mesh_shape = p.createCollisionShape(pb.GEOM_MESH, vertices=np.asarray(c.vertices).tolist(), collisionFramePosition=c.pos.tolist())
        elif geom.collisions and all(c.kind == "mesh" for c in geom.collisions):
            mesh_shape = self._convex_parts_shape(geom.collisions)
        else:
            for c in geom.collisions:
                if c.kind == "mesh":
                    raise ValueError(f"object {spec.name!r}: mesh collision parts must be alone")
                types.append({"box": pb.GEOM_BOX, "cylinder": pb.GEOM_CYLINDER, "sphere": pb.GEOM_SPHERE}[c.kind])
                kw["halfExtents"].append(list(c.half_extents) if c.half_extents is not None else [0.0, 0.0, 0.0])
                kw["radii"].append(float(c.radius))
                kw["lengths"].append(float(c.height))
                kw["collisionFramePositions"].append(c.pos.tolist())
                kw["collisionFrameOrientations"].append(list(c.quat_xyzw))
        col = mesh_shape if mesh_shape is not None else p.createCollisionShapeArray(types, **kw)
        vis_ids = []
        for vp in geom.visuals:
            if vp.uv is not None:
                m = vp.uv
                vis_ids.append(p.createVisualShape(pb.GEOM_MESH, vertices=m.vertices.tolist(), indices=m.faces.reshape(-1).tolist(),
                                                   uvs=m.uvs.tolist(), normals=m.normals.tolist(), rgbaColor=list(vp.rgba)))
                continue
            vis_ids.append(
                p.createVisualShape(
                    pb.GEOM_MESH,
                    vertices=np.asarray(vp.mesh.vertices).tolist(),
                    indices=np.asarray(vp.mesh.faces).reshape(-1).tolist(),
                    rgbaColor=list(vp.rgba),
                )
            )
        extra = vis_ids[1:]
        body = p.createMultiBody(
            baseMass=spec.mass,
            baseCollisionShapeIndex=col,
            baseVisualShapeIndex=vis_ids[0],
            basePosition=[0, 0, 1.0 + 0.3 * len(self._objects)],
            linkMasses=[0.0] * len(extra),
            linkCollisionShapeIndices=[-1] * len(extra),
            linkVisualShapeIndices=extra,
            linkPositions=[[0, 0, 0]] * len(extra),
            linkOrientations=[[0, 0, 0, 1]] * len(extra),
            linkInertialFramePositions=[[0, 0, 0]] * len(extra),
            linkInertialFrameOrientations=[[0, 0, 0, 1]] * len(extra),
            linkParentIndices=[0] * len(extra),
            linkJointTypes=[pb.JOINT_FIXED] * len(extra),
            linkJointAxis=[[0, 0, 1]] * len(extra),
        )
        for k, vp in enumerate(geom.visuals):
            if vp.texture:
                p.changeVisualShape(body, k - 1, textureUniqueId=self._texture_id(vp.texture))
        p.changeDynamics(
            body,
            -1,
            lateralFriction=spec.friction,
            rollingFriction=spec.rolling_friction,
            spinningFriction=spec.spinning_friction,
            restitution=spec.restitution,
        )
        # Objects other than the task's may sleep when at rest (4x cheaper steps); contacts wake
        # them. The task object never sleeps, so slow creeping still fails the stability test.
        sleep = pb.ACTIVATION_STATE_ENABLE_SLEEPING if spec.name != self.task.target_object else pb.ACTIVATION_STATE_DISABLE_SLEEPING
        p.changeDynamics(body, -1, activationState=sleep)
        return _Obj(spec.name, body, spec.label, geom, prebuilt[1] if prebuilt is not None else footprint(geom), spec)
