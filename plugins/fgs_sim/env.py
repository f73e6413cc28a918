"""``env=sim``: a PyBullet table-top world with a suction-tool arm, RGB-D cameras and a task.

World: z up, metres; the table top is the plane z = 0; the robot's base link at the robot
config's base pose; objects of the task placed on the table by the trial's seed. The suction
cup is a link of the arm on ``robot.tool_frame`` whose tip is ``robot.tcp_offset``; it
attaches an object by a fixed constraint only when its tip touches that object while the
gripper is commanded ``"closed"`` (as the Ravens benchmark does), and lets go on ``"open"``.
Nothing is ever teleported during an episode (``check_candidate`` is a diagnostic that saves
and restores the world). Cameras: OpenCV convention, intrinsics ``K`` in pixels.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import os
import shutil
import weakref
from typing import Any, Mapping, Sequence

import numpy as np

try:
    import pybullet as pb
    from pybullet_utils import bullet_client
except ImportError as exc:  # pragma: no cover
    raise ImportError("env=sim needs PyBullet: install it with `pip install forecast-gs[sim]`") from exc

from scipy.spatial.transform import Rotation

from fgs_core.config import RobotConfig, resolve_urdf
from fgs_core.interfaces import ConfigError
from fgs_core.trajectory import retrace_index
from fgs_core.types import Bounds, Candidate, CameraInfo, Observation, Outcome, Plan, RGBDFrame, RobotState

from fgs_sim.config import CalibrationBoardConfig, DepthNoiseConfig, DetectionNoiseConfig, SimEnvConfig
from fgs_sim.robot import SUCTION_LINK, augment_urdf
from fgs_sim.sensing import apply_depth_noise, camera_info, depth_from_buffer, gl_matrices, look_at, noisy_detections, ring_camera_poses
from fgs_sim.shapes import ShapeGeometry, build_shape, footprint
from fgs_sim.task import TaskDef, parse_task, place_in_contact, sample_layout

__all__ = ["SimEnv", "ExecutionRefused"]

TABLE_HALF = (0.65, 0.6, 0.025)
TABLE_CENTER = (0.35, 0.0, -0.025)


class ExecutionRefused(ValueError):
    """The env refused to execute a plan (failed status, bad joint names, too fast, not
    starting at the arm's current state); nothing moved."""


@contextlib.contextmanager
def _quiet_fds():
    """Silence PyBullet's C-level prints (URDF importer warnings) on stdout/stderr."""
    try:
        saved = [os.dup(1), os.dup(2)]
    except OSError:  # pragma: no cover - no real file descriptors
        yield
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        yield
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, devnull):
            os.close(fd)


def _quat_wxyz(q_xyzw: Sequence[float]) -> list[float]:
    return [float(q_xyzw[3]), float(q_xyzw[0]), float(q_xyzw[1]), float(q_xyzw[2])]


def _pose_matrix(pos, q_xyzw) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.from_quat(q_xyzw).as_matrix()
    T[:3, 3] = pos
    return T


def _build_config(kwargs: Mapping[str, Any]) -> SimEnvConfig:
    names = {f.name for f in dataclasses.fields(SimEnvConfig)}
    unknown = sorted(set(kwargs) - names)
    if unknown:
        raise ConfigError(f"env=sim: unknown option(s) {', '.join(unknown)}; valid options: {', '.join(sorted(names - {'_target_'}))}")
    kw = {k: v for k, v in kwargs.items() if k != "_target_"}
    for key, cls in (
        ("depth_noise_model", DepthNoiseConfig),
        ("detection_noise_model", DetectionNoiseConfig),
        ("calibration_board", CalibrationBoardConfig),
    ):
        v = kw.get(key)
        if isinstance(v, Mapping):
            sub = {f.name for f in dataclasses.fields(cls)}
            bad = sorted(set(v) - sub)
            if bad:
                raise ConfigError(f"env.{key}: unknown field(s) {', '.join(bad)}; valid: {', '.join(sorted(sub))}")
            kw[key] = cls(**dict(v))
    cfg = SimEnvConfig(**kw)
    if not 1 <= cfg.num_cameras <= len(cfg.camera_azimuths_deg):
        raise ConfigError(
            f"env.num_cameras={cfg.num_cameras}: must be between 1 and len(env.camera_azimuths_deg)={len(cfg.camera_azimuths_deg)}"
        )
    if cfg.image_width < 8 or cfg.image_height < 8:
        raise ConfigError(f"env.image_width/image_height must be >= 8, got {cfg.image_width}x{cfg.image_height}")
    if cfg.robot_visual not in ("collision", "full"):
        raise ConfigError(f"env.robot_visual={cfg.robot_visual!r}: valid choices are collision, full")
    if cfg.physics_hz < 60:
        raise ConfigError(f"env.physics_hz={cfg.physics_hz}: must be >= 60")
    if cfg.calibration_board.enabled:
        from fgs_sim.board import check_board

        check_board(cfg.calibration_board)  # OpenCV only when a board is asked for
    return cfg


def _robot_config(robot: Any) -> RobotConfig:
    if robot is None:
        rc = RobotConfig()
    elif isinstance(robot, RobotConfig):
        rc = robot
    else:
        names = {f.name for f in dataclasses.fields(RobotConfig)}
        rc = RobotConfig(**{k: v for k, v in dict(robot).items() if k in names})  # other fields are not ours
    if rc.gripper != "suction":
        raise ConfigError(f"robot.gripper={rc.gripper!r}: env=sim models a suction tool only; use robot.gripper=suction")
    return rc


