"""``log=rerun``: the episode as a rerun recording (``RUN_DIR/episode.rrd``), written on the
stage hooks like the built-in recorder (``fgs_core.app.recorder``).

``fgs_viewer.plugin`` calls ``after_stage`` from ``fgs_after_stage`` and ``finish`` from
``fgs_episode_finished``; nothing here runs, and rerun is not imported, unless the config
selects ``log=rerun`` (``fgs_viewer.config.RerunLogSettings``).

Entities (world frame z up, metres; the ``stage`` timeline numbers the pipeline's stages,
``fgs_core.app.pipeline.STAGES``; ``rank`` orders the candidates best first; ``plan_time`` is
seconds from the start of the planned motion):

* ``world/cameras/<name>``: the camera's pose (``Transform3D``, camera to world) and its
  ``Pinhole`` (K, resolution, OpenCV axes), with ``rgb``, ``depth`` (metres) and, after
  detection, ``masks`` (a segmentation image, one class per detection, labelled);
* ``eval/before``, ``eval/after``: the env's evaluation images when it has some;
* ``world/scene/background``, ``world/scene/objects/<id>``: the scene's points in their
  colours (Gaussian means for a Gaussian scene), each object with its ``bounds`` box;
* ``task``: the instruction and the grounded relations (markdown);
* ``world/candidates/c<index>``: every candidate's moved object, blue when feasible, red
  when not, with its index, rank, score, feasibility, reason and terms as values;
  ``world/candidates/centres``: one labelled point per candidate; ``candidates/score`` and
  ``candidates/terms/<term>``: the scores over ``rank``;
* ``world/selected``: the chosen candidate's object at its forecast pose, in its colours
  (logged again after planning when the planner moved down the ranking);
* ``plan``: status and duration; ``world/plan/grasp``, ``world/plan/place``: tool-centre-point
  poses; ``plan/joints/<joint>`` and ``plan/gripper``: the joint trajectory over
  ``plan_time``; ``world/plan/tcp_path`` (a line strip) and ``world/plan/tcp``,
  ``world/plan/arm`` (the tool and the arm's joint frames over ``plan_time``), when the
  robot's URDF is on this machine;
* ``outcome``: what the env measured after execution, ``world/outcome/final_position``.
"""

from __future__ import annotations

import contextlib
import os
import threading
from typing import Any

import numpy as np

from fgs_core.app.atomic import PendingFile
from fgs_core.errors import ConfigError

__all__ = ["EXTRA", "settings", "check", "after_stage", "finish", "RerunRecorder"]

EXTRA = "pip install 'forecast-gs[rerun]'"
_FEASIBLE_RGB = (40, 120, 255)
_INFEASIBLE_RGB = (230, 60, 40)
_MAX_ARM_POSES = 200

_open: dict[str, "RerunRecorder"] = {}
_lock = threading.Lock()


def settings(config: Any):
    """The ``log`` settings when the config selects ``log=rerun`` (a ``RerunLogSettings``),
    else None."""
    if config is None:
        return None
    try:
        node = config.get("log")
    except Exception:
        return None
    if node is None or "rrd" not in node:
        return None
    from fgs_core.config import component_options
    from fgs_viewer.config import RerunLogSettings

    opts = component_options(RerunLogSettings, node, "log=rerun")
    rrd = str(opts.rrd or "")
    if not rrd or os.path.isabs(rrd) or ".." in rrd.replace("\\", "/").split("/"):
        raise ConfigError(f"log.rrd={rrd!r}: give a file name inside the run directory, such as episode.rrd")
    if opts.max_scene_points < 1 or opts.candidate_points < 0:
        raise ConfigError(f"log=rerun: max_scene_points must be >= 1 and candidate_points >= 0, got "
                          f"{opts.max_scene_points} and {opts.candidate_points}")
    return opts


def import_rerun():
    """The rerun module, or a ``ConfigError`` naming the extra to install."""
    try:
        import rerun
    except ImportError as exc:
        raise ConfigError(f"log=rerun needs the rerun SDK: {EXTRA} ({exc}), or run with log=none") from None
    return rerun


def check(config: Any) -> None:
    """Before an episode: refuse bad ``log`` settings or a missing rerun SDK in one line."""
    if settings(config) is not None:
        import_rerun()


def after_stage(stage: str, result: Any, context: dict) -> None:
    """Log what ``stage`` produced into the episode's recording (opened on the first stage)."""
    opts = settings(context.get("config"))
    run_dir = context.get("run_dir")
    if opts is None or run_dir is None:
        return
    with _lock:
        rec = _open.get(run_dir)
        if rec is None:
            rec = _open[run_dir] = RerunRecorder(run_dir, opts, context)
    rec.stage(stage, result, context)


