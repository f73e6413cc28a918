"""The arm as the planners see it: a URDF loaded through placo/pinocchio, placed in the world,
with a tool centre point (TCP) frame added on the tool frame.

Frames: ``T_world_base`` places the URDF's root link in the world (``RobotConfig.base_xyz`` and
``base_rpy``, extrinsic xyz). The TCP frame is ``tool_frame`` translated by ``tcp_offset``
(metres, in the tool frame); every pose this module takes or returns is a 4x4 world pose of the
TCP unless a name says otherwise. Joint vectors are in ``RobotConfig.arm_joints`` order, radians.
"""

from __future__ import annotations

import dataclasses
import os
import re
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np
from scipy.spatial.transform import Rotation

from fgs_core.config import RobotConfig, resolve_urdf
from fgs_core.errors import ConfigError

TCP_FRAME = "fgs_tcp"


def placo_module() -> Any:
    """The ``placo`` module (it brings pinocchio), imported on first use: the planners are built
    without it and load the arm in the planning stage. An ImportError naming the extra when missing."""
    try:
        import placo
    except ImportError as exc:  # pragma: no cover - exercised only without the extra
        raise ImportError("fgs_planners needs placo and pinocchio: pip install forecast-gs[planning]") from exc
    return placo


def robot_config_from(robot: RobotConfig | Mapping[str, Any] | None) -> RobotConfig:
    """Accept a ``RobotConfig``, a dict of its fields (as Hydra passes it) or None (the default arm)."""
    if robot is None:
        return RobotConfig()
    if isinstance(robot, RobotConfig):
        return robot
    if not isinstance(robot, Mapping):
        raise ConfigError(f"robot must be a mapping of RobotConfig fields, got {type(robot).__name__}")
    valid = {f.name for f in dataclasses.fields(RobotConfig)}
    unknown = sorted(set(robot) - valid)
    if unknown:
        raise ConfigError(f"robot config: unknown field(s) {unknown}; valid fields: {sorted(valid)}")
    return RobotConfig(**{k: (list(v) if isinstance(v, (list, tuple)) else v) for k, v in robot.items()})


def _check_fields(cfg: RobotConfig) -> None:
    if len(cfg.tcp_offset) != 3:
        raise ConfigError(f"robot.tcp_offset must have 3 values (metres), got {cfg.tcp_offset!r}")
    if len(cfg.base_xyz) != 3 or len(cfg.base_rpy) != 3:
        raise ConfigError("robot.base_xyz and robot.base_rpy must have 3 values each")
    if float(cfg.max_joint_velocity) <= 0 or float(cfg.max_joint_acceleration) <= 0:
        raise ConfigError("robot.max_joint_velocity and robot.max_joint_acceleration must be > 0")


def _missing_joints(cfg: RobotConfig, movable: Sequence[str], urdf_path: str) -> None:
    missing = [j for j in cfg.arm_joints if j not in movable]
    if missing:
        raise ConfigError(f"robot.arm_joints: {missing} not in {os.path.basename(urdf_path)}; its movable joints: {list(movable)}")


def check_robot(robot: RobotConfig | Mapping[str, Any] | None, package_dirs: Sequence[str] = ()) -> RobotConfig:
    """The robot's config, checked without loading the arm (no placo, no meshes): its fields,
    that its URDF can be read and has the tool frame and every arm joint as a movable joint.
    ``RobotModel`` checks the rest (joint limits, the home configuration) when it loads the arm.
    Raises ``ConfigError``."""
    cfg = robot_config_from(robot)
    _check_fields(cfg)
    path = resolve_urdf(cfg.urdf)
    text, _ = prepare_urdf(path, cfg.tool_frame, cfg.tcp_offset, [os.path.expanduser(d) for d in package_dirs])
    movable = [j.get("name") for j in ET.fromstring(text).iter("joint") if j.get("type", "fixed") != "fixed"]
    _missing_joints(cfg, movable, path)
    return cfg


def pose(rotation: np.ndarray | None = None, translation: Sequence[float] | None = None) -> np.ndarray:
    """A 4x4 rigid transform from a 3x3 rotation and a translation."""
    T = np.eye(4)
    if rotation is not None:
        T[:3, :3] = rotation
    if translation is not None:
        T[:3, 3] = translation
    return T


