"""``env=sim``: a PyBullet table-top world with a suction-tool arm, RGB-D cameras and a task.

World: z up, metres; the table top is the plane z = 0; the robot's base link at the robot
config's base pose; objects of the task placed on the table by the trial's seed. The suction
cup is a link of the arm on ``robot.tool_frame`` whose tip is ``robot.tcp_offset``; it
attaches an object by a fixed constraint only when its tip touches that object while the
gripper is commanded ``"closed"`` (as the Ravens benchmark does), and lets go on ``"open"``.
Nothing is ever teleported during an episode (``check_candidate`` is a diagnostic that saves
and restores the world). Cameras: OpenCV convention, intrinsics ``K`` in pixels.

``SimEnv`` is the episode (reset, execute, the arm's state) composed of one module per job:
``world`` (building the world), ``camera_rig`` (sensing), ``suction`` (the tool),
``plan_check`` (what a plan must satisfy before anything moves), ``judge`` (the success test)
and ``what_if`` (the ground-truth what-ifs of diagnostics).
"""

from __future__ import annotations

import dataclasses
import math
import os
import shutil
from typing import Any, Mapping

import numpy as np

from fgs_core.extras import import_quietly

pb = import_quietly("pybullet", "env=sim needs PyBullet: install it with `pip install forecast-gs[sim]`")  # first import: no build line

from fgs_core.app.trajectory import retrace_index
from fgs_core.config import RobotConfig
from fgs_core.errors import ConfigError
from fgs_core.types import Observation, Plan
from fgs_sim.camera_rig import CameraRig
from fgs_sim.config import CalibrationBoardConfig, ClutterConfig, DepthNoiseConfig, DetectionNoiseConfig, SimEnvConfig
from fgs_sim.goals import GoalJudging
from fgs_sim.judge import SuccessJudging
from fgs_sim.plan_check import ExecutionRefused, PlanChecking
from fgs_sim.sensing import camera_info, look_at, ring_camera_poses
from fgs_sim.suction import SuctionGripper
from fgs_sim.task import TaskDef, parse_task, place_in_contact, sample_layout
from fgs_sim.what_if import WhatIfs
from fgs_sim.world import WorldBuilding, _pose_matrix

__all__ = ["SimEnv", "ExecutionRefused"]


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
        ("clutter", ClutterConfig),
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


