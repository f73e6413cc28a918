"""``planner=placo``: suction grasp, IK waypoints and a timed joint trajectory.

For the object ``task.object_id`` the planner proposes suction grasps from the object's
reconstructed points, carries the best reachable one by the candidate's transform to get the
place pose (``T_place = candidate.T @ T_grasp``), solves IK (placo) for the waypoints

    pre-grasp -> grasp (pressed into the surface) -> lift -> pre-place -> place (just above the
    forecast pose) -> retreat

and returns the plan as eight ``PlanSegment`` s (approach, descend, grasp, lift, transport,
lower, release, retreat), with a guarded ``probe`` after ``grasp`` for the suction tool
(``probe_depth`` further along the approach and back, ``until_contact``: the executor plays it
only when the cup has not sealed yet, and turns back once it seals). Vertical moves near the
object are Cartesian straight lines (dense IK); the free moves are joint-space lines. With ``check_collisions`` the whole path is checked
against the reconstructed scene and a colliding plan is returned as status ``collision``, never
``ok``. Expected failures are statuses with diagnostics, never exceptions.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from fgs_core.config import component_options
from fgs_core.errors import ConfigError
from fgs_core.geometry.points import beneath_surface
from fgs_core.geometry.supports import above_flat_tops
from fgs_core.types import Candidate, JointTrajectory, Plan, PlanSegment, RobotState, Scene, TaskSpec
from fgs_planners.config import PlacoPlannerConfig
from fgs_planners.grasps import Grasp, parallel_grasps, spread_suction_grasps, suction_grasps
from fgs_planners.robot_model import IKResult, RobotModel, check_robot
from fgs_planners.timing import hold, time_parameterize

# the order in which a failure is reported when several grasps fail differently
_FAILURE_ORDER = ("collision", "timeout", "goal_in_collision", "start_in_collision", "no_ik", "unreachable", "no_grasp")


class PlanFailure(Exception):
    """Internal: an expected failure of one grasp attempt (becomes a Plan status)."""

    def __init__(self, status: str, message: str, **info: Any) -> None:
        super().__init__(message)
        self.status = status
        self.info = {"message": message, **info}


@dataclass
class _Waypoints:
    names: tuple[str, ...]
    poses: dict[str, np.ndarray]
    q: dict[str, np.ndarray] = field(default_factory=dict)


def _check_rigid(T: np.ndarray) -> str | None:
    T = np.asarray(T, dtype=float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        return "candidate.T must be a finite 4x4 matrix"
    R = T[:3, :3]
    if not np.allclose(R.T @ R, np.eye(3), atol=1e-4) or np.linalg.det(R) < 0 or not np.allclose(T[3], [0, 0, 0, 1]):
        return "candidate.T is not a rigid transform (rotation not orthonormal or last row not 0 0 0 1)"
    return None


class PlacoPlanner:
    """Suction pick-and-place planning with placo IK; see the module docstring.

    ``robot`` is a ``RobotConfig`` or a dict of its fields. Distances are metres, angles
    radians unless a name ends in ``_deg``, times seconds.
    """

    name = "placo"
    config_class = PlacoPlannerConfig

    def __init__(self, robot: Mapping[str, Any] | Any = None, **options: Any) -> None:
        """``robot``: a ``RobotConfig`` or a dict of its fields; ``options``: the fields of
        ``config_class`` (``fgs_planners.config.PlacoPlannerConfig``), declared there once."""
        o = self.options = component_options(self.config_class, options, f"planner={self.name}")
        # sizes, steps and times > 0, depths and holds >= 0, the velocity scales in (0, 1]: the options' domains (fgs_planners.config)
        # The arm (placo/pinocchio, its meshes) loads on first use, in the planning stage: here
        # only its config and URDF are checked (``check_robot``), so that a wrong robot still
        # fails before the episode starts.
        self._robot = robot
        self.robot_config = check_robot(robot, o.package_dirs)
        self._model: RobotModel | None = None
        self.ik_options = dict(
            restarts=o.ik_restarts,
            max_iterations=o.ik_max_iterations,
            position_tolerance=o.ik_position_tolerance,
            orientation_tolerance=o.ik_orientation_tolerance,
        )
        if o.grasp_spread and (not o.grasp_along or not o.grasp_across):
            raise ConfigError(f"planner={self.name}: grasp_spread needs grasp_along and grasp_across (lists of fractions, e.g. [0, -0.5, 0.5])")
        self.vmax = float(self.robot_config.max_joint_velocity) * o.velocity_scale
        self.amax = float(self.robot_config.max_joint_acceleration) * o.velocity_scale
        self.collision_options = dict(
            margin=o.collision_margin,
            voxel_size=o.voxel_size,
            tool_radius=o.tool_radius,
            tool_length=o.tool_length if o.tool_length > 0 else float(np.linalg.norm(self.robot_config.tcp_offset)),
            contact_tolerance=o.contact_tolerance,
            self_filter=o.self_filter,
        )
        self.gripper = str(self.robot_config.gripper)
        if self.gripper not in ("suction", "parallel"):
            raise ConfigError(f"robot.gripper={self.gripper!r}: the planners support 'suction' and 'parallel'")
        self._home_tcp = np.zeros(3)  # set when the arm loads
        self._home_yaw = 0.0
        self.last_ik: list[IKResult] = []
        self._robot_geometry = None
        self._checker = None
        self._checker_key = None
        self._checker_scene = None

    @property
    def model(self) -> RobotModel:
        """The arm (``RobotModel``), loaded on first use with its collision geometry."""
        if self._model is None:
            self._load()
        return self._model

    def _load(self) -> None:
        model = RobotModel(self._robot, package_dirs=self.options.package_dirs)
        home_tcp = model.fk(model.home)
        self._home_tcp = home_tcp[:3, 3].copy()
        x = home_tcp[:3, 0]
        self._home_yaw = float(np.arctan2(x[1], x[0]))
        if self.options.check_collisions:  # the arm's collision geometry with the arm, before the first plan
            from fgs_planners.collision import RobotGeometry

            o = self.collision_options
            self._robot_geometry = RobotGeometry(model, tool_radius=o["tool_radius"], tool_length=o["tool_length"], gripper=self.gripper)
        self._model = model

    # ------------------------------------------------------------------ helpers
    @property
    def joint_names(self) -> tuple[str, ...]:
        return self.model.joint_names

    def _start_q(self, robot_state: RobotState | None) -> np.ndarray:
        if robot_state is None:
            return self.model.home.copy()
        names = list(robot_state.joint_names)
        pos = np.asarray(robot_state.positions, dtype=float)
        if len(names) != len(pos):
            raise PlanFailure("invalid_input", f"robot_state has {len(names)} joint names but {len(pos)} positions")
        missing = [j for j in self.joint_names if j not in names]
        if missing:
            raise PlanFailure("invalid_input", f"robot_state lacks joint(s) {missing}; it has {names}")
        q = np.array([pos[names.index(j)] for j in self.joint_names])
        if not np.all(np.isfinite(q)):
            raise PlanFailure("invalid_input", "robot_state has non-finite joint positions")
        if not self.model.within_limits(q, tol=1e-3):
            raise PlanFailure("invalid_input", f"robot_state {np.round(q, 3).tolist()} is outside the joint limits")
        return np.clip(q, self.model.lower, self.model.upper)

    def _natural_yaw(self, p_world: np.ndarray) -> float:
        """Tool yaw for a top-down pose at ``p_world``: the home tool orientation turned with the base."""
        model = self.model  # loads the arm (and the home pose) on first use
        p_base = np.linalg.solve(model.T_world_base, np.append(p_world, 1.0))[:3]
        home_tcp = np.linalg.solve(self.model.T_world_base, np.append(self._home_tcp, 1.0))[:3]
        # the turn of the first joint that brings the home TCP's bearing onto the target's
        turn = float(np.arctan2(p_base[1], p_base[0]) - np.arctan2(home_tcp[1], home_tcp[0]))
        return self._home_yaw + turn

    def _ik(self, target: np.ndarray, seed: np.ndarray, name: str, rng: np.random.Generator, restarts: int | None = None) -> np.ndarray:
        opts = dict(self.ik_options)
        if restarts is not None:
            opts["restarts"] = restarts
        res = self.model.ik(target, seed, rng=rng, **opts)
        self.last_ik.append(res)
        if not res.ok:
            status = "unreachable" if res.position_error > self.options.unreachable_distance else "no_ik"
            raise PlanFailure(
                status,
                f"no IK solution for the {name} pose",
                waypoint=name,
                position_error_m=res.position_error,
                orientation_error_rad=res.orientation_error,
                target=target,
            )
        return res.q

    def _cartesian(self, T_a: np.ndarray, T_b: np.ndarray, q_a: np.ndarray, name: str, rng: np.random.Generator) -> np.ndarray:
        """Joint path (M,n) along the straight TCP line from T_a to T_b: positions interpolated
        every ``cartesian_step`` with T_b's orientation (the callers' T_a has the same one), IK
        seeded by the previous point; a jump above ``max_joint_step`` is a failure."""
        dist = float(np.linalg.norm(T_b[:3, 3] - T_a[:3, 3]))
        n = max(2, int(np.ceil(dist / self.options.cartesian_step)) + 1)
        path = [q_a]
        q = q_a
        for k in range(1, n):
            s = k / (n - 1)
            T = T_b.copy()
            T[:3, 3] = (1 - s) * T_a[:3, 3] + s * T_b[:3, 3]
            q_new = self._ik(T, q, f"{name} (step {k}/{n - 1})", rng, restarts=0)
            jump = float(np.max(np.abs(q_new - q)))
            if jump > self.options.max_joint_step:
                raise PlanFailure("no_ik", f"the {name} line jumps {jump:.2f} rad between IK steps", waypoint=name)
            path.append(q_new)
            q = q_new
        return np.array(path)

    # ------------------------------------------------------------------ waypoints
    def _waypoints(self, grasp: Grasp, T: np.ndarray) -> _Waypoints:
        Tg = grasp.T_world_tcp
        approach = Tg[:3, 2]
        up = np.array([0.0, 0.0, 1.0])
        pre_grasp = Tg.copy()
        pre_grasp[:3, 3] = Tg[:3, 3] - approach * self.options.pregrasp_height
        grasp_pose = Tg.copy()
        if self.gripper == "suction":  # press the cup onto the surface; jaws close where they are
            grasp_pose[:3, 3] = Tg[:3, 3] + approach * self.options.press_depth
        lift = grasp_pose.copy()
        lift[:3, 3] = grasp_pose[:3, 3] + up * self.options.lift_height
        # the object is carried as it was held at the (pressed) grasp pose, so the place is that
        # pose moved by T, raised by the release gap
        place_held = T @ grasp_pose
        place = place_held.copy()
        place[:3, 3] = place_held[:3, 3] + up * self.options.place_gap
        pre_place = place.copy()
        pre_place[:3, 3] = place[:3, 3] + up * self.options.lift_height
        retreat = place.copy()
        retreat[:3, 3] = place[:3, 3] - place[:3, 2] * self.options.retreat_height
        names = ("pre_grasp", "grasp", "lift", "pre_place", "place", "retreat")
        return _Waypoints(names, dict(zip(names, (pre_grasp, grasp_pose, lift, pre_place, place, retreat))))

    def _probe(self, grasp_pose: np.ndarray, q_grasp: np.ndarray, floor_z: float, checker, rng: np.random.Generator) -> tuple[JointTrajectory | None, dict]:
        """The guarded probe after the grasp: the Cartesian line ``probe_depth`` further along
        the approach axis, out and back (``PlanSegment.until_contact``). It stops short of the
        lower half of the object (``floor_z``: the object's bottom, m) so a probe that finds
        nothing cannot press the object into its support; a probe whose line has no IK or
        collides is left out (``None``) rather than failing the plan."""
        if self.gripper != "suction" or self.options.probe_depth <= 0:
            return None, {}
        approach = grasp_pose[:3, 2]
        down = max(float(-approach[2]), 1e-6)  # vertical share of the approach direction
        room = 0.5 * (float(grasp_pose[2, 3]) + self.options.press_depth * down - floor_z) - self.options.press_depth * down
        depth = min(self.options.probe_depth, room / down)
        if depth < 0.002:
            return None, {"probe": "left out: the object is too thin to probe", "probe_depth_m": 0.0}
        end = grasp_pose.copy()
        end[:3, 3] = grasp_pose[:3, 3] + approach * depth
        try:
            path = self._cartesian(grasp_pose, end, q_grasp, "probe", rng)
            self._validate(checker, path, "approach_object", "probe")
        except PlanFailure as f:
            return None, {"probe": f"left out: {f}", "probe_depth_m": 0.0}
        s = self.options.probe_velocity_scale
        out = time_parameterize(path, self.joint_names, self.vmax * s, self.amax * s, self.options.dt)
        t, q, v = np.asarray(out.times), np.asarray(out.positions), np.asarray(out.velocities)
        back = t[-1] + (t[-1] - t[::-1])[1:]
        traj = JointTrajectory(out.joint_names, np.concatenate([t, back]), np.concatenate([q, q[::-1][1:]]), np.concatenate([v, -v[::-1][1:]]))
        return traj, {"probe_depth_m": depth}

    # ------------------------------------------------------------------ collision hooks
    def _make_checker(self, scene: Scene, task: TaskSpec, q0: np.ndarray):
        if not self.options.check_collisions:
            return None
        from fgs_planners.collision import RobotGeometry, SceneCollisionChecker

        key = (id(scene), task.object_id, tuple(task.reference_ids), np.round(q0, 4).tobytes())
        if self._checker is not None and self._checker_key == key and self._checker_scene is scene:
            return self._checker
        if self._robot_geometry is None:
            o = self.collision_options
            self._robot_geometry = RobotGeometry(self.model, tool_radius=o["tool_radius"], tool_length=o["tool_length"], gripper=self.gripper)
        o = self.collision_options
        checker = SceneCollisionChecker(
            self._robot_geometry, scene, task, margin=o["margin"], voxel_size=o["voxel_size"],
            contact_tolerance=o["contact_tolerance"], start_q=q0, self_filter=o["self_filter"],
            carried_trim=self.options.carried_trim_m,
        )
        self._checker, self._checker_key, self._checker_scene = checker, key, scene
        return checker

    def _connect(self, checker, q_a: np.ndarray, q_b: np.ndarray, mode: str, name: str) -> tuple[np.ndarray, dict]:
        """A collision-free joint path from q_a to q_b (the straight joint line here)."""
        path = np.array([q_a, q_b])
        if checker is not None:
            bad = checker.first_invalid(path, mode, self.options.collision_resolution)
            if bad is not None:
                raise PlanFailure("collision", f"the straight joint path of {name} collides", segment=name, **bad)
        return path, {"method": "joint_line"}

    def _validate(self, checker, path: np.ndarray, mode: str, name: str) -> None:
        if checker is None:
            return
        bad = checker.first_invalid(path, mode, self.options.collision_resolution)
        if bad is not None:
            raise PlanFailure("collision", f"the {name} segment collides", segment=name, **bad)

    # ------------------------------------------------------------------ planning
    def _plan_grasp(self, grasp: Grasp, T: np.ndarray, q0: np.ndarray, checker, rng: np.random.Generator,
                    floor_z: float = -np.inf) -> tuple[list[PlanSegment], dict]:
        wp = self._waypoints(grasp, T)
        P = wp.poses
        # IK for the main waypoints first (cheap rejection of unreachable grasps and places)
        ik_start = len(self.last_ik)
        q_pre = self._ik(P["pre_grasp"], q0, "pre_grasp", rng)
        q_grasp_seed = self._ik(P["grasp"], q_pre, "grasp", rng)
        q_lift_seed = self._ik(P["lift"], q_grasp_seed, "lift", rng)
        q_pre_place = self._ik(P["pre_place"], q_lift_seed, "pre_place", rng)
        q_place_seed = self._ik(P["place"], q_pre_place, "place", rng)
        self._ik(P["retreat"], q_place_seed, "retreat", rng)
        waypoint_ik = self.last_ik[ik_start:]
        if checker is not None:
            checker.set_grasp(P["grasp"])
            checker.set_place(P["place"])
            for name, q, mode in (("pre_grasp", q_pre, "free"), ("pre_place", q_pre_place, "carry")):
                bad = checker.first_invalid(np.array([q]), mode, self.options.collision_resolution)
                if bad is not None:
                    raise PlanFailure("goal_in_collision", f"the {name} configuration collides", waypoint=name, **bad)
        # Cartesian lines near the object, dense IK seeded along the line
        descend = self._cartesian(P["pre_grasp"], P["grasp"], q_pre, "descend", rng)
        q_grasp = descend[-1]
        lift = self._cartesian(P["grasp"], P["lift"], q_grasp, "lift", rng)
        q_lift = lift[-1]
        lower = self._cartesian(P["pre_place"], P["place"], q_pre_place, "lower", rng)
        q_place = lower[-1]
        retreat = self._cartesian(P["place"], P["retreat"], q_place, "retreat", rng)
        self._validate(checker, descend, "approach_object", "descend")
        self._validate(checker, lift, "lift_object", "lift")
        self._validate(checker, lower, "lower_object", "lower")
        self._validate(checker, retreat, "release_object", "retreat")
        # its own random stream, so adding the probe leaves the rest of the plan as it was
        probe, probe_info = self._probe(P["grasp"], q_grasp, floor_z, checker, np.random.default_rng(self.options.seed + 1))
        # free moves
        approach, info_a = self._connect(checker, q0, q_pre, "free", "approach")
        transport, info_t = self._connect(checker, q_lift, q_pre_place, "carry", "transport")
        names = self.joint_names
        tp = lambda path, stop=False: time_parameterize(path, names, self.vmax, self.amax, self.options.dt, stop_at_vertices=stop)  # noqa: E731
        segments = [
            PlanSegment("approach", tp(approach, stop=len(approach) > 2), "open"),
            PlanSegment("descend", tp(descend), "open"),
            PlanSegment("grasp", hold(q_grasp, names, self.options.grasp_hold_s, self.options.dt), "closed"),
            *([PlanSegment("probe", probe, "closed", until_contact=True)] if probe is not None else []),
            PlanSegment("lift", tp(lift), "closed"),
            PlanSegment("transport", tp(transport, stop=len(transport) > 2), "closed"),
            PlanSegment("lower", tp(lower), "closed"),
            PlanSegment("release", hold(q_place, names, self.options.release_hold_s, self.options.dt), "open"),
            PlanSegment("retreat", tp(retreat), "open"),
        ]
        info = {
            "waypoints": {n: P[n] for n in wp.names},
            "waypoint_q": {"pre_grasp": q_pre, "grasp": q_grasp, "lift": q_lift, "pre_place": q_pre_place, "place": q_place, "retreat": retreat[-1]},
            "waypoint_ik_ms": [1e3 * r.time_s for r in waypoint_ik],
            "approach": info_a,
            "transport": info_t,
            **probe_info,
        }
        return segments, info

    def _grasps(self, pts: np.ndarray, obstacles: np.ndarray | None, scene: Scene) -> list[Grasp]:
        """Ranked grasps of the object's points for the configured gripper."""
        yaw = self._natural_yaw(np.median(pts, axis=0))
        if self.gripper == "parallel":
            grasps = parallel_grasps(pts, obstacles, yaw=yaw, max_opening=self.options.max_opening, finger_depth=self.options.finger_depth,
                                     finger_clearance=self.options.finger_clearance, floor=scene.table_height, tilts_deg=self.options.tilts_deg)
        elif self.options.grasp_spread:
            o = self.options
            grasps = spread_suction_grasps(pts, obstacles, yaw=yaw, along=o.grasp_along, across=o.grasp_across,
                                           tilts_deg=o.tilts_deg, tilt_directions=o.tilt_directions,
                                           contact_radius=o.contact_radius, z_percentile=o.z_percentile,
                                           tool_radius=self.collision_options["tool_radius"] + self.collision_options["margin"],
                                           tool_length=self.collision_options["tool_length"],
                                           wrist_radius=o.grasp_wrist_radius, offset_cost=o.grasp_offset_cost)
        else:
            grasps = suction_grasps(pts, obstacles, yaw=yaw, tilts_deg=self.options.tilts_deg, tilt_directions=self.options.tilt_directions,
                                    contact_radius=self.options.contact_radius, z_percentile=self.options.z_percentile)
        return grasps[: self.options.max_grasps]

    def waypoints_feasible(self, scene: Scene, task: TaskSpec, candidate: Candidate, robot_state: RobotState | None = None) -> dict:
        """Whether some grasp has IK solutions for all six waypoints whose configurations are
        collision-free (the object attached from the lift on, checked strictly at the place).
        A diagnostic for benchmarks: the planner should find a plan for such candidates."""
        rng = np.random.default_rng(self.options.seed)
        try:
            q0 = self._start_q(robot_state)
            pts = np.asarray(scene.object(task.object_id).points, dtype=float).reshape(-1, 3)
        except (PlanFailure, KeyError) as exc:
            return {"feasible": False, "reason": str(exc)}
        if len(pts) == 0 or _check_rigid(candidate.T):
            return {"feasible": False, "reason": "invalid input"}
        others = [np.asarray(o.points, dtype=float).reshape(-1, 3) for o in scene.objects if o.id != task.object_id and len(o.points)]
        grasps = self._grasps(pts, np.vstack(others) if others else None, scene)
        checker = self._make_checker(scene, task, q0) if self.options.check_collisions else None
        modes = {"pre_grasp": "free", "grasp": "approach_object", "lift": "carry", "pre_place": "carry", "place": "carry", "retreat": "release_object"}
        reasons = []
        for g in grasps:
            wp = self._waypoints(g, candidate.release_transform())
            q = q0
            try:
                qs = {}
                for name in wp.names:
                    q = qs[name] = self._ik(wp.poses[name], q, name, rng)
                if checker is not None:
                    checker.set_grasp(wp.poses["grasp"])
                    checker.set_place(wp.poses["place"])
                    for name, qq in qs.items():
                        bad = checker.first_invalid(np.array([qq]), modes[name])
                        if bad is not None:
                            raise PlanFailure("goal_in_collision", f"{name} collides", waypoint=name)
            except PlanFailure as f:
                reasons.append(f"{g.kind}: {f}")
                continue
            return {"feasible": True, "grasp": g.kind}
        return {"feasible": False, "reason": "; ".join(reasons[:3])}

    def robot_surface(self, robot: RobotState, spacing_m: float = 0.01, geometry: str = "visual") -> tuple[np.ndarray, np.ndarray]:
        """The arm's visible surface at the joint state ``robot`` (``fgs_core.interfaces.RobotSurface``)."""
        try:
            q = self._start_q(robot)
        except PlanFailure as exc:
            raise ConfigError(f"planner={self.name}: cannot place the arm's surface: {exc}") from None
        return self.model.surface(q, spacing_m, geometry)

    def plan(self, scene: Scene, task: TaskSpec, candidate: Candidate, robot_state: RobotState | None = None) -> Plan:
        """Plan the pick of ``task.object_id`` and its place at ``candidate.T``; see the module docstring."""
        _ = self.model  # the arm loads on the first plan, outside its time limit (max_planning_time_s)
        t0 = time.perf_counter()
        self.last_ik = []
        rng = np.random.default_rng(self.options.seed)
        diagnostics: dict[str, Any] = {"planner": self.name, "robot": self.robot_config.name}
        attempts: list[dict] = []

        def finish(status: str, **kw: Any) -> Plan:
            diagnostics["attempts"] = attempts
            ik_ms = [1e3 * r.time_s for r in self.last_ik]
            diagnostics["ik_calls"] = len(ik_ms)
            diagnostics["ik_ms_median"] = float(np.median(ik_ms)) if ik_ms else None
            diagnostics["ik_ms_total"] = float(np.sum(ik_ms)) if ik_ms else 0.0
            diagnostics["planning_time_s"] = time.perf_counter() - t0
            return Plan(status=status, diagnostics=diagnostics, **kw)

        try:
            q0 = self._start_q(robot_state)
            obj_id = candidate.object_id if candidate is not None else task.object_id
            if task.object_id != obj_id:
                raise PlanFailure("invalid_input", f"candidate moves {obj_id!r} but the task moves {task.object_id!r}")
            try:
                obj = scene.object(obj_id)
            except KeyError as exc:
                raise PlanFailure("invalid_input", str(exc.args[0]) if exc.args else str(exc)) from None
            pts = np.asarray(obj.points, dtype=float).reshape(-1, 3)
            pts = pts[np.all(np.isfinite(pts), axis=1)]
            if len(pts) == 0:
                raise PlanFailure("invalid_input", f"object {obj_id!r} has no reconstructed points")
            msg = _check_rigid(candidate.T)
            if msg:
                raise PlanFailure("invalid_input", msg)
            T = candidate.release_transform()
            others = [np.asarray(o.points, dtype=float).reshape(-1, 3)[~above_flat_tops(o.points, o.supports)]
                      for o in scene.objects if o.id != obj_id and len(o.points)]
            obstacles = np.vstack(others) if others else None
            if obstacles is not None and len(pts):  # the object's own surface at a neighbour's mask edge is no obstacle
                obstacles = obstacles[~beneath_surface(obstacles, pts, self.options.voxel_size)]
            grasps = self._grasps(pts, obstacles, scene)
            floor_z = float(np.percentile(pts[:, 2], 5))  # the object's bottom, for the probe's depth
            if not grasps:
                why = f"wider than the gripper's opening of {self.options.max_opening} m" if self.gripper == "parallel" else "no top surface found"
                raise PlanFailure("no_grasp", f"no {self.gripper} grasp on object {obj_id!r} ({why})")
            checker = self._make_checker(scene, task, q0)
            if checker is not None:
                diagnostics["self_filtered_boxes"] = dict(checker.self_filtered)
                if checker.carried_trimmed:
                    diagnostics["carried_points_trimmed"] = checker.carried_trimmed
                if checker.neighbour_points_given:
                    diagnostics["neighbour_points_given"] = checker.neighbour_points_given
                bad = checker.first_invalid(np.array([q0]), "free", self.options.collision_resolution)
                if bad is not None:
                    raise PlanFailure("start_in_collision", "the start configuration collides with the scene", **bad)
        except PlanFailure as f:
            diagnostics.update(f.info)
            return finish(f.status)

        for i, g in enumerate(grasps):
            if time.perf_counter() - t0 > self.options.max_planning_time_s:
                attempts.append({"grasp": i, "kind": g.kind, "status": "timeout",
                                 "message": f"planning time limit of {self.options.max_planning_time_s} s reached before this grasp"})
                break
            ta = time.perf_counter()
            try:
                segments, info = self._plan_grasp(g, T, q0, checker, rng, floor_z=floor_z)
            except PlanFailure as f:
                attempts.append({"grasp": i, "kind": g.kind, "tilt_deg": float(np.rad2deg(g.tilt)), "clearance_m": g.clearance,
                                 "status": f.status, "time_s": time.perf_counter() - ta, **f.info})
                continue
            attempts.append({"grasp": i, "kind": g.kind, "tilt_deg": float(np.rad2deg(g.tilt)), "clearance_m": g.clearance,
                             "status": "ok", "time_s": time.perf_counter() - ta})
            diagnostics.update(
                grasp={"index": i, "kind": g.kind, "gripper": self.gripper, "opening_m": g.info.get("opening"), "contact": g.contact, "normal": g.normal, "tilt_deg": float(np.rad2deg(g.tilt)),
                       "clearance_m": g.clearance, "T_world_tcp_contact": g.T_world_tcp},
                **info,
            )
            return finish("ok", segments=tuple(segments), grasp_pose=info["waypoints"]["grasp"], place_pose=info["waypoints"]["place"])
        statuses = [a["status"] for a in attempts]
        status = next((s for s in _FAILURE_ORDER if s in statuses), "no_grasp")
        first = next(a for a in attempts if a["status"] == status)
        diagnostics["message"] = f"no grasp of {obj_id!r} could be planned ({len(attempts)} tried): {first.get('message', status)}"
        return finish(status)