def pose_error(T_a: np.ndarray, T_b: np.ndarray) -> tuple[float, float]:
    """(position error in metres, rotation error in radians) between two 4x4 poses."""
    dp = float(np.linalg.norm(T_a[:3, 3] - T_b[:3, 3]))
    dR = T_a[:3, :3].T @ T_b[:3, :3]
    ang = float(np.arccos(np.clip((np.trace(dR) - 1.0) / 2.0, -1.0, 1.0)))
    return dp, ang


def _resolve_mesh(filename: str, urdf_dir: str, package_dirs: Sequence[str]) -> str:
    """An absolute path for a URDF mesh reference (relative, ``package://`` or ``file://``)."""
    if filename.startswith("file://"):
        filename = filename[len("file://"):]
    if filename.startswith("package://"):
        rest = filename[len("package://"):]
        pkg, _, sub = rest.partition("/")
        tried = []
        for d in list(package_dirs) + [urdf_dir, os.path.dirname(urdf_dir)]:
            for cand in (os.path.join(d, pkg, sub), os.path.join(d, sub), os.path.join(d, rest)):
                tried.append(cand)
                if os.path.isfile(cand):
                    return os.path.abspath(cand)
        return filename  # left as is; pinocchio will report it if it needs the file
    if not os.path.isabs(filename):
        return os.path.abspath(os.path.join(urdf_dir, filename))
    return filename


def prepare_urdf(path: str, tool_frame: str, tcp_offset: Sequence[float], package_dirs: Sequence[str] = ()) -> tuple[str, list[str]]:
    """Read a URDF, make its mesh paths absolute and add the TCP link on ``tool_frame``.

    Returns the new URDF text and the link names. Raises ``ConfigError`` when ``tool_frame`` is
    not a link of the URDF (the message lists the links).
    """
    try:
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
        # attributes with an undeclared namespace prefix (drake:acceleration in some URDFs)
        # are not XML; pinocchio ignores them, so drop them before parsing
        declared = set(re.findall(r"xmlns:([A-Za-z_][\w.-]*)\s*=", text))
        text = re.sub(
            r"\s([A-Za-z_][\w.-]*):[A-Za-z_][\w.-]*\s*=\s*(\"[^\"]*\"|'[^']*')",
            lambda m: m.group(0) if m.group(1) in declared or m.group(1) == "xmlns" else "",
            text,
        )
        root = ET.fromstring(text)
    except (ET.ParseError, OSError) as exc:
        raise ConfigError(f"robot.urdf: cannot read {path!r}: {exc}") from exc
    links = [ln.get("name") for ln in root.findall("link")]
    if tool_frame not in links:
        raise ConfigError(
            f"robot.tool_frame={tool_frame!r} is not a link of {os.path.basename(path)}; its links are: {', '.join(links)}"
        )
    if TCP_FRAME in links:
        raise ConfigError(f"{path}: the URDF already has a link named {TCP_FRAME!r}")
    urdf_dir = os.path.dirname(os.path.abspath(path))
    for mesh in root.iter("mesh"):
        fn = mesh.get("filename")
        if fn:
            mesh.set("filename", _resolve_mesh(fn, urdf_dir, package_dirs))
    ET.SubElement(root, "link", name=TCP_FRAME)
    joint = ET.SubElement(root, "joint", name=TCP_FRAME + "_joint", type="fixed")
    ET.SubElement(joint, "parent", link=tool_frame)
    ET.SubElement(joint, "child", link=TCP_FRAME)
    ET.SubElement(joint, "origin", xyz=" ".join(repr(float(v)) for v in tcp_offset), rpy="0 0 0")
    return ET.tostring(root, encoding="unicode"), links


@dataclass(frozen=True)
class IKResult:
    """One inverse-kinematics answer: ``q`` (arm joints, rad), whether it converged within the
    tolerances, the remaining position (m) and orientation (rad) errors, solver iterations over
    all restarts, restarts used and wall time (s)."""

    q: np.ndarray
    ok: bool
    position_error: float
    orientation_error: float
    iterations: int
    restarts: int
    time_s: float