class SimEnv(WorldBuilding, CameraRig, SuctionGripper, PlanChecking, SuccessJudging, WhatIfs, GoalJudging):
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

    def _goal_has_room(self, layout: dict) -> bool:
        from fgs_sim.goal_room import goal_has_room

        return goal_has_room(
            self.task, layout, {n: o.footprint for n, o in self._objects.items()}, {n: o.geom.hull for n, o in self._objects.items()},
            cameras={c.name: c.T_world_cam for c in self._cameras},
        )

    # ------------------------------------------------------------------ env=sim_clutter

    def _draw_cameras(self, seed: int) -> None:
        """The trial's cameras (``clutter.camera_*``), replacing the fixed ring."""
        from fgs_sim.clutter import draw_cameras

        poses, self._camera_records = draw_cameras(self.cfg.clutter, self.cfg.camera_azimuths_deg[: self.cfg.num_cameras], np.random.default_rng([seed, 4]))
        self._cameras = [camera_info(f"cam{i}", T, self.cfg.image_width, self.cfg.image_height, self.cfg.camera_fov_deg) for i, T in enumerate(poses)]

    def _draw_clutter(self, seed: int, layout: dict, footprints: dict):
        """The trial's clutter (``fgs_sim.clutter.draw_clutter``), its bodies added to the world."""
        from fgs_sim.clutter import draw_clutter
        from fgs_sim.goal_room import goal_has_room
        from fgs_sim.shapes import build_shape, footprint

        def build_geom(spec):
            g = build_shape(spec.shape, spec.color)
            return g, footprint(g)

        hulls = {n: o.geom.hull for n, o in self._objects.items()}

        def room(cl, geo) -> bool:
            lay = dict(layout)
            lay.update({n: (x, y, yaw) for n, (x, y, _, yaw) in cl.poses.items()})
            fps = dict(footprints)
            fps.update({n: geo[n][1] for n in cl.poses})
            hs = dict(hulls)
            hs.update({n: geo[n][0].hull for n in cl.poses})
            return goal_has_room(self.task, lay, fps, hs, cameras={c.name: c.T_world_cam for c in self._cameras})

        folder = os.path.join(self._scratch(), "textures")
        cl = draw_clutter(self.task, layout, footprints, {n: o.geom for n, o in self._objects.items()}, self.cfg.clutter,
                          np.random.default_rng([seed, 5]), folder, build_geom, room=room if self.cfg.require_goal_room else None)
        self._clutter_specs = list(cl.specs)
        self._add_clutter(cl.specs, cl.geoms)
        return cl

    def _verify_pairs(self, designed: list[dict]) -> list[dict]:
        """The pairs as they came to rest: each designed pair with its measured gap (m) and
        whether it ``holds`` (stacked: in contact, the top's lowest point above the bottom's top
        less 1 cm; inside: the content's centre within the container's box and below its rim;
        touching, same_colour: within 5 mm), then every other pair of objects within 3 mm as
        ``touching`` (``designed`` false)."""
        p = self._p

        def gap(a: str, b: str) -> float | None:
            pts = p.getClosestPoints(self._objects[a].body, self._objects[b].body, 0.02)
            return float(min(c[8] for c in pts)) if pts else None

        def aabb(n: str):
            lo, hi = p.getAABB(self._objects[n].body)
            return np.asarray(lo), np.asarray(hi)

        out, listed = [], set()
        for rec in designed:
            a, b = rec["pair"]
            g = gap(a, b)
            (alo, ahi), (blo, bhi) = aabb(a), aabb(b)
            if rec["kind"] == "stacked":
                holds = g is not None and g <= 0.003 and blo[2] >= ahi[2] - 0.01
            elif rec["kind"] == "inside":
                c = (blo + bhi) / 2
                holds = bool(np.all(c[:2] >= alo[:2]) and np.all(c[:2] <= ahi[:2]) and blo[2] < ahi[2])
            else:
                holds = g is not None and g <= 0.005
            out.append({"pair": [a, b], "kind": rec["kind"], "gap_m": None if g is None else round(g, 5), "holds": bool(holds), "designed": True})
            listed.add(frozenset((a, b)))
        names = list(self._objects)
        for i, a in enumerate(names):
            for b in names[i + 1 :]:
                if frozenset((a, b)) in listed:
                    continue
                g = gap(a, b)
                if g is not None and g <= 0.003:
                    out.append({"pair": [a, b], "kind": "touching", "gap_m": round(g, 5), "holds": True, "designed": False})
        return out

    def _clutter_workspace(self):
        """The observation's workspace on the cluttered table: the task's box, reaching
        ``clutter.workspace_pad_m`` beyond the table's far and side edges and
        ``workspace_pad_below_m`` below its top."""
        cc = self.cfg.clutter
        lo, hi = self.task.workspace_lower.copy(), self.task.workspace_upper.copy()
        pad = float(cc.workspace_pad_m)
        hi[0] = max(hi[0], cc.table_x[1] + pad)
        lo[1] = min(lo[1], cc.table_y[0] - pad)
        hi[1] = max(hi[1], cc.table_y[1] + pad)
        lo[2] = min(lo[2], -float(cc.workspace_pad_below_m))
        return lo, hi

    def _clutter_metadata(self) -> dict:
        cc = self.cfg.clutter
        specs = getattr(self, "_clutter_specs", [])
        return {
            "pairs": [dict(r) for r in (self._pairs or [])],
            "clutter": [s.name for s in specs],
            "labels": {n: o.label for n, o in self._objects.items()},
            "materials": {s.name: s.material for s in specs if s.material},
            "table": {"height": 0.0, "x": list(cc.table_x), "y": list(cc.table_y)},
            "cameras_drawn": [dict(r, name=c.name) for r, c in zip(getattr(self, "_camera_records", []), self._cameras)],
        }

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
        clutter_on = self.cfg.clutter.enabled
        if clutter_on:  # the trial's cameras first: the goal's room may be judged in a camera's frame
            self._draw_cameras(seed)
        rng = np.random.default_rng([seed, 0])
        footprints = {n: o.footprint for n, o in self._objects.items()}
        layout = sample_layout(self.task, footprints, rng, accept=self._goal_has_room if self.cfg.require_goal_room else None)
        self._touching: list[dict] = []
        if self.cfg.touching_pairs:
            layout, self._touching = place_in_contact(self.task, footprints, layout, self.cfg.touching_pairs, gap=self.cfg.touching_gap_m)
        clutter = self._draw_clutter(seed, layout, footprints) if clutter_on else None
        if self.task.start_on:  # objects that start on another (fgs_sim.goals): on its top
            layout = self._start_on_layout(layout)
        for name, (x, y, yaw) in layout.items():
            o = self._objects[name]
            z = -o.geom.z_min + 0.001
            if name in self.task.start_on:
                z += self._start_height(name)
            p.resetBasePositionAndOrientation(o.body, [x, y, z], p.getQuaternionFromEuler([0, 0, yaw]))
            p.resetBaseVelocity(o.body, [0, 0, 0], [0, 0, 0])
        if clutter is not None:
            for name, (x, y, z, yaw) in clutter.poses.items():
                p.resetBasePositionAndOrientation(self._objects[name].body, [x, y, z], p.getQuaternionFromEuler([0, 0, yaw]))
        self._set_arm(self._home)
        for _ in range(int(round(self.cfg.reset_settle_s / self.dt))):
            p.stepSimulation()
        self._pairs = self._verify_pairs(clutter.pairs) if clutter is not None else None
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


    # ------------------------------------------------------------------ diagnostics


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


    def _step(self) -> None:
        self._p.stepSimulation()
        self._sim_time += self.dt
        if self._suction_on:
            if self._constraint is None:
                self._try_attach()
            else:
                self._check_slip()
        self._check_collisions()


    def _check_collisions(self) -> None:
        thr = self.cfg.collision_force_threshold_n
        target_body = self._objects[self.task.target_object].body
        held = self._objects[self._attached].body if self._attached else None
        goal_bodies = self._goal_bodies() if self.task.goals else ()  # several goals (fgs_sim.goals): each one's object is picked
        for c in self._p.getContactPoints(bodyA=self.robot_id):
            force, other, link = float(c[9]), int(c[2]), int(c[3])
            if force < thr or other == self.robot_id:
                continue
            if link == self.cup_link and (other in (target_body, held) or other in goal_bodies):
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


    # ------------------------------------------------------------------ sensing