def finish(run_dir: str) -> str | None:
    """Close the episode's recording (every chunk on disk); its path, or None when none is open."""
    with _lock:
        rec = _open.pop(run_dir, None)
    if rec is None:
        return None
    rec.close()
    return rec.path


def _u8(colors: np.ndarray) -> np.ndarray:
    return (np.clip(np.asarray(colors, float), 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)


def _thin(n: int, keep: int) -> slice:
    return slice(None, None, max(1, int(np.ceil(n / max(keep, 1)))))


def _finite(v: Any) -> float:
    try:
        f = float(v)
    except (TypeError, ValueError):
        return float("nan")
    return f if np.isfinite(f) else float("nan")


class RerunRecorder:
    """One episode's recording: a rerun ``RecordingStream`` saving to ``run_dir/opts.rrd``."""

    def __init__(self, run_dir: str, opts: Any, context: dict) -> None:
        rr = import_rerun()
        from fgs_core.app.pipeline import STAGES

        self.rr = rr
        self.opts = opts
        self.stages = {s: i for i, s in enumerate(STAGES)}
        self.path = os.path.join(run_dir, opts.rrd)
        os.makedirs(os.path.dirname(self.path) or ".", exist_ok=True)
        cfg = context.get("config")
        task = cfg.get("task") if cfg is not None else None
        name = f"{(task or {}).get('name', 'episode')} seed {context.get('seed')}"
        self._file = PendingFile(self.path)  # streamed under a temporary name, episode.rrd whole at close()
        self.rec = rr.RecordingStream("forecast-gs")
        self.rec.save(self._file.tmp)
        self.rec.send_recording_name(name)
        self.rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        self.candidates: list = []
        self.selected: int | None = None
        self.robot = None
        if cfg is not None and cfg.get("robot") is not None:
            from omegaconf import OmegaConf

            self.robot = OmegaConf.to_container(cfg.robot, resolve=True)
        files = context.get("files")
        if files is not None:
            files["rerun"] = opts.rrd

    # ------------------------------------------------------------------ stages
    def stage(self, stage: str, result: Any, context: dict) -> None:
        self.rec.reset_time()
        self.rec.set_time("stage", sequence=self.stages.get(stage, len(self.stages)))
        handler = getattr(self, f"_{stage}", None)
        if handler is not None and result is not None:
            handler(result, context)

    def _observe(self, obs: Any, context: dict) -> None:
        rr = self.rr
        for f in obs.frames:
            cam, base = f.camera, f"world/cameras/{f.camera.name}"
            T = np.asarray(cam.T_world_cam, float)
            self.rec.log(base, rr.Transform3D(translation=T[:3, 3], mat3x3=T[:3, :3]))
            self.rec.log(base, rr.Pinhole(image_from_camera=np.asarray(cam.K, float), resolution=[int(cam.width), int(cam.height)],
                                          camera_xyz=rr.ViewCoordinates.RDF, image_plane_distance=0.1))
            if self.opts.images:
                self.rec.log(f"{base}/rgb", rr.Image(np.asarray(f.rgb, np.uint8)))
                depth = np.nan_to_num(np.asarray(f.depth, np.float32), nan=0.0, posinf=0.0, neginf=0.0)
                self.rec.log(f"{base}/depth", rr.DepthImage(depth, meter=1.0))
        self._eval_image(context, "before")
        if obs.robot is not None:
            self.rec.log("robot/state", rr.AnyValues(joint_names=list(obs.robot.joint_names),
                                                     positions=np.asarray(obs.robot.positions, float), gripper=float(obs.robot.gripper)))

    def _detection(self, obs: Any, context: dict) -> None:
        rr = self.rr
        if not self.opts.images:
            return
        for f in obs.frames:
            if not f.detections:
                continue
            seg = np.zeros(np.asarray(f.depth).shape, np.uint16)
            for k, det in enumerate(f.detections, start=1):
                seg[np.asarray(det.mask, bool) & (seg == 0)] = k
            path = f"world/cameras/{f.camera.name}/masks"
            labels = [(k, f"{det.label} ({det.confidence:.2f})") for k, det in enumerate(f.detections, start=1)]
            self.rec.log(path, rr.AnnotationContext(labels), static=True)
            self.rec.log(path, rr.SegmentationImage(seg))

    def _eval_image(self, context: dict, which: str) -> None:
        name = (context.get("files") or {}).get(which)
        if not name or not self.opts.images:
            return
        from PIL import Image

        with contextlib.suppress(OSError):
            self.rec.log(f"eval/{which}", self.rr.Image(np.asarray(Image.open(os.path.join(context["run_dir"], name)).convert("RGB"))))

    def _representation(self, scene: Any, context: dict) -> None:
        rr = self.rr
        parts = [("world/scene/objects/" + o.id, o) for o in scene.objects]
        bg = getattr(scene, "background", None)
        if bg is not None and len(getattr(bg, "points", ())):
            parts.append(("world/scene/background", bg))
        total = sum(len(o.points) for _, o in parts)
        step = _thin(total, self.opts.max_scene_points)
        for path, o in parts:
            pts = np.asarray(o.points, float)
            if not len(pts):
                continue
            col = np.asarray(o.colors, float)
            label = getattr(o, "label", None) if path != "world/scene/background" else None
            self.rec.log(path, rr.Points3D(pts[step], colors=_u8(col[step]), labels=[label] if label else None))
            if label:
                lo, hi = pts.min(axis=0), pts.max(axis=0)
                self.rec.log(f"{path}/bounds", rr.Boxes3D(mins=[lo], sizes=[hi - lo], labels=[label]))
        self.rec.log("scene", rr.AnyValues(representation=str(getattr(scene, "representation", "")), objects=[o.id for o in scene.objects],
                                           labels=[o.label for o in scene.objects], table_height=float(scene.table_height)))

    def _grounding(self, task: Any, context: dict) -> None:
        rels = "\n".join(f"- {r.kind}({r.subject}, {r.reference}) weight {r.weight:g}" for r in task.relations)
        text = f"**Instruction:** {task.instruction}\n\n**Object to move:** `{task.object_id}`\n\n**Relations:**\n{rels or '- none'}"
        self.rec.log("task", self.rr.TextDocument(text, media_type=self.rr.MediaType.MARKDOWN))

    def _sampling(self, candidates: Any, context: dict) -> None:
        self.candidates = list(candidates)

    def _scoring(self, scores: Any, context: dict) -> None:
        from fgs_core.types import Forecast

        rr = self.rr
        if not self.candidates or len(scores) != len(self.candidates):
            return
        fc = Forecast.rank(self.candidates, list(scores))
        scene = context.get("scene")
        rank_of = {c: r for r, c in enumerate(fc.ranking)}
        centres, colours, labels = [], [], []
        for i, (cand, score) in enumerate(zip(fc.candidates, fc.scores)):
            R, t = np.asarray(cand.T, float)[:3, :3], np.asarray(cand.T, float)[:3, 3]
            colour = _FEASIBLE_RGB if score.feasible else _INFEASIBLE_RGB
            pts = None
            if scene is not None:
                with contextlib.suppress(KeyError):
                    pts = np.asarray(scene.object(cand.object_id).points, float)
            path = f"world/candidates/c{i:03d}"
            if pts is not None and len(pts):
                centres.append(pts.mean(axis=0) @ R.T + t)
                if self.opts.candidate_points > 0:
                    moved = pts[_thin(len(pts), self.opts.candidate_points)] @ R.T + t
                    self.rec.log(path, rr.Points3D(moved, colors=colour))
            else:
                centres.append(t)
            colours.append(colour)
            labels.append(f"#{rank_of[i] + 1} c{i} {_finite(score.total):.3f}")
            terms = {f"term_{k}": _finite(v) for k, v in dict(score.terms).items()}
            self.rec.log(path, rr.AnyValues(index=i, rank=rank_of[i], object=cand.object_id, score=_finite(score.total),
                                            feasible=bool(score.feasible), reason=str(score.reason), transform=np.asarray(cand.T, float).reshape(-1),
                                            **terms))
        self.rec.log("world/candidates/centres", rr.Points3D(np.asarray(centres), colors=np.asarray(colours, np.uint8), labels=labels))
        ranks = np.arange(len(fc.ranking))
        totals = np.array([_finite(fc.scores[i].total) for i in fc.ranking])
        self.rec.send_columns("candidates/score", indexes=[rr.TimeColumn("rank", sequence=ranks)], columns=rr.Scalars.columns(scalars=totals))
        names = sorted({k for s in fc.scores for k in dict(s.terms)})
        for name in names:
            vals = np.array([_finite(dict(fc.scores[i].terms).get(name)) for i in fc.ranking])
            self.rec.send_columns(f"candidates/terms/{name}", indexes=[rr.TimeColumn("rank", sequence=ranks)], columns=rr.Scalars.columns(scalars=vals))

    def _log_selected(self, forecast: Any, context: dict) -> None:
        rr = self.rr
        idx = forecast.selected
        self.selected = idx
        if idx is None:
            self.rec.log("world/selected", rr.Clear(recursive=True))
            return
        cand = forecast.candidates[idx]
        T = np.asarray(cand.T, float)
        scene = context.get("scene")
        obj = None
        if scene is not None:
            with contextlib.suppress(KeyError):
                obj = scene.object(cand.object_id)
        if obj is not None and len(obj.points):
            pts = np.asarray(obj.points, float)
            step = _thin(len(pts), self.opts.max_scene_points)
            self.rec.log("world/selected", rr.Points3D(pts[step] @ T[:3, :3].T + T[:3, 3], colors=_u8(np.asarray(obj.colors)[step]),
                                                       labels=[f"selected: c{idx}"]))
        rank = forecast.ranking.index(idx) if idx in forecast.ranking else -1
        self.rec.log("world/selected", rr.AnyValues(index=int(idx), rank=int(rank), selector=str(forecast.selector),
                                                    score=_finite(forecast.scores[idx].total), transform=T.reshape(-1)))

    def _selection(self, forecast: Any, context: dict) -> None:
        self._log_selected(forecast, context)

    def _planning(self, plan: Any, context: dict) -> None:
        rr = self.rr
        forecast = context.get("forecast")
        if forecast is not None and forecast.selected != self.selected:
            self._log_selected(forecast, context)
        self.rec.log("plan", rr.AnyValues(status=str(plan.status), candidate_index=-1 if plan.candidate_index is None else int(plan.candidate_index),
                                          duration_s=float(sum(s.trajectory.duration for s in plan.segments)),
                                          segments=[s.name for s in plan.segments]))
        for name, T in (("grasp", plan.grasp_pose), ("place", plan.place_pose)):
            if T is not None:
                T = np.asarray(T, float)
                self.rec.log(f"world/plan/{name}", rr.Transform3D(translation=T[:3, 3], mat3x3=T[:3, :3]), rr.TransformAxes3D(0.06))
        if not plan.segments:
            return
        from fgs_core.app.trajectory import flatten_plan

        flat = flatten_plan(plan)
        times, q = np.asarray(flat["times"], float), np.asarray(flat["positions"], float)
        index = [rr.TimeColumn("plan_time", duration=times)]
        for j, joint in enumerate(flat["joint_names"]):
            self.rec.send_columns(f"plan/joints/{joint}", indexes=index, columns=rr.Scalars.columns(scalars=q[:, j]))
        closed = np.array([1.0 if g == "closed" else 0.0 for g in flat["gripper"]])
        self.rec.send_columns("plan/gripper", indexes=index, columns=rr.Scalars.columns(scalars=closed))
        frames = self._arm_frames(flat["joint_names"], q)
        if frames is None:
            return
        tcp = frames[:, -1]
        self.rec.log("world/plan/tcp_path", rr.LineStrips3D([tcp], colors=[(255, 140, 0)]))
        self.rec.send_columns("world/plan/tcp", indexes=index, columns=rr.Points3D.columns(positions=tcp))
        for k in range(0, len(times), max(1, int(np.ceil(len(times) / _MAX_ARM_POSES)))):
            self.rec.set_time("plan_time", duration=float(times[k]))
            self.rec.log("world/plan/arm", rr.LineStrips3D([frames[k]], colors=[(90, 90, 90)]))

    def _arm_frames(self, names, q: np.ndarray) -> np.ndarray | None:
        """(T, J+2, 3) joint-frame positions along the plan (the last column the TCP), or None
        when the robot's URDF cannot be read here."""
        from fgs_core.config import RobotConfig, resolve_urdf
        from fgs_viewer.kinematics import load_chain

        r = {**RobotConfig().__dict__, **dict(self.robot or {})}
        try:
            chain = load_chain(resolve_urdf(str(r["urdf"])), r["tool_frame"], r["tcp_offset"], r["base_xyz"], r["base_rpy"])
        except Exception:  # no URDF on this machine: the joint curves are logged, the arm is not drawn
            return None
        return chain.path(list(names), q)

    def _execution(self, outcome: Any, context: dict) -> None:
        rr = self.rr
        self.rec.log("outcome", rr.AnyValues(success=bool(outcome.success), failure_reason=str(outcome.failure_reason or ""),
                                             forecast_error_cm=_finite(outcome.forecast_error_cm), target_error_cm=_finite(outcome.target_error_cm)))
        if outcome.final_position is not None:
            self.rec.log("world/outcome/final_position", rr.Points3D([np.asarray(outcome.final_position, float)], colors=[(255, 255, 0)],
                                                                      labels=["came to rest"]))
        self._eval_image(context, "after")

    def close(self) -> None:
        self.rec.flush()
        self.rec.disconnect()
        self._file.commit()