class RobotModel:
    """A serial arm from its URDF, with forward and inverse kinematics of its TCP.

    ``package_dirs`` are searched for ``package://`` mesh references (the URDF's directory and its
    parent always are). Joints of the URDF that are not in ``robot.arm_joints`` (fingers, say)
    stay at their neutral value and are not moved by IK.
    """

    def __init__(self, robot: RobotConfig | Mapping[str, Any] | None = None, package_dirs: Sequence[str] = ()) -> None:
        self.config = robot_config_from(robot)
        cfg = self.config
        _check_fields(cfg)
        placo = placo_module()
        self.urdf_path = resolve_urdf(cfg.urdf)
        self.package_dirs = [os.path.expanduser(d) for d in package_dirs]
        self.urdf_text, self.link_names = prepare_urdf(self.urdf_path, cfg.tool_frame, cfg.tcp_offset, self.package_dirs)
        self.robot = placo.RobotWrapper(os.path.dirname(self.urdf_path), placo.Flags.ignore_collisions, self.urdf_text)
        urdf_joints = list(self.robot.joint_names())
        _missing_joints(cfg, urdf_joints, self.urdf_path)
        self.joint_names: tuple[str, ...] = tuple(cfg.arm_joints)
        self.passive_joints = [j for j in urdf_joints if j not in self.joint_names]
        self.home = np.asarray(cfg.home, dtype=float)
        if self.home.shape != (len(self.joint_names),):
            raise ConfigError(f"robot.home has {self.home.size} values but robot.arm_joints has {len(self.joint_names)}")
        lims = [self.robot.get_joint_limits(j) for j in self.joint_names]
        self.lower = np.array([float(l[0]) for l in lims])
        self.upper = np.array([float(l[1]) for l in lims])
        if np.any(self.home < self.lower - 1e-6) or np.any(self.home > self.upper + 1e-6):
            raise ConfigError(f"robot.home {cfg.home} is outside the joint limits {self.lower.tolist()} .. {self.upper.tolist()}")
        self.T_world_base = pose(Rotation.from_euler("xyz", cfg.base_rpy).as_matrix(), cfg.base_xyz)
        self.T_tool_tcp = pose(None, cfg.tcp_offset)
        self.max_velocity = float(cfg.max_joint_velocity)
        self.max_acceleration = float(cfg.max_joint_acceleration)
        self._passive_q = {j: 0.0 for j in self.passive_joints}
        self._solver = None
        self._task = None
        self._reg = None
        self._surfaces: dict[str, Any] = {}
        self.set_q(self.home)

    # ----------------------------------------------------------------- kinematics
    def set_q(self, q: Sequence[float]) -> None:
        """Put the model in configuration ``q`` (arm joints) and update its kinematics."""
        self.robot.set_T_world_fbase(self.T_world_base)
        for name, v in zip(self.joint_names, q):
            self.robot.set_joint(name, float(v))
        for name, v in self._passive_q.items():
            self.robot.set_joint(name, v)
        self.robot.update_kinematics()

    def q(self) -> np.ndarray:
        return np.array([self.robot.get_joint(j) for j in self.joint_names])

    def fk(self, q: Sequence[float], frame: str = TCP_FRAME) -> np.ndarray:
        """World pose (4x4) of ``frame`` (the TCP by default) at configuration ``q``."""
        self.set_q(q)
        return np.array(self.robot.get_T_world_frame(frame))

    def frame_poses(self, q: Sequence[float], frames: Sequence[str]) -> list[np.ndarray]:
        """World poses of several frames at ``q`` (one kinematics update)."""
        self.set_q(q)
        return [np.array(self.robot.get_T_world_frame(f)) for f in frames]

    def surface(self, q: Sequence[float], spacing_m: float = 0.01, geometry: str = "visual") -> tuple[np.ndarray, np.ndarray]:
        """World points (N,3) on the arm's surface at ``q`` and their unit outward normals
        (N,3): each link's ``geometry`` ("visual" or "collision") sampled once
        (``robot_surface``), about one point per ``spacing_m`` squared, then placed by forward
        kinematics."""
        from fgs_planners.robot_surface import link_surfaces

        key = (round(float(spacing_m), 6), geometry)
        if self._surfaces.get("key") != key:
            self._surfaces = {"key": key, "links": link_surfaces(self.urdf_text, spacing_m, geometry)}
        links = {k: v for k, v in self._surfaces["links"].items() if k in self.link_names}
        poses = self.frame_poses(q, list(links))
        pts = [p @ T[:3, :3].T + T[:3, 3] for (p, _), T in zip(links.values(), poses)]
        nrm = [n @ T[:3, :3].T for (_, n), T in zip(links.values(), poses)]
        if not pts:
            return np.zeros((0, 3)), np.zeros((0, 3))
        return np.concatenate(pts), np.concatenate(nrm)

    def within_limits(self, q: np.ndarray, tol: float = 1e-6) -> bool:
        return bool(np.all(q >= self.lower - tol) and np.all(q <= self.upper + tol))

    def _ensure_solver(self) -> None:
        if self._solver is not None:
            return
        solver = placo_module().KinematicsSolver(self.robot)
        solver.mask_fbase(True)
        solver.enable_joint_limits(True)
        for j in self.passive_joints:
            solver.mask_dof(j)
        task = solver.add_frame_task(TCP_FRAME, np.eye(4))
        task.configure("tcp", "soft", 1.0, 1.0)
        reg = solver.add_regularization_task(1e-5)
        self._solver, self._task, self._reg = solver, task, reg

    def _seeds(self, seed: np.ndarray | None, target: np.ndarray, restarts: int, rng: np.random.Generator):
        """IK starts, lazily: ``seed``, home, home turned toward the target, then random ones."""
        count = 0
        total = max(1, restarts + 1)
        if seed is not None:
            yield np.clip(np.asarray(seed, dtype=float), self.lower, self.upper)
            count += 1
        if count < total:
            yield self.home.copy()
            count += 1
        if count < total:
            # the home posture turned toward the target about the base's vertical axis (first joint)
            p_base = np.linalg.solve(self.T_world_base, np.append(target[:3, 3], 1.0))[:3]
            turned = self.home.copy()
            turned[0] = self.home[0] + np.arctan2(p_base[1], p_base[0])
            yield np.clip(turned, self.lower, self.upper)
            count += 1
        width = np.minimum(self.upper - self.lower, 2 * np.pi)
        while count < total:
            yield np.clip(self.home + (rng.random(len(self.home)) - 0.5) * width * 0.6, self.lower, self.upper)
            count += 1

    def ik(
        self,
        target: np.ndarray,
        seed: Sequence[float] | None = None,
        *,
        restarts: int = 4,
        max_iterations: int = 60,
        position_tolerance: float = 1e-4,
        orientation_tolerance: float = 1e-3,
        rng: np.random.Generator | None = None,
    ) -> IKResult:
        """Joint configuration whose TCP reaches the world pose ``target`` (4x4).

        Tries ``seed`` first, then home, home turned toward the target, then random
        configurations around home (``restarts`` in all beyond the first); returns the first
        converged solution within the joint limits, else the best attempt with ``ok=False``.
        """
        self._ensure_solver()
        t0 = time.perf_counter()
        rng = rng if rng is not None else np.random.default_rng(0)
        target = np.asarray(target, dtype=float)
        self._task.T_world_frame = target
        best: tuple[float, np.ndarray, float, float] | None = None
        iters = 0
        k = 0
        for k, s in enumerate(self._seeds(None if seed is None else np.asarray(seed, dtype=float), target, restarts, rng)):
            self.set_q(s)
            for _ in range(max_iterations):
                self._solver.solve(True)
                self.robot.update_kinematics()
                iters += 1
                dp, dr = pose_error(np.array(self.robot.get_T_world_frame(TCP_FRAME)), target)
                if dp < position_tolerance and dr < orientation_tolerance:
                    break
            q = self.q()
            cost = dp + 0.1 * dr
            if dp < position_tolerance and dr < orientation_tolerance and self.within_limits(q):
                return IKResult(q, True, dp, dr, iters, k, time.perf_counter() - t0)
            if best is None or cost < best[0]:
                best = (cost, q, dp, dr)
        assert best is not None
        return IKResult(best[1], False, best[2], best[3], iters, k, time.perf_counter() - t0)
