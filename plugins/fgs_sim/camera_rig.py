"""``env=sim``, sensing: the cameras, their calibrated poses, rendering, the observation with its
detections, the evaluation image and the true masks: one part of ``fgs_sim.env.SimEnv``, a
mixin of its methods that uses the state ``SimEnv.__init__`` sets.
"""

from __future__ import annotations

import dataclasses

import numpy as np

try:
    import pybullet as pb
except ImportError as exc:  # pragma: no cover
    raise ImportError("env=sim needs PyBullet: install it with `pip install forecast-gs[sim]`") from exc

from scipy.spatial.transform import Rotation

from fgs_core.types import Bounds, CameraInfo, Observation, RGBDFrame, RobotState
from fgs_sim.sensing import apply_depth_noise, depth_from_buffer, gl_matrices, noisy_detections


class CameraRig:
    """Sensing: the cameras, their calibrated poses, rendering and the observation with its
    detections, the evaluation image and the true masks (mixed into ``SimEnv``)."""

    @property
    def cameras(self) -> list[CameraInfo]:
        """The reconstruction cameras at their true poses, in frame order (an Observation reports
        them with ``calibration_noise_*`` applied, when set)."""
        return list(self._cameras)

    @property
    def eval_camera(self) -> CameraInfo:
        """The separate evaluation camera."""
        return self._eval_camera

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
        clutter_on = self.cfg.clutter.enabled
        materials = {o.body: o.spec.material for o in self._objects.values() if getattr(o.spec, "material", None)} if clutter_on else {}
        for cam, cam_reported in zip(self._cameras, reported):
            rgb, depth, seg = self._render(cam)
            if self.cfg.depth_noise:
                depth = apply_depth_noise(depth, self._sensor_rng, self.cfg.depth_noise_model, fx=float(cam.K[0, 0]))
            if clutter_on and materials:  # dark and clear surfaces: a structured-light camera's holes
                from fgs_sim.clutter import material_depth

                dark = np.isin(seg, [b for b, m in materials.items() if m == "dark"])
                clear = np.isin(seg, [b for b, m in materials.items() if m == "transparent"])
                depth = material_depth(depth, dark, clear, self._sensor_rng, self.cfg.clutter)
            masks = [(seg == o.body, o.label) for o in self._objects.values()]
            dets = noisy_detections(masks, vocab, self._sensor_rng, self.cfg.detection_noise_model, enabled=self.cfg.detection_noise)
            truth.append({name: seg == o.body for name, o in self._objects.items()})
            frames.append(RGBDFrame(rgb=rgb, depth=depth, camera=cam_reported, detections=dets if self.cfg.provide_masks else ()))
        robot = RobotState(joint_names=tuple(self.robot.arm_joints), positions=self.joint_positions(), gripper=1.0 if self._suction_on else 0.0)
        if clutter_on:
            lo, hi = self._clutter_workspace()
            ws = Bounds(lower=lo, upper=hi)
        else:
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
                **(self._clutter_metadata() if clutter_on else {}),
            },
        )