@dataclasses.dataclass
class _Obj:
    name: str
    body: int
    label: str
    geom: ShapeGeometry
    footprint: np.ndarray
    spec: Any


class SimEnv:
    """The simulated benchmark world (see the module docstring); implements ``fgs_core.interfaces.Env``.

    ``task`` is a task dict (``conf/task/*.yaml``), ``robot`` a robot dict (``conf/robot``);
    the remaining keyword arguments are the fields of ``fgs_sim.config.SimEnvConfig``.
    """

    def __init__(self, task: Mapping[str, Any] | TaskDef | None = None, robot: Mapping[str, Any] | RobotConfig | None = None, **options: Any) -> None:
        self.cfg = _build_config(options)
        self._options = {k: v for k, v in options.items() if k != "_target_"}
        self._shadow: SimEnv | None = None
        self._is_shadow = False
        if task is None:
            raise ConfigError("env=sim needs a task (a dict from conf/task/<name>.yaml)")
        self.task: TaskDef = task if isinstance(task, TaskDef) else parse_task(task)
        self.robot = _robot_config(robot)
        self.dt = 1.0 / float(self.cfg.physics_hz)
        self._tmpdir: str | None = None
        self._urdf_path: str | None = None
        self._board_texture: str | None = None
        self._p: Any = None
        self._connect()
        self._build_world()
        self._cameras = [
            camera_info(f"cam{i}", T, self.cfg.image_width, self.cfg.image_height, self.cfg.camera_fov_deg)
            for i, T in enumerate(
                ring_camera_poses(self.cfg.camera_target, self.cfg.camera_distance_m, self.cfg.camera_height_m, self.cfg.camera_azimuths_deg)[
                    : self.cfg.num_cameras
                ]
            )
        ]
        self._eval_camera = camera_info(
            "eval",
            look_at(self.cfg.eval_camera_eye, self.cfg.eval_camera_target),
            self.cfg.eval_image_width,
            self.cfg.eval_image_height,
            self.cfg.camera_fov_deg,
        )
        self._seed: int | None = None
        self._clear_episode()
        # fail early (with the task's file and field) when the layout cannot be drawn at all
        sample_layout(self.task, {n: o.footprint for n, o in self._objects.items()}, np.random.default_rng([0, 0]))

    # ------------------------------------------------------------------ construction

    def _connect(self) -> None:
        mode = pb.GUI if self.cfg.gui else pb.DIRECT
        with _quiet_fds():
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
        self._load_robot()
        self._probe = p.createCollisionShape(pb.GEOM_SPHERE, radius=0.0005)  # for the suction seal test
        self._objects: dict[str, _Obj] = {}
        for spec in self.task.objects:
            self._objects[spec.name] = self._make_object(spec)
        self._body_to_name = {o.body: n for n, o in self._objects.items()}
        self._body_to_name[self.table] = "table"
        self._body_to_name[self.floor] = "floor"
        self._board: int | None = self._make_board() if self.cfg.calibration_board.enabled else None

    def _load_robot(self) -> None:
        p = self._p
        rc = self.robot
        urdf = resolve_urdf(rc.urdf)
        if self._urdf_path is None or not os.path.isfile(self._urdf_path):  # (a tmp cleaner may remove it)
            import tempfile

            self._tmpdir = tempfile.mkdtemp(prefix="fgs_sim_")
            weakref.finalize(self, shutil.rmtree, self._tmpdir, True)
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
            with _quiet_fds():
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

    def _make_object(self, spec) -> _Obj:
        p = self._p
        geom = build_shape(spec.shape, spec.color)
        types, kw = [], {"halfExtents": [], "radii": [], "lengths": [], "collisionFramePositions": [], "collisionFrameOrientations": []}
        mesh_shape = None
        if len(geom.collisions) == 1 and geom.collisions[0].kind == "mesh":
            c = geom.collisions[0]
            mesh_shape = p.createCollisionShape(pb.GEOM_MESH, vertices=np.asarray(c.vertices).tolist(), collisionFramePosition=c.pos.tolist())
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
        return _Obj(spec.name, body, spec.label, geom, footprint(geom), spec)

    # ------------------------------------------------------------------ helpers

    def _set_arm(self, q: np.ndarray) -> None:
        p = self._p
        for j, v in zip(self.arm, q):
            p.resetJointState(self.robot_id, j, float(v), 0.0)
        self._command_arm(q, np.zeros(len(q)))

    def _command_arm(self, q, qd) -> None:
        self._p.setJointMotorControlArray(
            self.robot_id,
            self.arm,
            pb.POSITION_CONTROL,
            targetPositions=[float(v) for v in q],
            targetVelocities=[float(v) for v in qd],
            forces=self._max_force,
            positionGains=[self.cfg.position_gain] * len(self.arm),
            velocityGains=[self.cfg.velocity_gain] * len(self.arm),
        )

    @property
    def robot_geometry(self) -> str:
        """Which of the URDF's geometries the cameras see (``fgs_core.interfaces.RobotAppearance``)."""
        return "collision" if self.cfg.robot_visual == "collision" else "visual"

    def joint_positions(self) -> np.ndarray:
        """Measured arm joint positions (radians), in ``robot.arm_joints`` order."""
        return np.array([s[0] for s in self._p.getJointStates(self.robot_id, self.arm)])

    def tcp_pose(self) -> np.ndarray:
        """World pose (4x4) of the tool centre point (the cup's tip), tool-frame orientation."""
        st = self._p.getLinkState(self.robot_id, self.tool_link, computeForwardKinematics=True)
        T = _pose_matrix(st[4], st[5])
        T[:3, 3] = T[:3, :3] @ self._tcp_offset + T[:3, 3]
        return T

    def object_pose(self, name: str) -> np.ndarray:
        """Ground-truth world pose (4x4) of task object ``name`` (origin at its bounding-box centre)."""
        pos, q = self._p.getBasePositionAndOrientation(self._objects[name].body)
        return _pose_matrix(pos, q)

    @property
    def object_names(self) -> list[str]:
        return list(self._objects)

    @property
    def cameras(self) -> list[CameraInfo]:
        """The reconstruction cameras at their true poses, in frame order (an Observation reports
        them with ``calibration_noise_*`` applied, when set)."""
        return list(self._cameras)

    @property
    def eval_camera(self) -> CameraInfo:
        """The separate evaluation camera."""
        return self._eval_camera

    def _clear_episode(self) -> None:
        self._suction_on = False
        self._constraint: int | None = None
        self._attached: str | None = None
        self._attach_rel: tuple | None = None
        self._events: list[dict] = []
        self._collisions: list[dict] = []
        self._aborted: str | None = None
        self._executed = False
        self._segment = ""
        self._sim_time = 0.0
        self._settled: dict | None = None
        self._ever_attached: list[str] = []
        self._slipped = False
        self._tracking_error = 0.0

    # ------------------------------------------------------------------ Env protocol

    def reset(self, seed: int) -> Observation:
        """Put the world in trial ``seed``'s initial state (same seed, same state) and observe."""
        seed = int(seed)
        if seed < 0:
            raise ValueError(f"seed must be >= 0, got {seed}")
        p = self._p
        # Rebuild the world from scratch: restoring a saved state leaves solver caches behind
        # that make a replayed trial drift (1e-8 m, then chaos), so a seed would not replay.
        p.resetSimulation()
        self._configure_physics()
        self._build_world()
        self._clear_episode()
        self._seed = seed
        if self._shadow is not None:  # rebuilt lazily for the new trial's objects
            self._shadow.close()
            self._shadow = None
        rng = np.random.default_rng([seed, 0])
        footprints = {n: o.footprint for n, o in self._objects.items()}
        layout = sample_layout(self.task, footprints, rng)
        self._touching: list[dict] = []
        if self.cfg.touching_pairs:
            layout, self._touching = place_in_contact(self.task, footprints, layout, self.cfg.touching_pairs, gap=self.cfg.touching_gap_m)
        for name, (x, y, yaw) in layout.items():
            o = self._objects[name]
            z = -o.geom.z_min + 0.001
            p.resetBasePositionAndOrientation(o.body, [x, y, z], p.getQuaternionFromEuler([0, 0, yaw]))
            p.resetBaseVelocity(o.body, [0, 0, 0], [0, 0, 0])
        self._set_arm(self._home)
        for _ in range(int(round(self.cfg.reset_settle_s / self.dt))):
            p.stepSimulation()
        self._sim_time = 0.0
        self._initial = {n: self._pose_record(n) for n in self._objects}
        self._sensor_rng = np.random.default_rng([seed, 1])
        self._reported_cameras = self._calibrated_cameras(np.random.default_rng([seed, 3]))
        return self._observe()

    def instruction(self, seed: int) -> str:
        """The trial's instruction: a template of the task chosen by ``seed``."""
        rng = np.random.default_rng([int(seed), 2])
        tpl = self.task.instructions[int(rng.integers(len(self.task.instructions)))]
        labels = {o.name: o.label for o in self.task.all_objects}
        return tpl.format(object=labels[self.task.target_object], target=labels[self.task.reference])

    def execute(self, plan: Plan) -> Observation:
        """Run ``plan`` through the arm's joint motors (position control, 240 Hz physics),
        commanding the suction at each segment's start; returns the observation afterwards.
        A guarded probe (``PlanSegment.until_contact``) is skipped when the cup has sealed
        already, and otherwise turned back where the cup seals (events ``probe_skipped`` and
        ``probe_contact`` with the depth reached, m).

        Raises ``ExecutionRefused`` (nothing moves) for a plan whose status is not ``ok``, with
        unknown joints, faster than the joints' limits, or not starting at the arm's state.
        """
        if self._seed is None:
            raise ExecutionRefused("call reset(seed) before execute(plan)")
        trajs = self._validate_plan(plan)
        self._executed = True
        self._settled = None
        for seg, (ts, Q, QD) in zip(plan.segments, trajs):
            if self._aborted:
                break
            self._segment = seg.name
            self._command_gripper(seg.gripper)
            guarded = seg.until_contact
            if guarded and self._constraint is not None:  # the cup sealed already: no probe
                self._events.append({"t": self._sim_time, "segment": seg.name, "event": "probe_skipped"})
                continue
            hold = int(math.ceil(self.cfg.post_segment_hold_s / self.dt))
            start_tip = self.tcp_pose()[:3, 3] if guarded else None
            i = 0
            while i < len(ts) + hold:
                k = min(i, len(ts) - 1)
                qd = QD[k] if i < len(ts) else np.zeros(Q.shape[1])
                self._command_arm(Q[k], qd)
                self._step()
                if i < len(ts) and i % 24 == 0:
                    self._tracking_error = max(self._tracking_error, float(np.abs(self.joint_positions() - Q[k]).max()))
                if self._aborted:
                    q_now = self.joint_positions()
                    self._command_arm(q_now, np.zeros(len(q_now)))  # protective stop: hold where it is
                    break
                if guarded and self._constraint is not None and i < len(ts):
                    # sealed: turn back along the probe from here (the next segment starts at its start)
                    depth = float(np.linalg.norm(self.tcp_pose()[:3, 3] - start_tip))
                    self._events.append({"t": self._sim_time, "segment": seg.name, "event": "probe_contact", "depth_m": depth})
                    i = retrace_index(Q, k)
                    guarded = False
                i += 1
        self._segment = "after_plan"
        return self._observe()

    def evaluate(self, candidate: Candidate | None = None) -> Outcome:
        """Let the world settle and measure the outcome from ground truth (see the module doc).

        Success: the task object rests inside the target region and stays (displacement and
        rotation over ``settle_time_s`` below the task's thresholds). ``forecast_error_cm``: the
        distance between ``candidate.T`` applied to the object's true initial position and its
        resting position, None when the object was never picked (nothing was placed);
        ``target_error_cm``: xy distance to the target region's centre.
        """
        if self._seed is None:
            raise RuntimeError("call reset(seed) before evaluate()")
        name = self.task.target_object
        if self._settled is None:
            self._settled = self._settle_and_measure(name)
        m = self._settled
        reason: str | None
        success = False
        notes: list[str] = []
        if not self._executed:
            reason = "grasp_failed"
            notes.append("no plan was executed")
        elif self._aborted:
            reason = "collision_during_motion"
            notes.append(self._aborted)
        elif name not in self._ever_attached:
            reason = "grasp_failed"
            if self._ever_attached:
                notes.append(f"the suction picked {', '.join(self._ever_attached)} instead of {name}")
        elif m["in_region"] and m["stable"] and self._attached is None:
            success, reason = True, None
        elif self._slipped:
            reason = "grasp_slipped"
        elif self._attached == name:
            reason = "outside_target" if not m["in_region"] else "unstable_placement"
            notes.append("the object was still held by the suction at evaluation (never released)")
        elif not m["in_region"]:
            reason = "outside_target"
        else:
            reason = "unstable_placement"
        final = np.asarray(m["final_position"])
        fc_err = None
        predicted = None
        if candidate is not None:
            T = np.asarray(candidate.T, float)
            p0 = np.asarray(self._initial[name]["position"])
            predicted = T[:3, :3] @ p0 + T[:3, 3]
            if name in self._ever_attached:  # an object never picked was not placed: no error
                fc_err = float(np.linalg.norm(predicted - final) * 100.0)
        details = {
            "task": self.task.name,
            "seed": self._seed,
            "object": name,
            "reference": self.task.reference,
            "relation": self.task.relation,
            "initial_poses": self._initial,
            "final_poses": {n: self._pose_record(n) for n in self._objects},
            "predicted_position": None if predicted is None else predicted.tolist(),
            "moved_cm": {
                n: float(np.linalg.norm(np.asarray(self._pose_record(n)["position"]) - np.asarray(self._initial[n]["position"])) * 100)
                for n in self._objects
            },
            "attached_objects": list(self._ever_attached),
            "held_at_evaluation": self._attached,
            "events": list(self._events),
            "collisions": self._collisions[:20],
            "num_collisions": len(self._collisions),
            "aborted": self._aborted,
            "in_region": m["in_region"],
            "stable": m["stable"],
            "displacement_m": m["displacement_m"],
            "rotation_deg": m["rotation_deg"],
            "final_speed_mps": m["final_speed_mps"],
            "region": m["region"],
            "sim_time_s": self._sim_time,
            "max_tracking_error_rad": self._tracking_error,
            "notes": notes,
        }
        return Outcome(
            success=success,
            failure_reason=reason,
            final_position=final,
            target_error_cm=m["target_error_cm"],
            forecast_error_cm=fc_err,
            details=details,
        )

    # ------------------------------------------------------------------ diagnostics

    def check_candidate(self, candidate: Candidate) -> dict:
        """Ground-truth what-if (diagnostic only, e.g. for an oracle selector): place the task
        object at ``candidate.T`` applied to its current pose, let it settle and apply the
        success test. It runs in a separate copy of the world synchronised to this one, so this
        world's state is left exactly as it was. Returns ``success``, ``failure_reason``,
        ``final_position``, ``target_error_cm``, ``penetration_m``, ``in_region``, ``stable``."""
        if self._seed is None:
            raise RuntimeError("call reset(seed) before check_candidate()")
        if self._constraint is not None:
            raise RuntimeError("check_candidate needs the object free (it is held by the suction)")
        if self._shadow is None:
            opts = dict(self._options, gui=False)
            self._shadow = SimEnv(task=self.task, robot=self.robot, **opts)
            self._shadow._is_shadow = True
        sh = self._shadow
        sh._sync_from(self)
        return sh._what_if(np.asarray(candidate.T, float))

    def _sync_from(self, other: "SimEnv") -> None:
        p, q = self._p, other._p
        for n, o in self._objects.items():
            ob = other._objects[n].body
            pos, orn = q.getBasePositionAndOrientation(ob)
            lin, ang = q.getBaseVelocity(ob)
            p.resetBasePositionAndOrientation(o.body, pos, orn)
            p.resetBaseVelocity(o.body, lin, ang)
        self._set_arm(other.joint_positions())
        self._clear_episode()
        self._seed = other._seed

    def _what_if(self, T_delta: np.ndarray) -> dict:
        p = self._p
        name = self.task.target_object
        o = self._objects[name]
        T = T_delta @ self.object_pose(name)
        q = Rotation.from_matrix(T[:3, :3]).as_quat()
        p.resetBasePositionAndOrientation(o.body, (T[:3, 3] + [0, 0, 0.002]).tolist(), q.tolist())
        p.resetBaseVelocity(o.body, [0, 0, 0], [0, 0, 0])
        pen = 0.0
        for other in [self.table, self.robot_id, *[x.body for x in self._objects.values() if x.body != o.body]]:
            for c in p.getClosestPoints(o.body, other, 0.0):
                pen = max(pen, -float(c[8]))
        m = self._settle_and_measure(name)
        ok = m["in_region"] and m["stable"] and pen <= self.cfg.max_penetration_m
        if ok:
            reason = None
        elif pen > self.cfg.max_penetration_m or (m["in_region"] and not m["stable"]):
            reason = "unstable_placement"
        else:
            reason = "outside_target"
        return {
            "success": bool(ok),
            "failure_reason": reason,
            "final_position": m["final_position"],
            "target_error_cm": m["target_error_cm"],
            "penetration_m": pen,
            "in_region": m["in_region"],
            "stable": m["stable"],
            "displacement_m": m["displacement_m"],
        }

    def eval_image(self) -> np.ndarray:
        """RGB (H,W,3) uint8 from the evaluation camera (not part of any Observation)."""
        rgb, _, _ = self._render(self._eval_camera, segmentation=False)
        return rgb

    def true_instance_masks(self, obs: Observation) -> list[dict[str, tuple[str, np.ndarray]]]:
        """Ground truth for the labeller stand-in (``labeller=sim``): per frame of the env's
        latest observation, object name -> (label, (H,W) bool mask of its visible pixels).
        Raises ValueError for an observation this env did not just make."""
        key = ((obs.metadata or {}).get("seed"), obs.timestamp)
        if getattr(self, "_truth_masks", None) is None or key != self._truth_key:
            raise ValueError("true_instance_masks: the observation is not the env's latest one")
        labels = {n: o.label for n, o in self._objects.items()}
        return [{n: (labels[n], m) for n, m in frame.items()} for frame in self._truth_masks]

    def ground_truth(self) -> dict:
        """World poses of every task object now: name -> {position, quat_wxyz}."""
        return {n: self._pose_record(n) for n in self._objects}

    def close(self) -> None:
        """Disconnect from the physics server."""
        if getattr(self, "_shadow", None) is not None:
            self._shadow.close()
            self._shadow = None
        if self._p is not None:
            try:
                self._p.disconnect()
            except pb.error:  # pragma: no cover
                pass
            self._p = None
        if self._tmpdir:
            shutil.rmtree(self._tmpdir, ignore_errors=True)

    def __enter__(self) -> "SimEnv":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def __del__(self) -> None:  # pragma: no cover - best effort
        try:
            self.close()
        except Exception:
            pass

    # ------------------------------------------------------------------ internals

    def _pose_record(self, name: str) -> dict:
        pos, q = self._p.getBasePositionAndOrientation(self._objects[name].body)
        return {"position": [float(v) for v in pos], "quat_wxyz": _quat_wxyz(q)}

    def _validate_plan(self, plan: Plan) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        if not isinstance(plan, Plan):
            raise ExecutionRefused(f"execute() takes a fgs_core.types.Plan, got {type(plan).__name__}")
        if plan.status != "ok":
            raise ExecutionRefused(f"refusing to execute a plan with status {plan.status!r} (only 'ok' plans run)")
        if not plan.segments:
            raise ExecutionRefused("refusing to execute a plan with no segments")
        names = list(self.robot.arm_joints)
        out = []
        prev_end: np.ndarray | None = self.joint_positions()
        for si, seg in enumerate(plan.segments):
            tr = seg.trajectory
            where = f"segment {si} ({seg.name!r})"
            if seg.gripper not in ("open", "closed"):
                raise ExecutionRefused(f"{where}: gripper must be 'open' or 'closed', got {seg.gripper!r}")
            jn = list(tr.joint_names)
            unknown = [j for j in jn if j not in names]
            if unknown or sorted(jn) != sorted(names):
                raise ExecutionRefused(f"{where}: trajectory joints {jn} must be exactly robot.arm_joints {names}")
            order = [jn.index(n) for n in names]
            t = np.asarray(tr.times, float).reshape(-1)
            P = np.asarray(tr.positions, float).reshape(len(t), -1)[:, order]
            if len(t) == 0 or not np.all(np.isfinite(P)):
                raise ExecutionRefused(f"{where}: empty trajectory or non-finite positions")
            if np.any(np.diff(t) <= 0):
                raise ExecutionRefused(f"{where}: times must be strictly increasing")
            tol = self.cfg.start_tolerance_rad
            if prev_end is not None and np.abs(P[0] - prev_end).max() > tol:
                which = "the arm's current joints" if si == 0 else "the previous segment's end"
                raise ExecutionRefused(
                    f"{where}: starts {np.abs(P[0] - prev_end).max():.3f} rad away from {which} (tolerance {tol} rad)"
                )
            vmax = self._max_vel * self.cfg.max_velocity_ratio
            if len(t) > 1:
                v = np.abs(np.diff(P, axis=0)) / np.diff(t)[:, None]
                if np.any(v > vmax):
                    i, j = np.unravel_index(np.argmax(v / vmax), v.shape)
                    raise ExecutionRefused(
                        f"{where}: joint {names[j]} moves at {v[i, j]:.2f} rad/s, above its limit {self._max_vel[j]:.2f} rad/s"
                    )
            V = None
            if tr.velocities is not None:
                V = np.asarray(tr.velocities, float).reshape(len(t), -1)[:, order]
                if np.any(np.abs(V) > vmax[None]):
                    raise ExecutionRefused(f"{where}: commanded velocities above the joints' limits")
            # resample at the physics rate, from the segment's first waypoint
            n = max(1, int(math.ceil((t[-1] - t[0]) / self.dt)))
            ts = t[0] + np.minimum(np.arange(1, n + 1) * self.dt, t[-1] - t[0])
            Q = np.stack([np.interp(ts, t, P[:, j]) for j in range(P.shape[1])], axis=1)
            if V is not None:
                QD = np.stack([np.interp(ts, t, V[:, j]) for j in range(V.shape[1])], axis=1)
            elif len(t) > 1:
                k = np.clip(np.searchsorted(t, ts, side="left"), 1, len(t) - 1)
                QD = (P[k] - P[k - 1]) / (t[k] - t[k - 1])[:, None]
            else:
                QD = np.zeros_like(Q)
            out.append((ts, Q, QD))
            prev_end = P[-1]
        return out

    def _command_gripper(self, cmd: str) -> None:
        if cmd == "closed":
            if not self._suction_on:
                self._events.append({"t": self._sim_time, "segment": self._segment, "event": "suction_on"})
            self._suction_on = True
            if self._constraint is None:
                self._try_attach()
        else:
            if self._suction_on:
                self._events.append({"t": self._sim_time, "segment": self._segment, "event": "suction_off"})
            self._suction_on = False
            if self._constraint is not None:
                self._detach("released")

    def _step(self) -> None:
        self._p.stepSimulation()
        self._sim_time += self.dt
        if self._suction_on:
            if self._constraint is None:
                self._try_attach()
            else:
                self._check_slip()
        self._check_collisions()

    def _try_attach(self) -> None:
        """Attach the first object the cup seals on: its lip touches the object (within
        ``suction_contact_distance_m`` of the tip's face), the surface on the cup's axis is
        within ``suction_seal_gap_m`` of the tip (the bellows' give) and square to the axis
        within ``suction_max_angle_deg``."""
        p = self._p
        T = self.tcp_pose()
        tip = T[:3, 3]
        axis = T[:3, :3] @ (self._tcp_offset / np.linalg.norm(self._tcp_offset))  # out of the cup
        cos_max = math.cos(math.radians(self.cfg.suction_max_angle_deg))
        reach = self.cfg.suction_cup_radius_m + 0.003
        for name, o in self._objects.items():
            touching = any(
                np.linalg.norm(np.asarray(c[5]) - tip) <= reach
                for c in p.getClosestPoints(self.robot_id, o.body, self.cfg.suction_contact_distance_m, linkIndexA=self.cup_link)
            )
            if not touching:
                continue
            # the surface on the cup's axis: at the tip itself (touching or pressed in), else
            # a ray from the cup's face along its axis
            at_tip = p.getClosestPoints(bodyA=o.body, bodyB=-1, distance=0.001, collisionShapeB=self._probe, collisionShapePositionB=tip.tolist())
            if at_tip:
                n_out = -np.asarray(at_tip[0][7], float)
            else:
                hit = p.rayTest((tip + axis * 0.0005).tolist(), (tip + axis * self.cfg.suction_seal_gap_m).tolist())[0]
                if hit[0] != o.body:
                    continue
                n_out = np.asarray(hit[4], float)
            if float(np.dot(n_out, -axis)) >= cos_max * max(float(np.linalg.norm(n_out)), 1e-9):
                self._attach(name)
                return

    def _attach(self, name: str) -> None:
        p = self._p
        o = self._objects[name]
        p.changeDynamics(o.body, -1, activationState=pb.ACTIVATION_STATE_WAKE_UP)
        cup = p.getLinkState(self.robot_id, self.cup_link, computeForwardKinematics=True)
        obj_pos, obj_q = p.getBasePositionAndOrientation(o.body)
        inv_pos, inv_q = p.invertTransform(cup[0], cup[1])
        rel_pos, rel_q = p.multiplyTransforms(inv_pos, inv_q, obj_pos, obj_q)
        cid = p.createConstraint(
            self.robot_id,
            self.cup_link,
            o.body,
            -1,
            pb.JOINT_FIXED,
            [0, 0, 0],
            parentFramePosition=rel_pos,
            childFramePosition=[0, 0, 0],
            parentFrameOrientation=rel_q,
            childFrameOrientation=[0, 0, 0, 1],
        )
        p.changeConstraint(cid, maxForce=self.cfg.suction_max_force_n)
        self._constraint, self._attached, self._attach_rel = cid, name, (np.asarray(rel_pos), rel_q)
        if name not in self._ever_attached:
            self._ever_attached.append(name)
        self._events.append({"t": self._sim_time, "segment": self._segment, "event": "attached", "object": name})

    def _detach(self, why: str) -> None:
        if self._constraint is not None:
            self._p.removeConstraint(self._constraint)
        self._events.append({"t": self._sim_time, "segment": self._segment, "event": why, "object": self._attached})
        if why == "slipped":
            self._slipped = True
        self._constraint, self._attached, self._attach_rel = None, None, None

    def _check_slip(self) -> None:
        p = self._p
        o = self._objects[self._attached]  # type: ignore[index]
        cup = p.getLinkState(self.robot_id, self.cup_link, computeForwardKinematics=True)
        obj_pos, obj_q = p.getBasePositionAndOrientation(o.body)
        inv_pos, inv_q = p.invertTransform(cup[0], cup[1])
        rel_pos, _ = p.multiplyTransforms(inv_pos, inv_q, obj_pos, obj_q)
        if np.linalg.norm(np.asarray(rel_pos) - self._attach_rel[0]) > self.cfg.slip_distance_m:  # type: ignore[index]
            self._detach("slipped")

    def _check_collisions(self) -> None:
        thr = self.cfg.collision_force_threshold_n
        target_body = self._objects[self.task.target_object].body
        held = self._objects[self._attached].body if self._attached else None
        for c in self._p.getContactPoints(bodyA=self.robot_id):
            force, other, link = float(c[9]), int(c[2]), int(c[3])
            if force < thr or other == self.robot_id:
                continue
            if link == self.cup_link and other in (target_body, held):
                continue  # the cup on the object it picks
            if other == self.table and link in self._table_exempt:
                continue
            info = self._p.getJointInfo(self.robot_id, link)[12].decode() if link >= 0 else "base"
            self._collisions.append(
                {"t": round(self._sim_time, 4), "segment": self._segment, "link": info, "other": self._body_to_name.get(other, str(other)), "force_n": round(force, 2)}
            )
            if self.cfg.stop_on_collision and not self._aborted:
                self._aborted = f"protective stop: {info} hit {self._body_to_name.get(other, other)} with {force:.1f} N during {self._segment!r}"
                self._events.append({"t": self._sim_time, "segment": self._segment, "event": "protective_stop"})
            return

    def _region(self) -> dict:
        """The target region in the world now (it moves with the reference object)."""
        ref = self._objects[self.task.reference]
        T_ref = self.object_pose(self.task.reference)
        reg = dict(self.task.region)
        margin = float(reg.get("margin", 0.0))
        if reg.get("kind"):
            out = {"kind": reg["kind"], "center": list(reg["center"]), "z_floor": reg["z_range"][0], "z_rim": reg["z_range"][1]}
            if reg["kind"] == "cylinder":
                out["radius"] = reg["radius"]
            else:
                out["half_extents"] = list(reg["half_extents"])
        else:
            it = ref.geom.interior or {}
            out = {"kind": it["kind"], "center": list(it.get("center", [0, 0])), "z_floor": it["z_floor"], "z_rim": it["z_rim"]}
            if it["kind"] == "cylinder":
                out["radius"] = max(it["radius"] - margin, 1e-3)
            else:
                out["half_extents"] = [max(h - margin, 1e-3) for h in it["half_extents"]]
        c_world = T_ref[:3, :3] @ np.array([*out["center"], out["z_floor"]]) + T_ref[:3, 3]
        out["center_world"] = c_world.tolist()
        out["T_world_ref"] = T_ref
        return out

    def _in_region(self, name: str, reg: dict) -> bool:
        o = self._objects[name]
        T_obj = self.object_pose(name)
        T_ref = reg["T_world_ref"]
        T = np.linalg.inv(T_ref) @ T_obj
        c = T[:3, 3]
        verts = o.geom.hull @ T[:3, :3].T + T[:3, 3]
        s = self.task.success
        ctr = np.asarray(reg["center"])

        def inside_xy(pts: np.ndarray, grow: float) -> np.ndarray:
            d = pts[:, :2] - ctr
            if reg["kind"] == "cylinder":
                return np.hypot(d[:, 0], d[:, 1]) <= reg["radius"] + grow
            h = np.asarray(reg["half_extents"]) + grow
            return np.all(np.abs(d) <= h, axis=1)

        if not inside_xy(c[None], 0.0)[0]:
            return False
        if s["fully_inside"] and not np.all(inside_xy(verts, s["footprint_tolerance"])):
            return False
        if self.task.relation == "inside":
            return bool(reg["z_floor"] - 0.005 <= c[2] <= reg["z_rim"] + s["rim_tolerance"])
        low = float(verts[:, 2].min())
        return bool(reg["z_floor"] - 0.01 <= low <= reg["z_floor"] + s["on_height_tolerance"])

    def _settle_and_measure(self, name: str) -> dict:
        """Free settling, then the stability window; returns the measurements of the success test."""
        p = self._p
        body = self._objects[name].body
        for _ in range(int(round(self.cfg.release_settle_s / self.dt))):
            self._step()
        p0, q0 = p.getBasePositionAndOrientation(body)
        p0 = np.asarray(p0)
        r0 = Rotation.from_quat(q0)
        disp = rot = 0.0
        for _ in range(int(round(self.cfg.settle_time_s / self.dt))):
            self._step()
            pos, q = p.getBasePositionAndOrientation(body)
            disp = max(disp, float(np.linalg.norm(np.asarray(pos) - p0)))
            rot = max(rot, float(np.degrees((Rotation.from_quat(q) * r0.inv()).magnitude())))
        v, _ = p.getBaseVelocity(body)
        speed = float(np.linalg.norm(v))
        s = self.task.success
        stable = disp <= s["max_displacement"] and rot <= s["max_rotation_deg"] and speed <= s["max_speed"]
        reg = self._region()
        final = np.asarray(p.getBasePositionAndOrientation(body)[0])
        in_region = self._in_region(name, reg)
        cw = np.asarray(reg["center_world"])
        region_json = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in reg.items() if k != "T_world_ref"}
        return {
            "in_region": bool(in_region),
            "stable": bool(stable),
            "displacement_m": disp,
            "rotation_deg": rot,
            "final_speed_mps": speed,
            "final_position": final.tolist(),
            "target_error_cm": float(np.hypot(*(final[:2] - cw[:2])) * 100.0),
            "region": region_json,
        }

    # ------------------------------------------------------------------ sensing

    def _render(self, cam, segmentation: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        view, proj = gl_matrices(cam, self.cfg.near_m, self.cfg.far_m)
        flags = 0 if segmentation else pb.ER_NO_SEGMENTATION_MASK
        _, _, rgba, zbuf, seg = self._p.getCameraImage(
            cam.width, cam.height, view, proj, renderer=pb.ER_TINY_RENDERER, flags=flags, shadow=0
        )
        rgb = np.asarray(rgba, dtype=np.uint8).reshape(cam.height, cam.width, 4)[:, :, :3].copy()
        depth = depth_from_buffer(np.asarray(zbuf, dtype=np.float32).reshape(cam.height, cam.width), self.cfg.near_m, self.cfg.far_m)
        segm = np.asarray(seg, dtype=np.int32).reshape(cam.height, cam.width) if segmentation else None
        return rgb, depth, segm

    def _calibrated_cameras(self, rng: np.random.Generator) -> list[CameraInfo]:
        """The cameras as a calibration would report them: the true poses, perturbed by
        ``calibration_noise_m``/``_deg`` (seeded per trial); exact when both are 0."""
        sm, sd = float(self.cfg.calibration_noise_m), float(self.cfg.calibration_noise_deg)
        if sm <= 0 and sd <= 0:
            return list(self._cameras)
        out = []
        for cam in self._cameras:
            dT = np.eye(4)
            dT[:3, :3] = Rotation.from_rotvec(np.radians(rng.normal(0.0, sd, 3)) if sd > 0 else np.zeros(3)).as_matrix()
            dT[:3, 3] = rng.normal(0.0, sm, 3) if sm > 0 else 0.0
            out.append(dataclasses.replace(cam, T_world_cam=cam.T_world_cam @ dT))
        return out

    def _observe(self) -> Observation:
        frames = []
        truth: list[dict[str, np.ndarray]] = []
        vocab = list(self.task.vocabulary)
        reported = getattr(self, "_reported_cameras", None) or self._cameras
        held_board = self._board is not None and self.cfg.calibration_board.tool_pose is not None
        if held_board:  # the board held by the tool: where the arm holds it now
            T = self.calibration_board_pose()
            self._p.resetBasePositionAndOrientation(self._board, T[:3, 3].tolist(), Rotation.from_matrix(T[:3, :3]).as_quat().tolist())
        for cam, cam_reported in zip(self._cameras, reported):
            rgb, depth, seg = self._render(cam)
            if self.cfg.depth_noise:
                depth = apply_depth_noise(depth, self._sensor_rng, self.cfg.depth_noise_model, fx=float(cam.K[0, 0]))
            masks = [(seg == o.body, o.label) for o in self._objects.values()]
            dets = noisy_detections(masks, vocab, self._sensor_rng, self.cfg.detection_noise_model, enabled=self.cfg.detection_noise)
            truth.append({name: seg == o.body for name, o in self._objects.items()})
            frames.append(RGBDFrame(rgb=rgb, depth=depth, camera=cam_reported, detections=dets if self.cfg.provide_masks else ()))
        robot = RobotState(joint_names=tuple(self.robot.arm_joints), positions=self.joint_positions(), gripper=1.0 if self._suction_on else 0.0)
        ws = Bounds(lower=self.task.workspace_lower.copy(), upper=self.task.workspace_upper.copy())
        synonyms = {o.label: list(o.synonyms) for o in self.task.all_objects}
        self._truth_masks = truth
        self._truth_key = (self._seed, self._sim_time)
        return Observation(
            frames=tuple(frames),
            robot=robot,
            workspace=ws,
            timestamp=self._sim_time,
            table_height=0.0,
            metadata={
                "source": "sim",
                "task": self.task.name,
                "seed": self._seed,
                "vocabulary": vocab,
                "synonyms": synonyms,
                **({"touching": list(self._touching)} if getattr(self, "_touching", None) else {}),
                # what a real arm's controller reports, for fgs calibrate --hand-eye
                **({"T_world_gripper": self.tcp_pose().tolist()} if held_board else {}),
            },
        )
